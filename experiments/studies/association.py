"""Landmark-association accuracy: our factor-graph association against the paper-style EKF
baseline, on the same observations, as the detector and odometry get worse and chairs denser.

One knob moves at a time from the simulator's defaults (a one-factor-at-a-time sweep):

* ``miss_rate``: the fraction of objects the detector misses in a frame;
* ``false_positive_rate``: false detections per frame (Poisson);
* ``cell``: the café's table spacing in metres — the chair density's knob (the plots use the
  resulting seats per m² of floor);
* ``drift``: a factor on every error term of the T265-like odometry (scale, turn scale,
  yaw-rate bias and its walk, increment noise), 1 being the default 1 %-of-distance drift.

Each trial is one café (``tables`` tables; the layout's seed is the repeat's, so every knob
value sees the same layouts), scanned from the start area and, with ``walk``, walked once
around along the walls — the revisits where association goes wrong. Both backends get the
identical planar frames (``seatcane.runners.slam_walk.run_slam``).
"""

from __future__ import annotations

from collections.abc import Mapping
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from experiments.studies import output
from experiments.studies.config import AssociationDesign
from experiments.studies.runner import Row, StudyError, Trial, trial_seed
from sim.config import OdometryConfig

STUDY = "association"


class Knob(StrEnum):
    MISS_RATE = "miss_rate"
    FALSE_POSITIVE_RATE = "false_positive_rate"
    CELL = "cell"
    DRIFT = "drift"


KNOB_LABELS = {Knob.MISS_RATE: "detector miss rate",
               Knob.FALSE_POSITIVE_RATE: "false positives per frame",
               Knob.CELL: "seats per m² (café table spacing)",
               Knob.DRIFT: "odometry drift (× the T265-like default)"}
# The figures each backend is scored on (seatcane.runners.slam_walk.figures).
METRICS = ("association_precision", "association_recall", "duplicate_landmarks",
           "missed_landmarks", "landmark_rmse_m", "seat_rmse_m")
BACKENDS = {"ours": "factor graph (ours)", "baseline_ekf": "EKF baseline (paper)"}
CSV_COLUMNS = ("key", "knob", "value", "repeat", "seed", "status", "seats_per_m2",
               *(f"{b}_{m}" for b in BACKENDS for m in METRICS), "error")


def knobs_of(design: AssociationDesign) -> dict[Knob, tuple[float, ...]]:
    """The design's knobs, each named as a :class:`Knob` (an unknown name is an error)."""
    knobs = {}
    for name, values in design.knobs.items():
        try:
            knobs[Knob(name)] = tuple(values)
        except ValueError:
            raise StudyError(f"unknown knob {name!r} (knobs: "
                             f"{', '.join(k.value for k in Knob)})") from None
    return knobs


def association_trials(design: AssociationDesign | None = None, seed: int = 0
                       ) -> list[Trial]:
    """The sweep's design: a trial per knob × value × repeat."""
    design = design or AssociationDesign()
    tables, walk = design.tables, design.walk
    trials = []
    for knob, values in knobs_of(design).items():
        for value in values:
            for repeat in range(design.seeds):
                key = f"{Knob(knob).value}={value:g}/cafe{tables}{'-walk' if walk else ''}" \
                      f"/r{repeat}"
                trials.append(Trial(STUDY, key, trial_seed(seed, key), {
                    "knob": Knob(knob).value, "value": float(value), "repeat": repeat,
                    "tables": tables, "walk": walk, "sim": design.sim}))
    return trials


def venue_spec(params: Mapping[str, Any]) -> str:
    cell = params["value"] if params["knob"] == Knob.CELL else None
    spec = f"cafe:size={params['tables']},seed={params['repeat']}"
    if cell is not None:
        spec += f",cell={cell:g}"
    return spec + (",loop=1" if params["walk"] else "")


