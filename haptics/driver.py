"""The host side of the haptic link: finds the Trinket M0, keeps the motors saying what the
guidance wants, and fails safe.

A background thread repeats the current command every heartbeat (100 ms): each SET carries a
time-to-live of 250 ms and the device's watchdog stops the motors 300 ms after the last valid
frame, so if this process dies, hangs or loses the cable, the motors stop by themselves. When
a write or read fails the driver marks the device lost, tells its listener, and reopens the
port every reconnect interval; on reconnect it repeats the handshake and restores the code
that was in force.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import serial
from serial.tools import list_ports

from haptics import protocol
from haptics.codes import TurnCode, intensities
from haptics.config import HapticsConfig
from haptics.errors import DeviceNotFoundError, HapticsError, ProtocolError
from haptics.patterns import Pattern

logger = logging.getLogger(__name__)

SerialFactory = Callable[..., Any]


class HapticOutput(Protocol):
    """What the guidance drives: a real device, or nothing when haptics are off."""

    @property
    def connected(self) -> bool: ...

    def set_code(self, code: TurnCode) -> None: ...

    def set_motors(self, left: float, right: float) -> None: ...

    def play(self, pattern: Pattern) -> None: ...

    def stop(self) -> None: ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class PortInfo:
    device: str
    vid: int | None
    pid: int | None
    description: str
    is_cane: bool


def list_serial_ports(config: HapticsConfig | None = None) -> list[PortInfo]:
    """Every serial port, marked when its USB ids are the Trinket M0's (Adafruit's vendor id)."""
    config = config or HapticsConfig()
    ports = []
    for port in list_ports.comports():
        is_cane = port.vid == config.usb_vendor_id
        ports.append(PortInfo(port.device, port.vid, port.pid, port.description or "", is_cane))
    # Ours first: the CircuitPython product id before any other Adafruit board.
    ports.sort(key=lambda p: (not p.is_cane, p.pid not in config.usb_product_ids, p.device))
    return ports


def find_port(config: HapticsConfig | None = None) -> str:
    """The configured port, or the first Adafruit board on USB."""
    config = config or HapticsConfig()
    if config.port:
        return config.port
    candidates = [p for p in list_serial_ports(config) if p.is_cane]
    if not candidates:
        raise DeviceNotFoundError(
            f"no haptic device found: no serial port with USB vendor id "
            f"0x{config.usb_vendor_id:04X} (Adafruit); plug in the cane's Trinket M0 or give "
            "its port explicitly")
    return candidates[0].device


@dataclass
class DriverStats:
    frames_sent: int = 0
    acks: int = 0
    device_errors: int = 0
    garbled: int = 0
    disconnects: int = 0
    reconnects: int = 0
    last_error: str = ""
    errors_by_code: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True)
class _Command:
    left: float = 0.0
    right: float = 0.0
    pattern: Pattern | None = None
    pattern_started: float = 0.0


class HapticDriver:
    """Drives the cane's motors over pyserial; see the module docstring for the guarantees."""

    def __init__(self, config: HapticsConfig | None = None, *,
                 on_connection_change: Callable[[bool], None] | None = None,
                 serial_factory: SerialFactory = serial.Serial,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.config = config or HapticsConfig()
        self.on_connection_change = on_connection_change
        self.serial_factory = serial_factory
        self.clock = clock
        self.stats = DriverStats()
        self.port: str | None = None
        self.device_version: tuple[int, int] | None = None
        self._serial: Any = None
        self._decoder = protocol.ReplyDecoder()
        self._seq = 0
        self._lock = threading.RLock()
        self._command = _Command()
        self._connected = False
        self._stop_event = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_attempt = -1e9

    # --- life cycle -----------------------------------------------------------------------

    def open(self) -> None:
        """Find and open the device, do the handshake, start the heartbeat. Raises
        :class:`DeviceNotFoundError` or :class:`ProtocolError` if that fails."""
        self.port = find_port(self.config)
        self._connect()
        self._thread = threading.Thread(target=self._heartbeat, name="haptics", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the motors and release the port."""
        self._stop_event.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        with self._lock:
            self._command = _Command()
            if self._connected:
                self._send(protocol.encode_stop(self._next_seq()))
            self._close_port()

    def __enter__(self) -> HapticDriver:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def connected(self) -> bool:
        return self._connected

    # --- commands -------------------------------------------------------------------------

    def set_code(self, code: TurnCode) -> None:
        left, right = intensities(code, self.config)
        self.set_motors(left, right)

    def set_motors(self, left: float, right: float) -> None:
        """Hold these intensities (0–1) until told otherwise; sent at once and every heartbeat."""
        protocol.to_byte(left)
        protocol.to_byte(right)  # refuse bad values before they reach the wire
        with self._lock:
            self._command = _Command(left, right)
            self._refresh()

    def play(self, pattern: Pattern) -> None:
        """Play a pattern on the device (it runs the steps; we keep it alive with pings)."""
        with self._lock:
            self._command = _Command(pattern=pattern, pattern_started=self.clock())
            if self._connected:
                self._send(protocol.encode_play(self._next_seq(), pattern))

    def stop(self) -> None:
        with self._lock:
            self._command = _Command()
            if self._connected:
                self._send(protocol.encode_stop(self._next_seq()))

    # --- internals ------------------------------------------------------------------------

    def _next_seq(self) -> int:
        self._seq = (self._seq + 1) & 0xFF
        return self._seq

    def _refresh(self) -> None:
        """Send what must be in force now: the steady command, or a ping under a pattern."""
        if not self._connected:
            return
        command = self._command
        if command.pattern is not None:
            duration = command.pattern.duration_ms
            if duration is None or (self.clock() - command.pattern_started) * 1000 < duration:
                self._send(protocol.encode_ping(self._next_seq()))
                return
            self._command = command = _Command()  # the pattern has ended: idle
        self._send(protocol.encode_set(self._next_seq(), command.left, command.right,
                                       self.config.ttl_ms))

    def _send(self, frame: bytes) -> bool:
        try:
            self._serial.write(frame)
        except (serial.SerialException, OSError) as exc:
            self._lost(exc)
            return False
        self.stats.frames_sent += 1
        return True

    def _read(self) -> list[protocol.Reply]:
        try:
            # Only what has arrived: a blocking read here would hold the lock, and with it
            # the next command, for the read timeout.
            waiting = self._serial.in_waiting
            data = self._serial.read(waiting) if waiting else b""
        except (serial.SerialException, OSError) as exc:
            self._lost(exc)
            return []
        replies = self._decoder.feed(data) if data else []
        for reply in replies:
            if isinstance(reply, protocol.Ack):
                self.stats.acks += 1
            elif isinstance(reply, protocol.DeviceError):
                self.stats.device_errors += 1
                name = reply.code.name
                self.stats.errors_by_code[name] = self.stats.errors_by_code.get(name, 0) + 1
                logger.warning("haptic device refused frame %d: %s", reply.seq, name)
            elif isinstance(reply, protocol.Garbled):
                self.stats.garbled += 1
        return replies

    def _connect(self, *, reconnecting: bool = False) -> None:
        assert self.port is not None
        self._last_attempt = self.clock()
        try:
            handle = self.serial_factory(self.port, self.config.baudrate,
                                         timeout=self.config.read_timeout_s, write_timeout=0.2)
        except (serial.SerialException, OSError) as exc:
            raise DeviceNotFoundError(f"cannot open haptic device at {self.port}: {exc}") \
                from exc
        with self._lock:
            self._serial = handle
            self._decoder = protocol.ReplyDecoder()
            try:
                self._handshake()
            except (HapticsError, serial.SerialException, OSError):
                self._close_port()
                raise
            self._connected = True
            if reconnecting:   # counted before the listener hears of it
                self.stats.reconnects += 1
            self._refresh()  # restore the code in force before the cable was pulled
        logger.info("haptic device on %s, firmware %s", self.port, self.device_version)
        if self.on_connection_change is not None:
            self.on_connection_change(True)

    def _handshake(self) -> None:
        seq = self._next_seq()
        self._serial.reset_input_buffer()
        self._serial.write(protocol.encode_hello(seq))
        deadline = self.clock() + self.config.handshake_timeout_s
        while self.clock() < deadline:
            for reply in self._decoder.feed(self._serial.read(256) or b""):
                if isinstance(reply, protocol.HelloAck):
                    if reply.protocol_version != protocol.PROTOCOL_VERSION:
                        raise ProtocolError(
                            f"device at {self.port} speaks haptic protocol "
                            f"v{reply.protocol_version}; this host speaks "
                            f"v{protocol.PROTOCOL_VERSION}: update the firmware")
                    self.device_version = reply.firmware_version
                    return
                if isinstance(reply, protocol.DeviceError) and \
                        reply.code is protocol.ErrorCode.VERSION:
                    raise ProtocolError(f"device at {self.port} refuses haptic protocol "
                                        f"v{protocol.PROTOCOL_VERSION}: update the firmware")
        raise ProtocolError(f"no answer to the handshake from {self.port} within "
                            f"{self.config.handshake_timeout_s} s: is it the cane's board, "
                            "running the seatcane firmware?")

    def _lost(self, exc: BaseException) -> None:
        if not self._connected:
            return
        logger.warning("haptic device lost: %s", exc)
        self.stats.disconnects += 1
        self.stats.last_error = str(exc)
        self._connected = False
        self._close_port()
        if self.on_connection_change is not None:
            self.on_connection_change(False)

    def _close_port(self) -> None:
        if self._serial is not None:
            with contextlib.suppress(serial.SerialException, OSError):
                self._serial.close()
        self._serial = None
        self._connected = False

    def _heartbeat(self) -> None:
        period = self.config.heartbeat_ms / 1000.0
        while not self._stop_event.wait(period):
            with self._lock:
                if self._connected:
                    self._read()
                    if self._connected:
                        self._refresh()
                    continue
            if self.clock() - self._last_attempt >= self.config.reconnect_interval_s:
                try:
                    self._connect(reconnecting=True)
                except HapticsError as exc:
                    logger.debug("reconnect failed: %s", exc)


class NullHaptics:
    """Haptics off: takes every command, drives nothing, remembers the last one."""

    def __init__(self) -> None:
        self.last: tuple[float, float] = (0.0, 0.0)
        self.patterns: list[Pattern] = []

    @property
    def connected(self) -> bool:
        return True

    def set_code(self, code: TurnCode) -> None:
        self.last = intensities(code)

    def set_motors(self, left: float, right: float) -> None:
        self.last = (left, right)

    def play(self, pattern: Pattern) -> None:
        self.patterns.append(pattern)

    def stop(self) -> None:
        self.last = (0.0, 0.0)

    def close(self) -> None:
        self.stop()


def make_haptics(config: HapticsConfig | None = None,
                 on_connection_change: Callable[[bool], None] | None = None) -> HapticOutput:
    """The configured output: a :class:`HapticDriver` (opened) or :class:`NullHaptics`."""
    config = config or HapticsConfig()
    if not config.enabled:
        return NullHaptics()
    driver = HapticDriver(config, on_connection_change=on_connection_change)
    driver.open()
    return driver
