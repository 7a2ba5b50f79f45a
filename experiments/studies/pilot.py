"""The paper's pilot study (Sec. VI), reproduced in simulation with simulated participants.

Protocol, as the paper's: each participant does six scenarios — rooms 1–3 × the verbal
overview on and off — in a random order, each starting in the grey start area with a random
orientation, scanning by turning in place, then walking by the haptic codes, with a 2.5 min
cut-off. Each participant has their own walking speed, turning speed (when told to turn, and
while scanning), reaction delay to a new code and veer (heading noise), drawn once per
participant from the design's ranges (``experiments.studies.config.ParticipantRanges``).
``seeds`` > 1 repeats each scenario with other noise.

What is measured, as the paper measures it:

* ``seat_found``: the participant's cane touched a seat within the cut-off (the paper's
  "success rate in finding a seat"; the system having chosen one is ``seat_chosen``).
* ``socially_preferred``: the seat found is the venue's expected (socially preferred) one.
  The paper's 83.3 % is 20 of the 24 scenarios in rooms 2 and 3 (room 1 has one chair), so
  ``preferred_rate`` counts the rooms with a choice of free seats only.
* ``navigation_time_s``: from the end of the start sequence ("the moment the user is able to
  begin moving, after ... the start sequence has been communicated") to the cane's contact
  with the seat. (``run.json``'s own ``navigation_time_s`` starts at the start sequence.)
* ``obstacles_touched``: how many obstacles (objects, walls, people; the goal aside) the
  body or the cane touched during the walk — what Fig. 7 plots ("the average number of
  obstacles the users physically interacted with"). ``collisions`` counts the touches
  (debounced: one held contact is one), as ``run.json`` does; ``body_contacts`` the touches
  of the body alone (a walker stopped by an obstacle, not the cane finding it).
  ``obstacles_touched_by_phase`` says where each was first touched: at the turn in place
  before the first step, at a later turn in place, walking, or standing (they sum to it).

The simulated participant does not listen: the verbal condition changes what is said, not the
walk, so on/off differ by their noise only. The paper saw its users do better without it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from experiments.studies import output
from experiments.studies.config import PAPER_ROOMS, ParticipantRanges, PilotDesign
from experiments.studies.runner import Row, StudyError, Trial, config_digest, trial_seed
from seatcane.config import SeatcaneConfig, resolve_simulation
from seatcane.run import reproducible_config
from seatcane.session import SessionState
from sim.user import Phase

STUDY = "pilot"

# The paper's figures (Sec. VI-C): n = 6 participants × 6 scenarios. Fig. 7 plots the mean
# contacts per scenario without printing them ("often ... not a single collision").
PAPER: dict[str, float | None] = {
    "seat_found_rate": 1.0,            # "100 % success rate in finding a seat"
    "preferred_rate": 20 / 24,         # 10/12 in room 2 and 10/12 in room 3: 83.3 %
    "mean_navigation_time_s": 45.0,    # "within 45 seconds on average"
    "mean_collisions": None,           # Fig. 7: bars only, mostly 0–1 per scenario
    "mean_obstacles_touched": None,    # what Fig. 7's bars measure
}
PAPER_PER_ROOM_PREFERRED = {"room2": 10 / 12, "room3": 10 / 12}
PAPER_TRIALS = 36

SCENARIO_COLUMNS = ("key", "user", "room", "verbal", "order", "seed", "status",
                    "seat_found", "socially_preferred", "navigation_time_s", "collisions",
                    "obstacles_touched", "body_contacts", "cane_contacts", "people_contacts",
                    "scan_time_s", "seat_chosen", "goal",
                    "final_state", "error")


def draw_participant(rng: np.random.Generator, ranges: ParticipantRanges | None = None
                     ) -> dict[str, float]:
    """One simulated participant's abilities."""
    ranges = ranges or ParticipantRanges()

    def uniform(bounds: tuple[float, float]) -> float:
        return round(float(rng.uniform(*bounds)), 3)

    return {"walking_speed_m_s": uniform(ranges.walking_speed_m_s),
            "turn_rate_deg_s": uniform(ranges.turn_rate_deg_s),
            "reaction_delay_s": uniform(ranges.reaction_delay_s),
            "heading_noise_deg_per_sqrt_s": uniform(ranges.heading_noise_deg_per_sqrt_s),
            "scan_turn_rate_deg_s": uniform(ranges.scan_turn_rate_deg_s)}


