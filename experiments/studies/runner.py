"""Trials as independent Dask tasks, results appended to a JSON-lines file as they finish.

A study is a list of :class:`Trial` (a stable key, a seed, JSON parameters) and a trial
function that depends on nothing else, so a trial's result is the same on any worker of any
cluster. Every trial ends as one row in the results file — ``ok`` with its result, or
``failed`` with the error, its traceback and the seed that reproduces it (a worker that dies
is caught at the client) — and a row is written the moment its trial finishes, so an
interrupted study loses nothing and ``resume`` carries on where it stopped.

Row format (one JSON object per line)::

    {"study": "pilot", "key": "u01/room2/verbal/r0", "seed": 123, "params": {...},
     "status": "ok" | "failed", "result": {...} | null,
     "error": {"type": ..., "message": ..., "traceback": ...} | null,
     "run": {"wall_s": ..., "worker": ...}}

``run`` (and any ``timing`` inside a result) is about the machine, not the trial: it is the
only part that differs between two runs of one study.

The local cluster's workers are spawned processes: a script that calls :func:`run_trials`
needs the usual ``if __name__ == "__main__":`` guard, and its trial function must be
importable (a module's function, or a ``functools.partial`` of one).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import socket
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from seatcane_common.errors import DependencyError, SeatcaneError

log = logging.getLogger(__name__)

# A trial that kills its worker (a segfault, the memory limit) is retried this many times on a
# fresh worker before it is recorded as failed: a deterministic crash would only repeat.
ALLOWED_WORKER_DEATHS = 1

Row = dict[str, Any]
TrialFunction = Callable[["Trial"], dict[str, Any]]


class StudyError(SeatcaneError):
    """A study cannot run as asked (results from another design, no cluster, bad options)."""


@dataclass(frozen=True)
class Trial:
    study: str
    key: str                         # unique in its study, the same whatever else is run
    seed: int
    params: Mapping[str, Any] = field(default_factory=dict)  # JSON values only


def trial_seed(study_seed: int, key: str) -> int:
    """A trial's seed from the study's and the trial's key: stable across runs, machines and
    Python processes (``hash()`` is salted per process), independent between keys."""
    digest = hashlib.blake2b(f"{study_seed}/{key}".encode(), digest_size=4).digest()
    return int.from_bytes(digest, "little") & 0x7FFFFFFF


def config_digest(data: Mapping[str, Any]) -> str:
    """A short digest of a study's fixed settings: rows made under other settings are not
    mixed with this study's on resume."""
    text = json.dumps(data, sort_keys=True, default=str)
    return hashlib.blake2b(text.encode(), digest_size=6).hexdigest()


@dataclass
class RunOptions:
    scheduler: str | None = None     # address of an existing Dask scheduler
    workers: int | None = None       # local workers (default: one per core)
    resume: bool = False             # keep the file's rows and run only the missing trials
    retry_failed: bool = False       # with resume: run the failed trials again
    overwrite: bool = False          # start the file afresh
    connect_timeout_s: float = 20.0  # to reach the scheduler


@dataclass
class StudyProgress:
    done: int
    total: int
    failed: int
    row: Row | None   # the row just written (None for the first call)


def run_trials(function: TrialFunction, trials: list[Trial], results: Path,
               options: RunOptions | None = None,
               progress: Callable[[StudyProgress], None] | None = None) -> list[Row]:
    """Run every trial (those already in ``results`` skipped on resume) and return one row per
    trial, in the order of ``trials``."""
    options = options or RunOptions()
    _check_unique(trials)
    previous = _previous_rows(results, options)
    kept = _kept_rows(trials, previous, options, results)
    todo = [t for t in trials if t.key not in kept]
    log.info("%d trials: %d from %s, %d to run", len(trials), len(kept), results, len(todo))
    rows: dict[str, Row] = dict(kept)
    failed = sum(1 for r in kept.values() if r["status"] == "failed")
    if progress is not None:
        progress(StudyProgress(len(kept), len(trials), failed, None))
    results.parent.mkdir(parents=True, exist_ok=True)
    mode = "a" if options.resume and results.exists() else "w"
    if mode == "a":
        # Rewritten without the rows about to run again (failed ones, with retry_failed) and
        # without a last line an interruption cut short, which the new rows would follow.
        rerun = {t.key for t in todo}
        _rewrite(results, [r for r in previous if r["key"] not in rerun])
    with results.open(mode, encoding="utf-8") as sink:
        for row in _execute(function, todo, options):
            sink.write(json.dumps(row) + "\n")
            sink.flush()
            rows[row["key"]] = row
            failed += row["status"] == "failed"
            if row["status"] == "failed":
                log.warning("trial %s (seed %d) failed: %s: %s", row["key"], row["seed"],
                            row["error"]["type"], row["error"]["message"])
            if progress is not None:
                progress(StudyProgress(len(rows), len(trials), failed, row))
    return [rows[t.key] for t in trials]


def read_rows(results: Path) -> list[Row]:
    """The rows of a results file; a last line cut short by an interrupted run is skipped."""
    rows = []
    try:
        lines = results.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise StudyError(f"{results}: cannot read results: {exc}") from exc
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            if number == len(lines):
                log.warning("%s: last line is incomplete (an interrupted run): ignored", results)
                continue
            raise StudyError(f"{results}:{number}: not a results row (broken JSON)") from None
        if not isinstance(row, dict) or not {"key", "seed", "params", "status"} <= row.keys():
            raise StudyError(f"{results}:{number}: not a results row (needs key, seed, "
                             "params, status)")
        rows.append(row)
    return rows


