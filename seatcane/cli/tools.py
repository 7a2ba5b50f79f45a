"""``seatcane detect`` and ``seatcane haptics``: the detector on images, and the handle."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from seatcane.cli.base import App, ConfigOption
from seatcane_common.errors import SeatcaneError

haptics_app = App(help="The haptic device: ports, self-test.")


def detect(
    images: Annotated[list[Path], typer.Argument(help="Image files (any format OpenCV reads).")],
    model: Annotated[Path | None, typer.Option(help="ONNX model (default: the configured one).")]
    = None,
    names: Annotated[Path | None, typer.Option(help="Class names, one a line.")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the detections here.")]
    = None,
    config: ConfigOption = None,
) -> None:
    """Run the OpenCV detector on images; print each detection's class, score and box."""
    import cv2
    import numpy as np

    from seatcane.config import load_config
    from semantics.opencv_backend import OpenCvYoloxDetector

    settings = load_config(config).semantics.detector
    detector = OpenCvYoloxDetector(model or settings.model_path,
                                   names or settings.class_names_path, settings.input_size,
                                   settings.score_threshold, settings.nms_threshold)
    results: list[list[dict[str, object]]] = []
    for path in images:
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            raise SeatcaneError(f"{path}: cannot read the image")
        detections = detector.detect(np.asarray(image, dtype=np.uint8))
        typer.echo(f"{path}: {len(detections)} detections")
        rows = []
        for d in detections:
            box = [round(v, 1) for v in d.box]
            typer.echo(f"  {d.cls:<14} {d.score:.2f}  {box}")
            rows.append({"class": d.cls, "score": round(d.score, 4), "box": box})
        results.append(rows)
    if json_out is not None:
        json_out.write_text(json.dumps(results, indent=2))


@haptics_app.command("ports")
def haptics_ports(config: ConfigOption = None) -> None:
    """List serial ports; the cane's Trinket M0 (the configured USB ids: Adafruit's) is
    marked."""
    from haptics.driver import list_serial_ports
    from seatcane.config import load_config

    ports = list_serial_ports(load_config(config).haptics)
    if not ports:
        typer.echo("no serial ports found")
    for port in ports:
        ids = f"{port.vid:04X}:{port.pid:04X}" if port.vid is not None and port.pid is not None \
            else "-"
        mark = "  <- cane haptics (Adafruit)" if port.is_cane else ""
        typer.echo(f"{port.device:<24} {ids:<10} {port.description}{mark}")


@haptics_app.command("test")
def haptics_test(
    port: Annotated[str | None, typer.Option(
        help="Serial port of the device, or 'sim' for the simulated device; default: find "
             "the Trinket M0 by its USB ids.")] = None,
    hold: Annotated[float, typer.Option(help="Seconds each code is held.")] = 1.5,
    config: ConfigOption = None,
) -> None:
    """Play each turn code and the start/stop sequence, announcing each in text."""
    from haptics.driver import HapticDriver
    from haptics.selftest import run_self_test
    from haptics.simdevice import PtyHapticDevice
    from seatcane.config import load_config

    settings = load_config(config).haptics
    simulated = PtyHapticDevice() if port == "sim" else None
    chosen = simulated.port if simulated is not None else port or settings.port
    haptics = settings.model_copy(update={"port": chosen})

    def report(step: str) -> None:
        if simulated is not None:
            motors = simulated.motors
            typer.echo(f"    simulated motors after {step}: left {motors.left:>3}, "
                       f"right {motors.right:>3}")

    try:
        with HapticDriver(haptics) as driver:
            typer.echo(f"haptic device on {driver.port}, firmware "
                       f"{'.'.join(map(str, driver.device_version or ()))}")
            run_self_test(driver, lambda text: typer.echo(f"  {text}"), hold, report)
    finally:
        if simulated is not None:
            simulated.close()
    typer.echo("done: motors stopped")