def pilot_trials(config: SeatcaneConfig, design: PilotDesign | None = None, seed: int = 0
                 ) -> list[Trial]:
    """The study's design: a trial per participant × room × verbal condition × repeat. Keys and
    seeds do not depend on which rooms or how many participants are asked for, so a smaller
    study's trials are the same trials as a larger one's."""
    design = design or PilotDesign()
    unknown = sorted(set(design.rooms) - set(PAPER_ROOMS))
    if unknown:
        raise StudyError(f"the pilot's rooms are {', '.join(PAPER_ROOMS)}: not {unknown}")
    rooms = design.rooms
    digest = config_digest(resolve_simulation(config).model_dump(mode="json"))
    trials = []
    for user in range(1, design.users + 1):
        participant = draw_participant(np.random.default_rng(trial_seed(seed, f"u{user:02d}")),
                                       design.participants)
        scenarios = [(room, verbal) for room in PAPER_ROOMS for verbal in (True, False)]
        order_rng = np.random.default_rng(trial_seed(seed, f"u{user:02d}/order"))
        order = {s: k + 1 for k, s in enumerate(
            scenarios[i] for i in order_rng.permutation(len(scenarios)))}
        for room, verbal in sorted(scenarios, key=order.__getitem__):
            if room not in rooms or verbal not in design.verbal:
                continue
            for repeat in range(design.seeds):
                key = f"u{user:02d}/{room}/{'verbal' if verbal else 'silent'}/r{repeat}"
                trials.append(Trial(STUDY, key, trial_seed(seed, key), {
                    "user": user, "room": room, "verbal": verbal, "order": order[room, verbal],
                    "repeat": repeat, "participant": participant, "config": digest}))
    return trials


def trial_config(config: SeatcaneConfig, trial: Trial) -> SeatcaneConfig:
    """The session's configuration for one trial."""
    p = trial.params
    person = p["participant"]
    data = resolve_simulation(config).model_dump(mode="json")
    data["venue"] = p["room"]
    data["seed"] = trial.seed
    data["session"].update(verbal_overview=p["verbal"], speech=False)
    data["sim"]["user"].update(
        walking_speed_m_s=person["walking_speed_m_s"], turn_rate_deg_s=person["turn_rate_deg_s"],
        reaction_delay_s=person["reaction_delay_s"],
        heading_noise_deg_per_sqrt_s=person["heading_noise_deg_per_sqrt_s"])
    data["sim"]["scan"]["turn_rate_deg_s"] = person["scan_turn_rate_deg_s"]
    # Plans bounded by iterations, not by the clock: a trial plans the same on any machine.
    return reproducible_config(SeatcaneConfig.model_validate(data))


def run_pilot_trial(config_data: dict[str, Any], trial: Trial) -> dict[str, Any]:
    """One scenario (on a worker): the session on the simulated room, walked by the trial's
    participant."""
    from seatcane.runners.sim_session import run_simulated_session
    from sim.venues import load_venue

    config = trial_config(SeatcaneConfig.model_validate(config_data), trial)
    venue = load_venue(config.venue)
    report = run_simulated_session(config, venue=venue).report
    free = [s.id for s in venue.seats() if s.id not in venue.occupied_seats()]
    found = bool(report["reached"])
    return {
        "seat_found": found,
        "socially_preferred": found and bool(report["socially_preferred"]),
        "navigation_time_s": _walking_time(report) if found else None,
        "collisions": int(report["collisions"]),
        "obstacles_touched": int(report["obstacles_touched"]),
        "obstacles_touched_by_phase": report["obstacles_touched_by_phase"],
        "body_contacts": int(report["body_contacts"]),
        "cane_contacts": int(report["cane_contacts"]),
        "people_contacts": int(report["people_contacts"]),
        "scan_time_s": _round(report["scan_time_s"]),
        "seat_chosen": bool(report["seat_found"]),
        "goal": (report["goal"] or {}).get("matched_object_id"),
        "choice_of_seats": len(free) > 1,
        "final_state": report["final_state"],
        "slam": report["slam"],
        "timing": {"frame_p50_ms": report["timing_ms"]["frame_p50"],
                   "frame_p95_ms": report["timing_ms"]["frame_p95"]},
    }


def _walking_time(report: dict[str, Any]) -> float | None:
    """The paper's navigation time: ``run.json``'s (from the start of the start sequence)
    less the sequence itself (until guiding began)."""
    first: dict[str, float] = {}
    for entry in report["states"]:
        first.setdefault(entry["state"], entry["t"])
    if report["navigation_time_s"] is None or SessionState.GUIDING not in first:
        return None
    sequence = first[SessionState.GUIDING] - first[SessionState.START]
    # The cane may touch the seat while the start sequence plays (the scan ended beside it):
    # the walk then took no time.
    return _round(max(report["navigation_time_s"] - sequence, 0.0))


