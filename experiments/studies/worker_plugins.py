"""Plugins for the local Dask workers a study starts (imported only where Dask is)."""

from __future__ import annotations

import os
import sys
from typing import Any

from distributed import WorkerPlugin


class QuietExit(WorkerPlugin):
    """At a worker's teardown, standard error goes to /dev/null, as the CLI's own does at
    exit: OMPL's bindings print harmless "nanobind: leaked instances" reports when an
    interpreter ends, one screenful per worker. Only for the workers a study starts itself."""

    def teardown(self, worker: Any) -> None:
        sys.stderr.flush()
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
        os.close(devnull)