def run_association_trial(trial: Trial) -> dict[str, Any]:
    """One café, both backends, on a worker."""
    from seatcane.config import SeatcaneConfig, with_simulation
    from seatcane.runners.slam_walk import run_slam
    from sim.config import SimConfig
    from sim.venues import load_venue

    p = trial.params
    knob, value = Knob(p["knob"]), float(p["value"])
    base = SimConfig.model_validate(p.get("sim") or {})
    detector, odometry = base.detector, base.odometry
    if knob is Knob.MISS_RATE:
        detector = detector.model_copy(update={"miss_rate": value})
    elif knob is Knob.FALSE_POSITIVE_RATE:
        detector = detector.model_copy(update={"false_positive_rate": value})
    elif knob is Knob.DRIFT:
        odometry = scaled_odometry(odometry, value)
    venue = load_venue(venue_spec(p))
    config = with_simulation(SeatcaneConfig(seed=trial.seed), base.model_copy(
        update={"detector": detector, "odometry": odometry}))
    run = run_slam(venue, config, walk_route=bool(p["walk"]))
    return {"venue": venue.name, "seats": len(venue.seats()),
            "seats_per_m2": round(len(venue.seats()) / venue.outline().area, 4),
            "frames": run.frames, "ours": run.ours, "baseline_ekf": run.baseline_ekf,
            "timing": {"step_ms": run.step_ms}}


def scaled_odometry(base: OdometryConfig, factor: float) -> OdometryConfig:
    """Every error term of the odometry scaled by ``factor`` (σs linearly)."""
    names = ("scale_error_sigma", "yaw_scale_error_sigma", "yaw_bias_sigma_deg_s",
             "yaw_bias_walk_deg_s_per_sqrt_s", "translation_noise_m_per_sqrt_m",
             "yaw_noise_deg_per_sqrt_s")
    return base.model_copy(update={name: getattr(base, name) * factor for name in names})


def _x(row: Row) -> float:
    """The knob's value on the plots' axis (density in seats per m² for the spacing)."""
    if row["params"]["knob"] == Knob.CELL:
        return float(row["result"]["seats_per_m2"])
    return float(row["params"]["value"])


def summarise(rows: list[Row]) -> dict[str, Any]:
    """Per knob and value: each backend's mean figures over the repeats that ran."""
    out: dict[str, Any] = {}
    for knob in Knob:
        mine = [r for r in rows if r["params"]["knob"] == knob]
        if not mine:
            continue
        per_value: list[dict[str, Any]] = []
        for value in sorted({r["params"]["value"] for r in mine}):
            group = [r for r in mine if r["params"]["value"] == value]
            ok = [r for r in group if r["status"] == "ok"]
            entry: dict[str, Any] = {"value": value, "trials": len(group),
                                     "failed": len(group) - len(ok)}
            if ok:
                entry["x"] = float(np.mean([_x(r) for r in ok]))
                for backend in BACKENDS:
                    entry[backend] = {m: output.finite_mean([r["result"][backend][m] for r in ok])
                                      for m in METRICS}
            per_value.append(entry)
        out[knob.value] = per_value
    return out


def headline(rows: list[Row]) -> dict[str, dict[str, float | None]]:
    """Each backend's figures over every trial that ran (all knobs together)."""
    ok = [r for r in rows if r["status"] == "ok"]
    return {backend: {m: output.finite_mean([r["result"][backend][m] for r in ok]) for m in METRICS}
            for backend in BACKENDS}


# The figures ours is compared to the EKF on, whether more is better, and the digits they
# are printed to: a loss is named only where it shows in the printed figures.
COMPARED = {"association_precision": (True, 3), "association_recall": (True, 3),
            "duplicate_landmarks": (False, 1), "landmark_rmse_m": (False, 3)}


