"""The compiled calls of isolated FMUs that are sent without waiting (:mod:`.proxy`), and what waits for them.

An isolated FMU's sets and FMI 2.0 doSteps are *posted*: :class:`Settle`, run after the doSteps
of a step and at the end of a run, reads their replies (the FMUs step at once, each in its
process) and raises the first failure as its call's. Consecutive gets of isolated FMUs are one
:class:`Gets` (all sent, then all waited for: :func:`pipelined`), and the one that opens the
exchange is sent by the Settle before it waits (:func:`prefetch`), so that each FMU answers it as
soon as it has stepped.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Sequence

from fmpy.fmi1 import FMICallException

from .timing import timed as timed_call

__all__ = ["Settle", "Gets", "pipelined", "prefetch"]


class Settle:
    """Wait for the calls posted to isolated FMUs (their sets, their FMI 2.0 doSteps: they step
    at once, each in its process) and raise the first failure among them, tagged as the
    compiled actions are (:attr:`instance`, :attr:`function`); the time waited goes to each
    instance's timer (``timed``). An Execution runs it after the doSteps and at the end of a run."""

    def __init__(self, instances: Iterable[Any], timed: bool):
        self._instances = [i for i in instances if i.isolated]
        self._timed = timed
        self.instance = self.function = None
        #: The gets that open the exchange (:class:`Gets`): sent before the doSteps' replies are
        #: waited for, so that the FMUs answer them without being woken again.
        self.prefetch: Gets | None = None

    def __bool__(self) -> bool:
        return bool(self._instances)

    def __call__(self, *step) -> None:
        posted = [instance.fmu.posted for instance in self._instances]
        if self.prefetch is not None:
            self.prefetch.send()
        for instance, calls in zip(self._instances, posted):
            try:
                if self._timed:
                    timed_call(instance.fmu.settle, instance.timer)(calls)
                    instance.timer.calls -= 1   # the calls posted were counted
                else:
                    instance.fmu.settle(calls)
            except FMICallException as exc:
                if self.prefetch is not None:
                    self.prefetch.sent = False   # (their replies were read): sent again when called
                self.instance, self.function = instance.name, exc.function
                raise


class Gets:
    """Consecutive gets of isolated FMUs: all sent, then all their values waited for (the FMUs
    answer at once); a failure tagged as the get's (:attr:`instance`, :attr:`function`)."""

    def __init__(self, gets: Sequence[Callable]):
        self._gets = tuple(gets)
        self.instance, self.function = gets[0].instance, gets[0].function
        #: Sent already (by :class:`Settle`, after the doSteps): only their values are waited for.
        self.sent = False

    def send(self) -> None:
        for get in self._gets:
            self.instance, self.function = get.instance, get.function
            get.post()
        self.sent = True

    def __call__(self) -> None:
        if not self.sent:
            self.send()
        self.sent = False
        for get in self._gets:
            self.instance, self.function = get.instance, get.function
            get.collect()


def pipelined(actions: list[Callable]) -> list[Callable]:
    """``actions`` with each run of gets that can be split (``post``, ``collect``: an isolated
    FMU's, untimed) as one :class:`Gets`."""
    result: list[Callable] = []
    run: list[Callable] = []
    for action in [*actions, None]:
        if action is not None and hasattr(action, "post"):
            run.append(action)
            continue
        result.extend([Gets(run)] if run else [])
        run = []
        if action is not None:
            result.append(action)
    return result


def prefetch(do_steps: Sequence[Callable], exchange: Sequence[Callable]) -> None:
    """Let the :class:`Settle` of ``do_steps`` send the gets that open ``exchange`` (if it does:
    isolated FMUs' gets, untimed)."""
    if do_steps and isinstance(do_steps[-1], Settle) and exchange and isinstance(exchange[0], Gets):
        do_steps[-1].prefetch = exchange[0]
