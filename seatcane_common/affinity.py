"""Which cores the control loop and the detector run on (Linux; elsewhere nothing is pinned).

On this 2-core machine, with the scheduler free to move both threads, the loop's tracker took
17 ms a frame beside the detector (13 ms alone) and 25–57 ms at its worst, and the frame →
motor command latency p99 went over 50 ms in about one run in three. With the loop on one
core and the detector on the other (with more cores: the detector on one, the loop on
the rest), the tracker kept 15 ms (p95 19 ms) and the p99 stayed at
29–31 ms run after run (``experiments/bench/bench_real.py realtime``): the two no longer
share a core's cache and time slices when each has one of its own.
"""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CoreSplit:
    loop: frozenset[int]       # the control loop's thread
    detector: frozenset[int]   # the detection worker's thread


def core_split() -> CoreSplit | None:
    """The last core this process may use for the detector (its one thread), the others for
    the loop and whatever threads the loop's libraries start; None where there is no second
    core or the platform cannot pin threads."""
    if not hasattr(os, "sched_getaffinity") or not hasattr(os, "sched_setaffinity"):
        return None
    cores = sorted(os.sched_getaffinity(0))
    if len(cores) < 2:
        return None
    return CoreSplit(frozenset(cores[:-1]), frozenset(cores[-1:]))


@dataclass(frozen=True)
class ThreadPin:
    """A thread pinned, and the cores it had before."""

    thread_id: int             # the native id (Linux: a thread's own "pid")
    before: frozenset[int]

    def release(self) -> None:
        """The thread back on its old cores (callable from any thread)."""
        try:
            os.sched_setaffinity(self.thread_id, self.before)
        except OSError as exc:   # the thread has ended: nothing to restore
            log.debug("could not restore thread %d's cores: %s", self.thread_id, exc)


def pin_this_thread(cores: frozenset[int]) -> ThreadPin | None:
    """Pin the calling thread (Linux: ``sched_setaffinity(0)`` is the thread's, and threads
    it starts afterwards inherit it); None, with a warning, where the system refuses."""
    try:
        before = frozenset(os.sched_getaffinity(0))
        os.sched_setaffinity(0, cores)
    except (OSError, AttributeError) as exc:
        log.warning("could not pin the thread to cores %s: %s", sorted(cores), exc)
        return None
    return ThreadPin(threading.get_native_id(), before)


@contextmanager
def pinned(cores: frozenset[int] | None) -> Iterator[None]:
    """The calling thread on ``cores`` while the block runs, its old cores after; no change
    for None."""
    pin = pin_this_thread(cores) if cores is not None else None
    try:
        yield
    finally:
        if pin is not None:
            pin.release()