def _round(value: float | None) -> float | None:
    return None if value is None else round(float(value), 3)


# --- the summary ----------------------------------------------------------------------------
def summarise(rows: list[Row]) -> dict[str, Any]:
    """The paper's four figures over the trials that ran, and how many did not."""
    ok = [r for r in rows if r["status"] == "ok"]
    results = [r["result"] for r in ok]
    choice = [r for r in results if r["choice_of_seats"]]
    times = [r["navigation_time_s"] for r in results if r["navigation_time_s"] is not None]
    return {
        "trials": len(rows),
        "completed": len(ok),
        "failed": len(rows) - len(ok),
        "seat_found_rate": output.finite_mean([r["seat_found"] for r in results]),
        "preferred_rate": output.finite_mean([r["socially_preferred"] for r in choice]),
        "preferred_rate_all_rooms": output.finite_mean([r["socially_preferred"] for r in results]),
        "mean_navigation_time_s": output.finite_mean(times),
        "sd_navigation_time_s": float(np.std(times, ddof=1)) if len(times) > 1 else None,
        "max_navigation_time_s": max(times) if times else None,
        "mean_collisions": output.finite_mean([r["collisions"] for r in results]),
        "mean_obstacles_touched": output.finite_mean([r["obstacles_touched"]
                                                      for r in results]),
        # Where they were first touched (rows written before it was kept have none).
        "mean_obstacles_touched_by_phase": {
            str(phase): output.finite_mean([r["obstacles_touched_by_phase"][phase]
                                            for r in results
                                            if "obstacles_touched_by_phase" in r])
            for phase in Phase},
        "mean_body_contacts": output.finite_mean([r["body_contacts"] for r in results]),
        "mean_cane_contacts": output.finite_mean([r.get("cane_contacts") for r in results]),
        "people_contacts": sum(r.get("people_contacts") or 0 for r in results),
        "zero_collision_rate": output.finite_mean([r["collisions"] == 0 for r in results]),
        "mean_scan_time_s": output.finite_mean([r["scan_time_s"] for r in results
                                   if r["scan_time_s"] is not None]),
        "timed_out": sum(1 for r in results if r["final_state"] == SessionState.TIMED_OUT),
    }


def grouped(rows: list[Row], by: str) -> dict[str, dict[str, Any]]:
    """The summary per value of a parameter (``room``, ``verbal``)."""
    groups: dict[str, list[Row]] = {}
    for row in rows:
        groups.setdefault(str(row["params"][by]), []).append(row)
    return {name: summarise(group) for name, group in sorted(groups.items())}


def scenario_rows(rows: list[Row]) -> list[dict[str, Any]]:
    """One flat row per trial (the JSON's ``scenarios`` and the CSV)."""
    flat = []
    for row in rows:
        p, r = row["params"], row["result"] or {}
        flat.append({
            "key": row["key"], "user": p["user"], "room": p["room"], "verbal": p["verbal"],
            "order": p["order"], "seed": row["seed"], "status": row["status"],
            "seat_found": r.get("seat_found"), "socially_preferred": r.get("socially_preferred"),
            "navigation_time_s": r.get("navigation_time_s"), "collisions": r.get("collisions"),
            "obstacles_touched": r.get("obstacles_touched"),
            "body_contacts": r.get("body_contacts"), "cane_contacts": r.get("cane_contacts"),
            "people_contacts": r.get("people_contacts"),
            "scan_time_s": r.get("scan_time_s"), "seat_chosen": r.get("seat_chosen"),
            "goal": r.get("goal"), "final_state": r.get("final_state"),
            "error": output.error_text(row)})
    return flat


def report(rows: list[Row], participants: dict[int, dict[str, float]]) -> dict[str, Any]:
    """Everything the study writes as JSON."""
    return {
        "study": STUDY,
        "scenarios": scenario_rows(rows),
        "summary": summarise(rows),
        "paper": dict(PAPER),
        "per_room": grouped(rows, "room"),
        "per_verbal": grouped(rows, "verbal"),
        "participants": {str(k): v for k, v in sorted(participants.items())},
        "failed": output.failures(rows),
    }


def _percent(value: float | None) -> str:
    return "—" if value is None else f"{100 * value:.1f} %"


def _number(value: float | None, unit: str = "", digits: int = 1) -> str:
    return "—" if value is None else f"{value:.{digits}f}{unit}"


