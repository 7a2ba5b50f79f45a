"""The host driver over a real serial file descriptor (a pty running the firmware logic)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from haptics.codes import TurnCode
from haptics.config import HapticsConfig
from haptics.driver import HapticDriver, NullHaptics, find_port, make_haptics
from haptics.errors import DeviceNotFoundError, ProtocolError
from haptics.firmware import canefw
from haptics.patterns import START_SEQUENCE
from haptics.simdevice import PtyHapticDevice


def wait_for(condition: Callable[[], bool], timeout: float = 2.0) -> bool:
    """Poll a condition (threads on both sides of the pty need a few ms)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.005)
    return condition()


@pytest.fixture
def device(tmp_path: Path) -> Iterator[PtyHapticDevice]:
    with PtyHapticDevice(tmp_path / "ttyCANE") as sim:
        yield sim


def test_codes_reach_the_motors(device: PtyHapticDevice) -> None:
    with HapticDriver(HapticsConfig(port=device.port)) as driver:
        assert driver.device_version == canefw.FIRMWARE_VERSION
        expected = {TurnCode.HARD_LEFT: (255, 0), TurnCode.SOFT_LEFT: (128, 0),
                    TurnCode.STRAIGHT: (0, 0), TurnCode.SOFT_RIGHT: (0, 128),
                    TurnCode.HARD_RIGHT: (0, 255)}
        for code, motors in expected.items():
            driver.set_code(code)
            assert wait_for(lambda m=motors: (device.motors.left, device.motors.right) == m)
        driver.set_code(TurnCode.HARD_LEFT)
        time.sleep(0.6)  # longer than the TTL: the heartbeat keeps it on
        assert device.motors.left == 255
    assert wait_for(lambda: not device.motors.on)  # close() stops the motors


def test_start_sequence_is_played_by_the_device(device: PtyHapticDevice) -> None:
    with HapticDriver(HapticsConfig(port=device.port)) as driver:
        start = time.monotonic()
        driver.play(START_SEQUENCE)
        time.sleep(3.3)
        changes = [(round(c.t - start, 2), c.left) for c in device.motors.changes_since(start)]
    times = [t for t, _ in changes]
    assert [level for _, level in changes[:4]] == [255, 0, 255, 0]
    # 750 ms steps, within the loop period and the thread scheduling of a loaded CI box.
    assert times[1] - times[0] == pytest.approx(0.75, abs=0.05)
    assert times[2] - times[0] == pytest.approx(1.50, abs=0.05)
    assert times[3] - times[0] == pytest.approx(2.25, abs=0.05)


def test_reconnect_after_unplug_restores_the_code(device: PtyHapticDevice) -> None:
    events: list[bool] = []
    config = HapticsConfig(port=device.port, reconnect_interval_s=0.1)
    with HapticDriver(config, on_connection_change=events.append) as driver:
        driver.set_code(TurnCode.SOFT_RIGHT)
        assert wait_for(lambda: device.motors.right == 128)
        device.unplug()
        assert not device.motors.on  # the board lost power
        # The listener is told just after the state changes, on the driver's thread.
        assert wait_for(lambda: events == [True, False])
        assert not driver.connected
        device.replug()
        assert wait_for(lambda: driver.connected, timeout=3.0)
        assert wait_for(lambda: device.motors.right == 128)  # the code in force is restored
        assert wait_for(lambda: events == [True, False, True])
        assert driver.stats.reconnects == 1 and driver.stats.disconnects == 1


def test_motors_stop_when_the_host_dies(device: PtyHapticDevice) -> None:
    driver = HapticDriver(HapticsConfig(port=device.port))
    driver.open()
    driver.set_code(TurnCode.HARD_RIGHT)
    assert wait_for(lambda: device.motors.right == 255)
    driver._stop_event.set()  # the host process hangs: no more frames, no STOP either
    assert driver._thread is not None
    driver._thread.join()
    silent = time.monotonic()
    assert wait_for(lambda: not device.motors.on, timeout=1.0)
    stopped = device.motors.history[-1].t
    assert stopped - silent < 0.3  # the TTL (250 ms) or the watchdog (300 ms), whichever first
    driver._close_port()


def test_missing_port_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(DeviceNotFoundError, match="cannot open haptic device"):
        HapticDriver(HapticsConfig(port=str(tmp_path / "nothing"))).open()


def test_no_device_on_usb_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("haptics.driver.list_ports.comports", lambda: [])
    with pytest.raises(DeviceNotFoundError, match="0x239A"):
        find_port(HapticsConfig())


class _WrongFirmware:
    """A serial port whose device answers HELLO with protocol version 2, or not at all."""

    def __init__(self, reply: bytes) -> None:
        self.reply = reply
        self.pending = b""

    def write(self, data: bytes) -> int:
        self.pending = self.reply
        return len(data)

    def read(self, size: int) -> bytes:
        out, self.pending = self.pending, b""
        time.sleep(0.01)
        return out

    def reset_input_buffer(self) -> None:
        self.pending = b""

    def close(self) -> None:
        pass


def test_version_mismatch_and_silence_are_refused() -> None:
    newer = canefw.encode_frame(canefw.HELLO_ACK, 1, bytes([2, 2, 0, 16]))
    driver = HapticDriver(HapticsConfig(port="fake"),
                          serial_factory=lambda *a, **k: _WrongFirmware(newer))
    with pytest.raises(ProtocolError, match="protocol v2"):
        driver.open()
    silent = HapticDriver(HapticsConfig(port="fake", handshake_timeout_s=0.1),
                          serial_factory=lambda *a, **k: _WrongFirmware(b""))
    with pytest.raises(ProtocolError, match="no answer"):
        silent.open()


def test_null_haptics_and_factory() -> None:
    null = make_haptics(HapticsConfig(enabled=False))
    assert isinstance(null, NullHaptics) and null.connected
    null.set_code(TurnCode.SOFT_LEFT)
    assert null.last == (0.5, 0.0)
    null.play(START_SEQUENCE)
    null.close()
    assert null.last == (0.0, 0.0)


def test_commands_from_several_threads(device: PtyHapticDevice) -> None:
    with HapticDriver(HapticsConfig(port=device.port)) as driver:
        codes = list(TurnCode)

        def hammer(offset: int) -> None:
            for k in range(50):
                driver.set_code(codes[(k + offset) % len(codes)])

        threads = [threading.Thread(target=hammer, args=(i,)) for i in range(4)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        driver.set_code(TurnCode.HARD_LEFT)
        assert wait_for(lambda: (device.motors.left, device.motors.right) == (255, 0))
        assert driver.stats.device_errors == 0 and driver.stats.garbled == 0


def test_the_trinket_is_found_by_its_usb_ids(monkeypatch: pytest.MonkeyPatch) -> None:
    from types import SimpleNamespace

    ports = [SimpleNamespace(device="/dev/ttyUSB0", vid=0x0403, pid=0x6001, description="FTDI"),
             SimpleNamespace(device="/dev/ttyACM1", vid=0x239A, pid=0x8014, description="other"),
             SimpleNamespace(device="/dev/ttyACM0", vid=0x239A, pid=0x801F,
                             description="Trinket M0")]
    monkeypatch.setattr("haptics.driver.list_ports.comports", lambda: ports)
    assert find_port(HapticsConfig()) == "/dev/ttyACM0"  # CircuitPython's Trinket M0 first
    assert find_port(HapticsConfig(port="/dev/ttyS3")) == "/dev/ttyS3"  # explicit wins
