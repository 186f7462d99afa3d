"""The fork server the local cluster's worker processes are forked from, where the platform has
one: what it imports before it forks the first worker, and starting it ahead of the cluster.

The standard library only: ``dualarm study`` starts it before it imports Dask itself, so that the
fork server imports on the other core while the command goes on with its own imports and checks.
"""
from __future__ import annotations

import multiprocessing
import multiprocessing.forkserver

__all__ = ["PRELOAD", "available", "set_preload", "start"]

#: What the fork server imports once, for every worker it forks: Dask's distributed and numpy, and
#: what a run imports (each worker still imports the main module as it starts, as multiprocessing
#: does on Python 3.11: the dualarm command's imports nothing more).
PRELOAD = ["distributed", "numpy", "orchestration.dualarm.study.shipping", "orchestration.dualarm.study.execute"]


def available() -> bool:
    """Whether this platform forks processes from a fork server (Linux and macOS do)."""
    return "forkserver" in multiprocessing.get_all_start_methods()


def set_preload() -> None:
    """Have a fork server started from now on import :data:`PRELOAD`."""
    multiprocessing.get_context("forkserver").set_forkserver_preload(PRELOAD)


def start() -> None:
    """Start the fork server now (if there is none yet, and where the platform has one)."""
    if available():
        set_preload()
        multiprocessing.forkserver.ensure_running()
