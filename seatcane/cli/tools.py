"""``seatcane detect``, ``models``, ``tum-to-db3`` and ``haptics``: the detector on images,
the model files, a TUM folder as a RealSense recording, and the handle."""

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
    depth: Annotated[list[Path] | None, typer.Option(
        "--depth", help="A depth image registered to the colour image (16-bit PNG or PGM), "
                        "one per image, in order: each detection gets its camera-frame "
                        "position.")] = None,
    depth_scale: Annotated[float, typer.Option(
        help="Depth units per metre: 5000 for TUM, 1000 for millimetres.")] = 1000.0,
    intrinsics: Annotated[str | None, typer.Option(
        help="fx,fy,cx,cy of the colour camera (needed with --depth).")] = None,
    segmenter: Annotated[str | None, typer.Option(
        help="The segmenter's TFLite file, or 'none' for boxes only (default: the "
             "configured one).")] = None,
    camera_height: Annotated[float | None, typer.Option(
        min=0.0, help="The camera's height above the floor, m (with --camera-pitch; "
                      "default: the floor is fitted to each depth image).")] = None,
    camera_pitch: Annotated[float, typer.Option(
        help="The camera's pitch down, degrees (with --camera-height).")] = 0.0,
    no_floor: Annotated[bool, typer.Option(
        "--no-floor", help="Do not remove the floor before projecting.")] = False,
    model: Annotated[Path | None, typer.Option(help="ONNX model (default: the configured one).")]
    = None,
    names: Annotated[Path | None, typer.Option(help="Class names, one a line.")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the detections here.")]
    = None,
    png_out: Annotated[Path | None, typer.Option(
        "--png", help="Draw boxes and masks: a file for one image, a folder for several.")]
    = None,
    config: ConfigOption = None,
) -> None:
    """Run the detector (and the segmenter) on images; with depth, place each detection."""
    from seatcane.config import load_config
    from seatcane.detect_images import DetectOptions, detect_images, parse_intrinsics

    settings = load_config(config).semantics
    detector = settings.detector.updated(**{
        key: value for key, value in (("model_path", model), ("class_names_path", names))
        if value is not None})
    segmentation = settings.segmenter
    if segmenter is not None:
        segmentation = segmentation.updated(**(
            {"kind": "none"} if segmenter == "none"
            else {"kind": "deeplab", "model_path": Path(segmenter)}))
    if depth and len(depth) != len(images):
        raise SeatcaneError(f"{len(images)} images but {len(depth)} --depth files: give one "
                            "depth image per colour image, in order")
    if depth and intrinsics is None:
        raise SeatcaneError("--depth needs --intrinsics fx,fy,cx,cy")
    options = DetectOptions(
        detector=detector, segmenter=segmentation, projection=settings.projection,
        roles=settings.roles, floor_fit=settings.floor_fit, depth_scale=depth_scale,
        intrinsics=parse_intrinsics(intrinsics) if intrinsics else None,
        camera_height_m=camera_height, camera_pitch_deg=camera_pitch, remove_floor=not no_floor)
    results = detect_images(images, depth or None, options, png_out)
    for result in results:
        dropped = sum(1 for row in result["detections"] if "dropped" in row)
        typer.echo(f"{result['image']}: {len(result['detections'])} detections"
                   + (f", {dropped} dropped" if dropped else ""))
        for row in result["detections"]:
            where = ""
            if "position_m" in row:
                x, y, z = row["position_m"]
                where = f"  at ({x:+.2f}, {y:+.2f}, {z:.2f}) m, footprint " \
                        f"{row['footprint_radius_m']:.2f} m"
            elif "dropped" in row:
                where = f"  dropped: {row['dropped']}"
            typer.echo(f"  {row['class']:<14} {row['score']:.2f}  {row['box']}  "
                       f"mask {row['mask_pixels']} ({row['mask']}){where}")
    if json_out is not None:
        json_out.write_text(json.dumps(results, indent=2))


def tum_to_db3(
    folder: Annotated[Path, typer.Argument(help="A TUM RGB-D folder.")],
    file: Annotated[Path, typer.Argument(help="The .db3 to write.")],
    intrinsics: Annotated[str | None, typer.Option(
        help="fx,fy,cx,cy or a file 'fx fy cx cy' (default: the folder's intrinsics.txt, "
        "else freiburg1's).")] = None,
    frames: Annotated[int | None, typer.Option(help="The first N frames only.")] = None,
) -> None:
    """Write a TUM folder as a RealSense recording (librealsense's software device and
    recorder): play it with seatcane run --source bag:FILE."""
    from seatcane.sources.bag_writer import tum_to_db3 as write
    from seatcane.sources.tum import intrinsics_option

    if frames is not None and frames < 1:
        raise SeatcaneError(f"--frames must be at least 1, got {frames}")
    written = write(folder, file, None if intrinsics is None else intrinsics_option(intrinsics),
                    frames)
    typer.echo(f"Wrote {file} ({written} frames)")


def models(config: ConfigOption = None) -> None:
    """List the model files: where each is found, by the search order (configuration,
    $SEATCANE_MODELS, the user data folder, ../shared/data), or that it is missing."""
    from seatcane.config import load_config
    from semantics.backends import segmenter_file
    from semantics.models import ModelFile, locate, search_folders

    settings = load_config(config).semantics
    segmenter = segmenter_file(settings.segmenter)
    # A configured segmenter path stands for the file of the configured width.
    configured = {ModelFile.DETECTOR: settings.detector.model_path,
                  ModelFile.DETECTOR_NAMES: settings.detector.class_names_path,
                  segmenter: settings.segmenter.model_path,
                  ModelFile.SEGMENTER_LABELS: settings.segmenter.labels_path}
    typer.echo("search order: configuration, then " + ", ".join(
        f"{folder} ({place.value})" for folder, place in search_folders()))
    typer.echo(f"segmenter: {settings.segmenter.kind.value}, {settings.segmenter.width.value} "
               f"width ({segmenter.value})")
    for file in ModelFile:
        found = locate(file, configured.get(file))
        where = f"{found.path}  [{found.place.value}]" if found.path is not None and \
            found.place is not None else "MISSING (tried " + ", ".join(map(str, found.tried)) + ")"
        typer.echo(f"{file.value:<42} {where}")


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
