"""``seatcane nav plan`` and ``seatcane social score``: planning and seat choice on a venue's
true map (or, for planning, a ROS map)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from seatcane.cli.base import App, ConfigOption, VenueOption, floats
from seatcane_common.errors import SeatcaneError

nav_app = App(help="Navigation: plan a path to a seat.")
social_app = App(help="Seat choice: anchor and proximity scores.")


@nav_app.command("plan")
def nav_plan(
    venue: Annotated[str | None, typer.Option(help="Plan on this venue's true map.")] = None,
    map_file: Annotated[Path | None, typer.Option("--map", help="A ROS map_server YAML.")]
    = None,
    start: Annotated[str | None, typer.Option(help="x,y,yaw (default: the venue's start).")]
    = None,
    goal: Annotated[str | None, typer.Option(help="x,y to reach.")] = None,
    seat: Annotated[str | None, typer.Option(help="Venue object id of the seat to reach.")]
    = None,
    seed: Annotated[int | None, typer.Option(
        help="Planner seed (default: the configuration's navigation.seed).")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the plan here.")]
    = None,
    png: Annotated[Path | None, typer.Option(help="Draw grid, tree, raw and pruned path.")]
    = None,
    config: ConfigOption = None,
) -> None:
    """Plan with the configured OMPL planner (BIT* by default) and the paper's pruning;
    print the path, its length against the shortest, and the verbal overview."""
    from seatcane.config import load_config
    from seatcane.runners.nav_venue import plan_in_venue, plan_on
    from sim.venues import load_venue
    from slam.grid.map_io import load_ros_map

    if (venue is None) == (map_file is None):
        raise SeatcaneError("give exactly one of --venue and --map")
    if (goal is None) == (seat is None):
        raise SeatcaneError("give exactly one of --goal and --seat")
    start_pose = floats(start, 3, "--start")
    goal_xy = floats(goal, 2, "--goal")
    navigation = load_config(config).navigation
    if seed is not None:
        navigation = navigation.model_copy(update={"seed": seed})
    if venue is not None:
        run = plan_in_venue(load_venue(venue), navigation,
                            start=start_pose,  # type: ignore[arg-type]
                            goal=goal_xy, seat_id=seat, png=png)  # type: ignore[arg-type]
    else:
        if seat is not None:
            raise SeatcaneError("--seat needs --venue (a map file has no seats)")
        if start_pose is None:
            raise SeatcaneError("--start is needed with --map")
        assert map_file is not None
        run = plan_on(load_ros_map(map_file), start_pose, navigation,  # type: ignore[arg-type]
                      goal=goal_xy, png=png)  # type: ignore[arg-type]
    plan = run.plan
    if not plan.found:
        typer.echo(f"no path: {plan.reason.value if plan.reason else 'unknown'}")
    else:
        points = " → ".join(f"({p[0]:.2f}, {p[1]:.2f})" for p in plan.waypoints)
        typer.echo(f"path: {points}")
        ratio = f"{plan.length_m / run.shortest_m:.3f}" if run.shortest_m > 0 else "-"
        typer.echo(f"length {plan.length_m:.2f} m (shortest {run.shortest_m:.2f} m, ratio "
                   f"{ratio}); planned in {plan.plan_ms:.0f} ms")
        typer.echo(f'overview: "{run.overview}"')
    if json_out is not None:
        json_out.write_text(json.dumps(run.to_json(), indent=2))
    if png is not None:
        typer.echo(f"wrote {png}")
    if not plan.found:
        raise typer.Exit(1)


@social_app.command("score")
def social_score(
    venue: VenueOption,
    user: Annotated[str | None, typer.Option(help="x,y,yaw (default: the venue's start).")]
    = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the ranking here.")]
    = None,
    config: ConfigOption = None,
) -> None:
    """Score the venue's seats from its true map and print the ranking and the choice."""
    from seatcane.config import load_config
    from seatcane.runners.social_venue import score_venue, selection_json
    from sim.venues import load_venue

    pose = floats(user, 3, "--user")
    settings = load_config(config)
    selection = score_venue(load_venue(venue), pose,  # type: ignore[arg-type]
                            settings.social, settings.semantics.roles)
    typer.echo(f"{'seat':<8} {'score':>6} {'anchor':>7} {'proximity':>9}  "
               f"{'conv.':>6} {'intim.':>7} {'occup.':>7} {'succ.':>6}  verdict")
    for s in selection.ranking:
        score = f"{s.score:6.3f}" if s.score is not None else "     -"
        share = f"{s.proximity:9.3f}" if s.proximity is not None else "        -"
        t = s.terms
        typer.echo(f"{s.id:<8} {score} {s.anchor:7.3f} {share}  {t.convenience:6.2f} "
                   f"{t.intimacy:7.2f} {t.occupied:7.2f} {t.success:6.2f}  {s.verdict.value}")
    typer.echo(f"chosen: {selection.chosen or 'none'} ({selection.reason})")
    if json_out is not None:
        json_out.write_text(json.dumps(selection_json(selection), indent=2))
