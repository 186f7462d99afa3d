"""Ctrl-C and SIGTERM during a run: stop cleanly at the next communication point, not inside an FMU."""

from __future__ import annotations

import contextlib
import logging
import signal
import threading

__all__ = ["Interrupted", "deferred_interrupt", "raise_interrupted"]

logger = logging.getLogger(__name__)

#: The signals a run defers, with the handler that each has when nobody else claimed it.
_DEFERRED = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}


class Interrupted(KeyboardInterrupt):
    """A run stopped by a signal (SIGINT, i.e. Ctrl-C, or SIGTERM).

    A :class:`KeyboardInterrupt`, so that what handles Ctrl-C handles SIGTERM alike.

    Attributes
    ----------
    signal : signal.Signals
        The signal that stopped it.
    """

    def __init__(self, signum: int):
        self.signal = signal.Signals(signum)
        super().__init__(f"interrupted by {self.signal.name}")


def raise_interrupted(signum, frame):
    """A signal handler that raises :class:`Interrupted` at once (install it for SIGTERM in a
    program, so that SIGTERM unwinds like Ctrl-C; a run still defers it to its next
    communication point)."""
    raise Interrupted(signum)


@contextlib.contextmanager
def deferred_interrupt(until: str = "the next communication point", immediate: bool = False):
    """Turn the first SIGINT or SIGTERM into a flag that the run loop checks at each
    communication point (or, for another loop, where ``until`` says, as its warning tells; or,
    ``immediate``, into :class:`Interrupted` at once: when every FMU runs in a process of its
    own, where no exception can surface).

    An exception raised while an FMU runs Python code (pythonfmu) would surface inside the FMU,
    which then returns fmi2Fatal and may not even be freed. So, in the main thread, for each of
    SIGINT and SIGTERM whose handler is Python's default (or :func:`raise_interrupted`), the
    first signal just appends its number to the yielded list (the run stops cleanly at the next
    communication point, with :class:`Interrupted`); a second one raises at once. The previous
    handlers are put back afterwards.
    """
    interrupted: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield interrupted
        return
    replaced = {signum: signal.getsignal(signum) for signum, default in _DEFERRED.items()
                if signal.getsignal(signum) in (default, raise_interrupted)}

    def handler(signum, frame):
        if interrupted or immediate:
            raise Interrupted(signum)
        interrupted.append(signum)
        logger.warning("%s: stopping at %s (%s again to stop now)", signal.Signals(signum).name, until,
                       "Ctrl-C" if signum == signal.SIGINT else "the signal")

    for signum in replaced:
        signal.signal(signum, handler)
    try:
        yield interrupted
        if interrupted:  # during initialization or the last step
            raise Interrupted(interrupted[0])
    finally:
        for signum, previous in replaced.items():
            signal.signal(signum, previous)
