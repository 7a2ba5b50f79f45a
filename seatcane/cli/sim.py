"""``seatcane sim``: the simulator's venues, renders and generators."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from seatcane.cli.base import App, ConfigOption, SeedOption, VenueOption
from seatcane_common.errors import SeatcaneError

app = App(help="The simulator: venues, rendering.")


@app.command("venues")
def sim_venues() -> None:
    """List the built-in venues."""
    from sim.venues import builtin_venue_names, load_venue

    for name in builtin_venue_names():
        venue = load_venue(name)
        seats = len(venue.seats())
        typer.echo(f"{name:<8} {len(venue.objects):>3} objects, {seats:>3} seats  "
                   f"{venue.description}")


@app.command("render")
def sim_render(
    venue: VenueOption,
    out: Annotated[Path, typer.Option(help="Folder for the PNGs.")],
    seed: SeedOption = None,
    config: ConfigOption = None,
) -> None:
    """Render the view from the start pose: color.png, depth.png, instances.png, topdown.png."""
    from seatcane.config import load_config, simulation
    from sim.render import render_venue
    from sim.venues import load_venue

    settings = load_config(config, {} if seed is None else {"seed": seed}, simulated=True)
    sim = simulation(settings)
    summary, _ = render_venue(load_venue(venue), out, seed=settings.seed,
                              camera=sim.camera.model_copy(update={"render_color": True}),
                              cane=settings.cane)
    visible = ", ".join(f"{k} ({v} px)" for k, v in summary.visible.items()) or "no object"
    typer.echo(f"{summary.venue}: {visible}; valid depth {summary.valid_depth_fraction:.1%}")
    for path in summary.files:
        typer.echo(f"  wrote {path}")


@app.command("generate")
def sim_generate(
    kind: Annotated[str, typer.Argument(help="cafe, floor, row, lounge or classroom")],
    out: Annotated[Path, typer.Option(help="Venue YAML file to write.")],
    seed: Annotated[int, typer.Option(help="Random seed of the layout.")] = 0,
    size: Annotated[int | None, typer.Option(
        help="Tables (cafe), rooms per side (floor), chairs (row), groups (lounge) or rows "
             "of desks (classroom).")] = None,
) -> None:
    """Write a generated venue as YAML, with the seat the ground-truth scorer prefers from
    its start as ``expected.preferred``."""
    from seatcane.runners.social_venue import with_expected_seat
    from sim.venues.generate import GENERATORS, write_venue_yaml

    if kind not in GENERATORS:
        raise SeatcaneError(f"unknown generator {kind!r} (known: {', '.join(GENERATORS)})")
    params: dict[str, int] = {"seed": seed}
    if size is not None:
        params["size"] = size
    venue = write_venue_yaml(with_expected_seat(GENERATORS[kind](**params)), out)
    typer.echo(f"wrote {out}: {len(venue.objects)} objects, {len(venue.seats())} seats")
