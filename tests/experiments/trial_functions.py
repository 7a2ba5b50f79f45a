"""Trial functions for the runner's tests, importable by the Dask workers (a test module's
own functions would be too, but these are shared by several tests)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from experiments.studies.runner import Trial


def square(trial: Trial) -> dict[str, Any]:
    """A trial that works: a result from the trial alone."""
    return {"value": trial.params["x"] ** 2, "seed": trial.seed}


def faulty(trial: Trial) -> dict[str, Any]:
    """Fails as real trials do: an exception, a worker killed, a result that is not JSON —
    or, with ``fail_while``, an exception for as long as that file exists."""
    mode = trial.params.get("mode")
    marker = trial.params.get("fail_while")
    if marker is not None and Path(marker).exists():
        raise RuntimeError("the marker file is still there")
    if mode == "raise":
        raise ValueError(f"bad value {trial.params['x']}")
    if mode == "die":
        os._exit(3)   # as a segfault or the kernel's OOM killer would end the worker
    if mode == "not json":
        return {"value": object()}
    return square(trial)
