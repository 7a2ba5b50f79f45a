"""The trial runner on a real LocalCluster: failures recorded, resume, the bad inputs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from experiments.studies.runner import (
    RunOptions,
    StudyError,
    StudyProgress,
    Trial,
    read_rows,
    run_trials,
    trial_seed,
)
from tests.experiments.trial_functions import faulty, square


def _trials(count: int, **params: object) -> list[Trial]:
    return [Trial("t", f"x{x}", trial_seed(7, f"x{x}"), {"x": x, **params})
            for x in range(count)]


def test_trial_seeds_are_stable_and_distinct() -> None:
    # blake2b of "study seed/key": the same in every process (hash() would be salted).
    here = trial_seed(0, "u01/room2/verbal/r0")
    code = ("from experiments.studies.runner import trial_seed; "
            "print(trial_seed(0, 'u01/room2/verbal/r0'))")
    there = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True).stdout.strip()
    assert str(here) == there
    seeds = {trial_seed(s, f"k{k}") for s in range(3) for k in range(200)}
    assert len(seeds) == 600 and all(0 <= s < 2**31 for s in seeds)


def test_failed_trials_are_recorded_with_their_error_and_seed(tmp_path: Path) -> None:
    trials = [*_trials(3),
              Trial("t", "raises", 11, {"x": 5, "mode": "raise"}),
              Trial("t", "dies", 12, {"x": 6, "mode": "die"}),
              Trial("t", "not-json", 13, {"x": 7, "mode": "not json"})]
    updates: list[StudyProgress] = []
    rows = run_trials(faulty, trials, tmp_path / "r.jsonl", RunOptions(workers=2),
                      updates.append)
    assert [r["key"] for r in rows] == [t.key for t in trials]   # in the design's order
    by_key = {r["key"]: r for r in rows}
    assert [by_key[f"x{x}"]["result"]["value"] for x in range(3)] == [0, 1, 4]
    raised = by_key["raises"]
    assert raised["status"] == "failed" and raised["seed"] == 11
    assert raised["error"]["type"] == "ValueError"
    assert raised["error"]["message"] == "bad value 5"
    assert "trial_functions.py" in raised["error"]["traceback"]
    died = by_key["dies"]
    assert died["status"] == "failed" and died["seed"] == 12
    assert died["error"]["type"] == "KilledWorker"   # caught at the client: the worker died
    assert by_key["not-json"]["error"]["type"] == "TypeError"
    # Every row reached the file, and the progress saw every trial.
    assert {r["key"] for r in read_rows(tmp_path / "r.jsonl")} == set(by_key)
    assert updates[-1].done == updates[-1].total == 6 and updates[-1].failed == 3


def test_resume_runs_only_what_is_missing(tmp_path: Path) -> None:
    results = tmp_path / "r.jsonl"
    trials = _trials(4)
    first = run_trials(square, trials[:2], results, RunOptions(workers=1))
    # An interrupted run: its last line cut short.
    with results.open("a") as sink:
        sink.write('{"study": "t", "key": "x2", "se')
    updates: list[StudyProgress] = []
    rows = run_trials(square, trials, results, RunOptions(workers=1, resume=True),
                      updates.append)
    assert updates[0].done == 2                  # the two complete rows were kept ...
    assert rows[:2] == first                     # ... as they were
    assert [r["result"]["value"] for r in rows] == [0, 1, 4, 9]
    lines = results.read_text().splitlines()
    assert len(lines) == 4 and all(json.loads(line) for line in lines)  # the stub is gone
    # Nothing left to do: no cluster is started, the rows come back as they are.
    again = run_trials(square, trials, results, RunOptions(resume=True))
    assert again == rows


def test_retry_failed_reruns_only_the_failed(tmp_path: Path) -> None:
    results = tmp_path / "r.jsonl"
    marker = tmp_path / "still-broken"
    marker.touch()
    trials = [*_trials(2), Trial("t", "flaky", 3, {"x": 3, "fail_while": str(marker)})]
    rows = run_trials(faulty, trials, results, RunOptions(workers=1))
    assert [r["status"] for r in rows] == ["ok", "ok", "failed"]
    marker.unlink()
    kept = run_trials(faulty, trials, results, RunOptions(workers=1, resume=True))
    assert kept[2]["status"] == "failed"         # plain resume keeps the failure
    retried = run_trials(faulty, trials, results,
                         RunOptions(workers=1, resume=True, retry_failed=True))
    assert [r["status"] for r in retried] == ["ok", "ok", "ok"]
    assert retried[:2] == rows[:2]
    assert len(read_rows(results)) == 3          # the failed row was replaced, not added


def test_trials_go_to_an_existing_cluster_by_its_address(tmp_path: Path) -> None:
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        rows = run_trials(square, _trials(3), tmp_path / "r.jsonl",
                          RunOptions(scheduler=cluster.scheduler_address))
        assert [r["result"]["value"] for r in rows] == [0, 1, 4]
        assert cluster.scheduler is not None
        # The cluster ran them (and is left running: it is not the study's to close).
        assert len(cluster.scheduler.workers) == 1
    assert all(r["status"] == "ok" for r in rows)


def test_bad_runs_are_refused_clearly(tmp_path: Path) -> None:
    results = tmp_path / "r.jsonl"
    run_trials(square, _trials(1), results, RunOptions(workers=1))
    with pytest.raises(StudyError, match="exists: resume it"):
        run_trials(square, _trials(1), results)
    other_seed = [Trial("t", "x0", 99, {"x": 0})]
    with pytest.raises(StudyError, match="was run with other settings"):
        run_trials(square, other_seed, results, RunOptions(resume=True))
    with pytest.raises(StudyError, match="share the key"):
        run_trials(square, [*_trials(1), *_trials(1)], tmp_path / "new.jsonl")
    broken = tmp_path / "broken.jsonl"
    broken.write_text('{"key": "x0"\n{"key": "x1", "seed": 1, "params": {}, "status": "ok"}\n')
    with pytest.raises(StudyError, match=r"broken\.jsonl:1: not a results row"):
        run_trials(square, _trials(1), broken, RunOptions(resume=True))
    broken.write_text('["a list"]\n')
    with pytest.raises(StudyError, match="needs key, seed, params, status"):
        read_rows(broken)
    with pytest.raises(StudyError, match=r"cannot reach tcp://127\.0\.0\.1:9"):
        run_trials(square, _trials(1), tmp_path / "remote.jsonl",
                   RunOptions(scheduler="tcp://127.0.0.1:9", connect_timeout_s=1.0))
    # Overwriting is asked for explicitly.
    rows = run_trials(square, _trials(2), results, RunOptions(workers=1, overwrite=True))
    assert len(rows) == 2 and len(read_rows(results)) == 2