def table(data: dict[str, Any]) -> str:
    """The paper's figures beside ours, then ours per room and per verbal condition."""
    s, paper = data["summary"], data["paper"]
    users = len(data["participants"])
    rows = [
        ("", f"paper (n=6, {PAPER_TRIALS} scenarios)",
         f"seatcane sim (n={users}, {s['completed']} scenarios)"),
        ("seat found", _percent(paper["seat_found_rate"]), _percent(s["seat_found_rate"])),
        ("socially preferred seat (rooms 2–3)", _percent(paper["preferred_rate"]),
         _percent(s["preferred_rate"])),
        ("mean navigation time", _number(paper["mean_navigation_time_s"], " s", 0),
         _number(s["mean_navigation_time_s"], " s")
         + (f" (sd {s['sd_navigation_time_s']:.1f}, max {s['max_navigation_time_s']:.1f})"
            if s["sd_navigation_time_s"] is not None else "")),
        ("obstacles touched per scenario (Fig. 7)", "mostly 0–1 (bars, no number given)",
         _number(s["mean_obstacles_touched"], "", 2)),
        ("… first touched at the first turn / later turns / walking / standing", "—",
         " / ".join(_number(s["mean_obstacles_touched_by_phase"].get(phase), "", 2)
                    for phase in Phase)),
        ("contacts per scenario (cane + body)", "—",
         _number(s["mean_collisions"], "", 2)
         + (f" ({_percent(s['zero_collision_rate'])} with none; body alone "
            f"{_number(s['mean_body_contacts'], '', 2)}, cane alone "
            f"{_number(s.get('mean_cane_contacts'), '', 2)})"
            if s["zero_collision_rate"] is not None else "")),
        ("contacts with people, all scenarios", "0 with the person seated in room 3",
         str(s.get("people_contacts", "—"))),
        ("mean scan time", "—", _number(s["mean_scan_time_s"], " s")),
        ("timed out (2.5 min) / failed trials", "0 / —", f"{s['timed_out']} / {s['failed']}"),
    ]
    lines = output.text_table(rows)
    lines.append("")
    per = [("room / verbal", "scenarios", "found", "preferred", "nav. time",
            "obstacles touched", "contacts", "scan time")]
    for name, group in [*data["per_room"].items(),
                        *((f"verbal {'on' if k == 'True' else 'off'}", v)
                          for k, v in data["per_verbal"].items())]:
        paper_pref = PAPER_PER_ROOM_PREFERRED.get(name)
        preferred = _percent(group["preferred_rate"]) if group["preferred_rate"] is not None \
            else "(one seat)"
        if paper_pref is not None:
            preferred += f" [paper {_percent(paper_pref)}]"
        per.append((name, str(group["completed"]), _percent(group["seat_found_rate"]),
                    preferred, _number(group["mean_navigation_time_s"], " s"),
                    _number(group["mean_obstacles_touched"], "", 2),
                    _number(group["mean_collisions"], "", 2),
                    _number(group["mean_scan_time_s"], " s")))
    lines.extend(output.text_table(per))
    lines.extend(output.failure_lines(data["failed"]))
    return "\n".join(lines)


def write_csv(data: dict[str, Any], path: Path) -> Path:
    return output.write_csv(data["scenarios"], SCENARIO_COLUMNS, path)


def plot(data: dict[str, Any], out_dir: Path) -> list[Path]:
    """Fig. 7 (obstacles touched per scenario, per room and verbal condition), the contacts,
    and the navigation time per room, as PNG."""
    from experiments.studies.plots import grouped_bars, per_group_points

    scenarios = [s for s in data["scenarios"] if s["status"] == "ok"]
    rooms = sorted({s["room"] for s in scenarios})
    conditions = {"verbal on": True, "verbal off": False}

    def values(metric: str) -> dict[str, dict[str, list[float]]]:
        return {label: {room: [float(s[metric]) for s in scenarios if s["room"] == room
                               and s["verbal"] is verbal and s[metric] is not None]
                        for room in rooms} for label, verbal in conditions.items()}

    return [
        grouped_bars(values("obstacles_touched"), rooms, out_dir / "fig7_collisions.png",
                     title="Obstacles touched per scenario (the paper's Fig. 7)",
                     ylabel="obstacles touched (mean ± sd)"),
        grouped_bars(values("collisions"), rooms, out_dir / "contacts.png",
                     title="Contacts (cane and body) per scenario",
                     ylabel="contacts (mean ± sd)"),
        per_group_points(values("navigation_time_s"), rooms, out_dir / "navigation_time.png",
                         title="Navigation time per room (paper: 45 s mean)",
                         ylabel="navigation time (s)",
                         reference=(PAPER["mean_navigation_time_s"], "paper mean")),
    ]


def participants_of(trials: list[Trial]) -> dict[int, dict[str, float]]:
    return {int(t.params["user"]): dict(t.params["participant"]) for t in trials}