def losses(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """Every sweep cell and figure where the EKF does better than ours, as printed."""
    found = []
    for knob, per_value in summary.items():
        for entry in per_value:
            if "ours" not in entry or "baseline_ekf" not in entry:
                continue
            for metric, (higher_is_better, digits) in COMPARED.items():
                ours, ekf = entry["ours"][metric], entry["baseline_ekf"][metric]
                if ours is None or ekf is None:
                    continue
                ours_shown, ekf_shown = round(ours, digits), round(ekf, digits)
                if (ekf_shown > ours_shown) if higher_is_better else (ekf_shown < ours_shown):
                    found.append({"knob": knob, "value": entry["value"], "metric": metric,
                                  "ours": ours, "baseline_ekf": ekf})
    return found


def report(rows: list[Row]) -> dict[str, Any]:
    summary = summarise(rows)
    return {"study": STUDY, "summary": summary, "headline": headline(rows),
            "losses": losses(summary), "trials": flat_rows(rows),
            "failed": output.failures(rows)}


def flat_rows(rows: list[Row]) -> list[dict[str, Any]]:
    flat = []
    for row in rows:
        p, r = row["params"], row["result"] or {}
        entry: dict[str, Any] = {"key": row["key"], "knob": p["knob"], "value": p["value"],
                                 "repeat": p["repeat"], "seed": row["seed"],
                                 "status": row["status"], "seats_per_m2": r.get("seats_per_m2")}
        for backend in BACKENDS:
            for metric in METRICS:
                entry[f"{backend}_{metric}"] = (r.get(backend) or {}).get(metric)
        entry["error"] = output.error_text(row)
        flat.append(entry)
    return flat


def write_csv(data: dict[str, Any], path: Path) -> Path:
    return output.write_csv(data["trials"], CSV_COLUMNS, path)


def table(data: dict[str, Any]) -> str:
    """Each backend over every trial, then per knob value: ours | the EKF's."""
    n = output.number
    rows = [("backend", "precision", "recall", "duplicates", "missed", "landmark RMSE",
             "seat RMSE")]
    for backend, label in BACKENDS.items():
        h = data["headline"][backend]
        rows.append((label, n(h["association_precision"], 3), n(h["association_recall"], 3),
                     n(h["duplicate_landmarks"], 2), n(h["missed_landmarks"], 2),
                     n(h["landmark_rmse_m"], 3, " m"), n(h["seat_rmse_m"], 3, " m")))
    lines = output.text_table(rows)

    def cell(figures: dict[str, float | None]) -> str:
        return " / ".join(n(figures[metric], digits) for metric, (_, digits) in COMPARED.items())

    for knob, per_value in data["summary"].items():
        lines.append("")
        lines.append(f"{KNOB_LABELS[Knob(knob)]} ({knob}): precision / recall / duplicates / "
                     "landmark RMSE, ours | EKF")
        for entry in per_value:
            if "ours" not in entry:
                lines.append(f"  {entry['value']:>6g}: all {entry['trials']} failed")
                continue
            failed = f"  ({entry['failed']} failed)" if entry["failed"] else ""
            lines.append(f"  {entry['value']:>6g}: {cell(entry['ours'])}  |  "
                         f"{cell(entry['baseline_ekf'])}{failed}")
    lines.append("")
    lost = data["losses"] if "losses" in data else losses(data["summary"])  # older files
    if lost:
        lines.append(f"where the EKF does better ({len(lost)} of the cells' figures):")
        for loss in lost:
            digits = COMPARED[loss["metric"]][1]
            lines.append(f"  {loss['knob']}={loss['value']:g}: {loss['metric']} "
                         f"{n(loss['ours'], digits)} against {n(loss['baseline_ekf'], digits)}")
    else:
        lines.append("ours is at least as good as the EKF in every cell, on every figure")
    lines.extend(output.failure_lines(data["failed"]))
    return "\n".join(lines)


def plot(data: dict[str, Any], out_dir: Path) -> list[Path]:
    """One PNG per metric: the metric against each knob, ours and the EKF's."""
    from experiments.studies.plots import panel_curves

    paths = []
    for metric in METRICS:
        panels: dict[str, dict[str, list[tuple[float, float]]]] = {}
        for knob, per_value in data["summary"].items():
            panels[knob] = {label: [(e["x"], e[backend][metric]) for e in per_value
                                    if backend in e and e[backend][metric] is not None]
                            for backend, label in BACKENDS.items()}
        paths.append(panel_curves(
            panels, out_dir / f"association_{metric}.png",
            title=f"{metric.replace('_', ' ')} against each knob",
            xlabels={k.value: KNOB_LABELS[k] for k in Knob}, ylabel=metric.replace("_", " ")))
    return paths