def run_one(function: TrialFunction, trial: Trial) -> Row:
    """One trial, on a worker: its result, or its error — never an exception."""
    begin = time.perf_counter()
    row: Row = {"study": trial.study, "key": trial.key, "seed": trial.seed,
                "params": dict(trial.params)}
    try:
        result = function(trial)
        json.dumps(result)   # a result that cannot be saved is the trial's failure
        row.update(status="ok", result=result, error=None)
    except Exception as exc:
        row.update(status="failed", result=None, error=_error(exc))
    row["run"] = {"wall_s": round(time.perf_counter() - begin, 3),
                  "worker": f"{socket.gethostname()}:{os.getpid()}"}
    return row


def _error(exc: BaseException, text: str | None = None) -> dict[str, str]:
    return {"type": type(exc).__name__, "message": str(exc),
            "traceback": text if text is not None else "".join(
                traceback.format_exception(exc))}


def _check_unique(trials: Iterable[Trial]) -> None:
    seen: set[str] = set()
    for trial in trials:
        if trial.key in seen:
            raise StudyError(f"two trials share the key {trial.key!r}")
        seen.add(trial.key)


def _previous_rows(results: Path, options: RunOptions) -> list[Row]:
    """The rows a resumed study starts from (none for a new or overwritten file)."""
    if not results.exists():
        return []
    if not options.resume:
        if options.overwrite:
            return []
        raise StudyError(f"{results} exists: resume it (--resume) or start afresh (--force)")
    return read_rows(results)


def _kept_rows(trials: list[Trial], previous: list[Row], options: RunOptions,
               results: Path) -> dict[str, Row]:
    """The previous rows of this design's trials that need not run again."""
    wanted = {t.key: t for t in trials}
    kept: dict[str, Row] = {}
    other = 0
    for row in previous:
        trial = wanted.get(row["key"])
        if trial is None:
            other += 1
            continue
        if row["seed"] != trial.seed or row["params"] != json.loads(json.dumps(trial.params)):
            raise StudyError(
                f"{results}: trial {row['key']!r} was run with other settings (seed "
                f"{row['seed']}, this study's {trial.seed}): resume with the same options, "
                "or write to another file")
        if row["status"] == "failed" and options.retry_failed:
            continue
        kept[row["key"]] = row
    if other:
        log.info("%s: %d rows of trials outside this study's design are kept, unused",
                 results, other)
    return kept


def _rewrite(results: Path, rows: list[Row]) -> None:
    temporary = results.with_suffix(results.suffix + ".tmp")
    temporary.write_text("".join(json.dumps(r) + "\n" for r in rows), encoding="utf-8")
    temporary.replace(results)


def _as_finished(client: Any, function: TrialFunction, trials: list[Trial]) -> Iterator[Row]:
    """Rows as trials finish, never more trials in flight than the cluster has threads.

    The scheduler would otherwise hand every trial out at once (each is a task group of its
    own, which its queuing does not hold back), and a worker that dies takes every trial
    it holds with it: a trial that crashes its worker twice got the trials that happened to
    share that worker recorded as killed too (seen in the runner's own test).
    """
    from distributed import as_completed

    waiting = iter(trials)
    running = as_completed()
    futures: dict[Any, Trial] = {}

    def submit_next() -> None:
        trial = next(waiting, None)
        if trial is not None:
            future = client.submit(run_one, function, trial, pure=False,
                                   key=f"trial-{trial.study}-{trial.key}")
            futures[future] = trial
            running.add(future)

    for _ in range(max(1, sum(client.nthreads().values()))):
        submit_next()
    for future in running:
        trial = futures.pop(future)
        try:
            row: Row = future.result()
        except Exception as exc:  # the worker died (KilledWorker) or was lost
            row = {"study": trial.study, "key": trial.key, "seed": trial.seed,
                   "params": dict(trial.params), "status": "failed", "result": None,
                   "error": _error(exc, f"the trial's worker died: {exc!r}"),
                   "run": {"wall_s": None, "worker": None}}
        future.release()
        submit_next()
        yield row


def _execute(function: TrialFunction, trials: list[Trial], options: RunOptions
             ) -> Iterable[Row]:
    """Rows as trials finish, on the scheduler asked for or on a local cluster."""
    if not trials:
        return
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError as exc:
        raise DependencyError("studies run on Dask: pip install 'seatcane[study]' "
                              f"({exc})") from exc
    cluster = None
    with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_WORKER_DEATHS}):
        try:
            if options.scheduler is not None:
                client = Client(options.scheduler, timeout=options.connect_timeout_s)
            else:
                workers = options.workers or os.cpu_count() or 1
                # One thread per worker process: the trials hold the GIL (simulation, GTSAM's
                # Python glue), so processes are what runs them in parallel.
                # No dashboard; the scheduler's own HTTP routes on a free loopback port (the
                # default, 8787, is taken by the second study on one machine).
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                       processes=True, dashboard_address=None,
                                       scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
                client = Client(cluster)
                from experiments.studies.worker_plugins import QuietExit

                client.register_plugin(QuietExit(), name="seatcane-quiet-exit")
        except (OSError, TimeoutError, ValueError) as exc:
            where = options.scheduler or "a local cluster"
            raise StudyError(f"cannot reach {where}: {exc}") from exc
        try:
            yield from _as_finished(client, function, trials)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
