"""Ctrl-C during a run: stop cleanly at the next communication point, not inside an FMU."""

from __future__ import annotations

import contextlib
import logging
import signal
import threading

__all__ = ["deferred_interrupt"]

logger = logging.getLogger(__name__)


@contextlib.contextmanager
def deferred_interrupt():
    """Turn the first Ctrl-C into a flag that the run loop checks at each communication point.

    A KeyboardInterrupt raised while an FMU runs Python code (pythonfmu) would surface inside
    the FMU, which then returns fmi2Fatal and may not even be freed. So, in the main thread
    and only if SIGINT has Python's default handler, the first Ctrl-C just sets the flag (the
    run stops cleanly at the next communication point); a second one interrupts at once.
    """
    interrupted: list[bool] = []
    use = threading.current_thread() is threading.main_thread() and (
        signal.getsignal(signal.SIGINT) is signal.default_int_handler
    )
    if not use:
        yield interrupted
        return

    def handler(signum, frame):
        if interrupted:
            raise KeyboardInterrupt
        interrupted.append(True)
        logger.warning("interrupted: stopping at the next communication point (Ctrl-C again to stop now)")

    signal.signal(signal.SIGINT, handler)
    try:
        yield interrupted
        if interrupted:  # during initialization or the last step
            raise KeyboardInterrupt
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
