"""Mapping large venues: generated multi-room floors (a corridor loop) and cafés (a loop along
the walls), with and without loop closure — ATE, landmark RMSE, and the step time as the
graph grows.

The odometry is the drifting one that loop closure is for: RGB-D odometry without an IMU,
whose heading wanders with a small scale error, the backend told so — the design's
``RgbdOdometryProfile``, as ``experiments/floor_loop.py`` walks it. Each trial scans at the
start, then walks the venue's loop once; the odometry ATE is the same walk's dead reckoning.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.studies import output
from experiments.studies.config import RgbdOdometryProfile, VenueDesign
from experiments.studies.runner import Row, StudyError, Trial, trial_seed

STUDY = "venues"
CSV_COLUMNS = ("key", "venue", "loop_closure", "repeat", "seed", "status", "keyframes",
               "ate_rmse_m", "odometry_ate_rmse_m", "landmark_rmse_m", "seat_rmse_m",
               "loop_closures", "association_precision", "duplicate_landmarks", "step_p50_ms",
               "step_p99_ms", "error")


def venue_trials(design: VenueDesign | None = None, seed: int = 0) -> list[Trial]:
    """A trial per venue × loop closure on/off × repeat (the repeat is the layout's seed)."""
    design = design or VenueDesign()
    trials = []
    for family in design.venues:
        if "seed=" in family:
            raise StudyError(f"{family}: give venues without a seed (the repeats set it)")
        for repeat in range(design.seeds):
            # With and without loop closure share the seed: the same odometry, the same
            # detections — a paired comparison.
            paired = trial_seed(seed, f"{family}/r{repeat}")
            for closure in (True, False):
                key = f"{family}/{'lc' if closure else 'no-lc'}/r{repeat}"
                trials.append(Trial(STUDY, key, paired, {
                    "venue": family, "loop_closure": closure, "repeat": repeat,
                    "odometry": design.odometry.model_dump(),
                    "keyframe_bin": design.keyframe_bin, "sim": design.sim}))
    return trials


def venue_spec(params: Mapping[str, Any]) -> str:
    family = str(params["venue"])
    joiner = "," if ":" in family else ":"
    return f"{family}{joiner}seed={params['repeat']}"


def run_venue_trial(trial: Trial) -> dict[str, Any]:
    """One venue walked once, on a worker."""
    from seatcane.config import SeatcaneConfig, with_simulation
    from seatcane.runners.slam_walk import run_slam
    from sim.config import SimConfig
    from sim.venues import load_venue
    from slam.landmarks.config import LoopClosureConfig, SlamConfig

    p = trial.params
    venue = load_venue(venue_spec(p))
    if not venue.route:
        raise StudyError(f"{venue.name} has no walking route: a venue study walks a loop "
                         "(a café needs loop=1)")
    profile = RgbdOdometryProfile.model_validate(p["odometry"])
    backend = SlamConfig(odometry=profile.backend(),
                         loop_closure=LoopClosureConfig(enabled=bool(p["loop_closure"])))
    base = SimConfig.model_validate(p.get("sim") or {})
    config = with_simulation(SeatcaneConfig(seed=trial.seed, slam=backend), base.model_copy(
        update={"odometry": profile.simulated(base.odometry)}))
    run = run_slam(venue, config, walk_route=True)
    ours = run.ours
    return {"venue": venue.name, "seats": len(venue.seats()),
            "route_m": round(_length(venue.route), 2), "frames": run.frames,
            "keyframes": int(ours["keyframes"]), "ate_rmse_m": ours["ate_rmse_m"],
            "odometry_ate_rmse_m": run.odometry_ate_rmse_m,
            "landmark_rmse_m": ours["landmark_rmse_m"], "seat_rmse_m": ours["seat_rmse_m"],
            "loop_closures": int(ours["loop_closures"]),
            "place_matches": int(ours["place_matches"]),
            "place_registrations": int(ours["place_registrations"]),
            "place_wait_s": float(ours["place_wait_s"]),
            "association_precision": ours["association_precision"],
            "association_recall": ours["association_recall"],
            "duplicate_landmarks": int(ours["duplicate_landmarks"]),
            "landmarks": int(ours["landmarks"]),
            "timing": {"step_ms": run.step_ms,
                       "by_keyframes": step_curve(run.steps, int(p["keyframe_bin"]))}}


def step_curve(steps: Sequence[tuple[int, float, float]], bin_size: int
               ) -> list[list[float | None]]:
    """[keyframes, median step ms, p95 step ms, median iSAM2 ms] per bin of keyframes."""
    bins: dict[int, list[tuple[float, float]]] = {}
    for keyframes, step_ms, isam_ms in steps:
        bins.setdefault(keyframes // bin_size, []).append((step_ms, isam_ms))
    curve: list[list[float | None]] = []
    for index in sorted(bins):
        step = np.array([s for s, _ in bins[index]])
        isam = np.array([i for _, i in bins[index] if math.isfinite(i)])
        curve.append([(index + 0.5) * bin_size, round(float(np.median(step)), 3),
                      round(float(np.percentile(step, 95)), 3),
                      round(float(np.median(isam)), 3) if len(isam) else None])
    return curve


def _length(route: Sequence[Sequence[float]]) -> float:
    return float(sum(math.dist(a, b) for a, b in itertools.pairwise(route)))


def summarise(rows: list[Row]) -> dict[str, Any]:
    """Per venue: the mean figures with and without loop closure, and their ATE ratio."""
    out: dict[str, Any] = {}
    for family in dict.fromkeys(r["params"]["venue"] for r in rows):
        entry: dict[str, Any] = {}
        for closure in (True, False):
            group = [r for r in rows if r["params"]["venue"] == family
                     and r["params"]["loop_closure"] is closure]
            ok = [r["result"] for r in group if r["status"] == "ok"]
            entry["with" if closure else "without"] = {
                "trials": len(group), "failed": len(group) - len(ok),
                **{m: output.finite_mean([r[m] for r in ok]) for m in (
                    "ate_rmse_m", "odometry_ate_rmse_m", "landmark_rmse_m", "seat_rmse_m",
                    "loop_closures", "keyframes", "duplicate_landmarks",
                    "association_precision", "route_m", "place_registrations",
                    "place_wait_s")},
                "step_p50_ms": output.finite_mean([r["timing"]["step_ms"]["p50"] for r in ok]),
                "step_p99_ms": output.finite_mean([r["timing"]["step_ms"]["p99"] for r in ok])}
        with_, without = entry["with"]["ate_rmse_m"], entry["without"]["ate_rmse_m"]
        entry["ate_ratio"] = with_ / without if with_ is not None and without else None
        out[family] = entry
    return out


def report(rows: list[Row]) -> dict[str, Any]:
    return {"study": STUDY, "summary": summarise(rows), "trials": flat_rows(rows),
            "failed": output.failures(rows)}


def flat_rows(rows: list[Row]) -> list[dict[str, Any]]:
    flat = []
    for row in rows:
        p, r = row["params"], row["result"] or {}
        step = (r.get("timing") or {}).get("step_ms") or {}
        flat.append({"key": row["key"], "venue": p["venue"], "loop_closure": p["loop_closure"],
                     "repeat": p["repeat"], "seed": row["seed"], "status": row["status"],
                     **{c: r.get(c) for c in CSV_COLUMNS[6:15]},
                     "step_p50_ms": step.get("p50"), "step_p99_ms": step.get("p99"),
                     "error": output.error_text(row)})
    return flat


def write_csv(data: dict[str, Any], path: Path) -> Path:
    return output.write_csv(data["trials"], CSV_COLUMNS, path)


def table(data: dict[str, Any]) -> str:
    n = output.number
    rows = [("venue", "route", "keyframes", "ATE with LC", "ATE without", "ratio",
             "odometry ATE", "landmark RMSE with / without", "closures", "step p50 / p99",
             "registrations (loop waited)")]
    for family, e in data["summary"].items():
        w, wo = e["with"], e["without"]
        rows.append((family, n(w["route_m"], 0, " m"), n(w["keyframes"], 0),
                     n(w["ate_rmse_m"], 3, " m"), n(wo["ate_rmse_m"], 3, " m"),
                     n(e["ate_ratio"], 2), n(w["odometry_ate_rmse_m"], 3, " m"),
                     f"{n(w['landmark_rmse_m'], 3)} / {n(wo['landmark_rmse_m'], 3)} m",
                     n(w["loop_closures"], 1),
                     f"{n(w['step_p50_ms'], 2)} / {n(w['step_p99_ms'], 1)} ms",
                     f"{n(w['place_registrations'], 1)} ({n(w['place_wait_s'], 2, ' s')})"))
    return "\n".join([*output.text_table(rows), *output.failure_lines(data["failed"])])


def plot(rows: list[Row], data: dict[str, Any], out_dir: Path) -> list[Path]:
    """ATE and landmark RMSE per venue (with / without loop closure, and the odometry), and
    the step time against the number of keyframes."""
    from experiments.studies.plots import curves, grouped_bars

    ok = [r for r in rows if r["status"] == "ok"]
    families = list(data["summary"])

    def per_venue(metric: str, closure: bool) -> dict[str, list[float]]:
        return {f: [r["result"][metric] for r in ok if r["params"]["venue"] == f
                    and r["params"]["loop_closure"] is closure
                    and r["result"][metric] is not None] for f in families}

    paths = [
        grouped_bars({"with loop closure": per_venue("ate_rmse_m", True),
                      "without": per_venue("ate_rmse_m", False),
                      "odometry alone": per_venue("odometry_ate_rmse_m", False)},
                     families, out_dir / "venues_ate.png",
                     title="Trajectory error (ATE) per venue", ylabel="ATE RMSE (m)"),
        grouped_bars({"with loop closure": per_venue("landmark_rmse_m", True),
                      "without": per_venue("landmark_rmse_m", False)},
                     families, out_dir / "venues_landmark_rmse.png",
                     title="Landmark error per venue", ylabel="landmark RMSE (m)"),
    ]
    step: dict[str, list[tuple[float, float]]] = {}
    isam: dict[str, list[tuple[float, float]]] = {}
    for row in ok:
        if not row["params"]["loop_closure"]:
            continue
        label = f"{row['params']['venue']} r{row['params']['repeat']}"
        curve = row["result"]["timing"]["by_keyframes"]
        step[label] = [(c[0], c[1]) for c in curve]
        isam[f"{label} (iSAM2)"] = [(c[0], c[3]) for c in curve if c[3] is not None]
    paths.append(curves({**step, **isam}, out_dir / "venues_step_time.png",
                        title="Step time against the graph's size (loop closure on)",
                        xlabel="keyframes", ylabel="median ms per frame", log_y=True))
    return paths
