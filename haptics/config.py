"""Typed configuration of the haptics stage, every default in one place."""

from __future__ import annotations

from pydantic import Field, model_validator

from haptics.firmware import canefw
from seatcane_common.config_base import FrozenModel


class CodeThresholds(FrozenModel):
    """Bearing error → turn code.

    The paper gives the codes, not the thresholds; ours:
    * soft beyond 15°: tactile guidance leaves people about 8° off on average (PERF.md 6d), so
      a cue below that asks for a correction the user cannot make; at 15° a user walking 1 m
      drifts 26 cm, about the waypoint radius.
    * hard beyond 45°: the waypoint is well to the side; a full-speed turn in place is wanted.
    * 5° of hysteresis: the bearing error jitters by a few degrees from pose noise and body
      sway as the user walks; without hysteresis the code flickers at a threshold.
    """

    soft_deg: float = Field(15.0, gt=0, lt=180)
    hard_deg: float = Field(45.0, gt=0, lt=180)
    hysteresis_deg: float = Field(5.0, ge=0, lt=90)

    @model_validator(mode="after")
    def _ordered(self) -> CodeThresholds:
        if not self.soft_deg < self.hard_deg:
            raise ValueError("soft_deg must be smaller than hard_deg")
        if self.hysteresis_deg >= self.soft_deg:
            raise ValueError("hysteresis_deg must be smaller than soft_deg")
        return self


class HapticsConfig(FrozenModel):
    """The haptic device, its driver and the codes."""

    enabled: bool = True
    port: str | None = None          # None: find the Trinket M0 by its USB ids
    baudrate: int = 115200           # ignored by USB CDC, needed by pyserial
    usb_vendor_id: int = 0x239A      # Adafruit
    usb_product_ids: tuple[int, ...] = (0x801F, 0x001F)  # Trinket M0: CircuitPython, bootloader
    thresholds: CodeThresholds = Field(default_factory=CodeThresholds)
    hard_intensity: float = Field(1.0, gt=0, le=1)
    soft_intensity: float = Field(0.5, gt=0, le=1)  # the paper: soft at half the hard one
    # Each SET lives this long on the device (it clamps to its 300 ms watchdog); the driver
    # repeats the current command every heartbeat, so one lost frame never stops guidance.
    ttl_ms: int = Field(250, ge=1, le=canefw.MAX_TTL_MS)
    heartbeat_ms: int = Field(100, ge=10, le=250)
    handshake_timeout_s: float = Field(1.0, gt=0)
    reconnect_interval_s: float = Field(0.5, gt=0)
    read_timeout_s: float = Field(0.02, gt=0)
