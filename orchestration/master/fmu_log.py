"""FMU log messages: one C callback per FMI version for the process, routed to the instance that logged.

fmpy's logger proxy (which formats FMI 2.0's variadic message in C) forwards to ONE global
Python callback, so instances cannot each have their own: a single dispatcher routes every
message by the ``componentEnvironment`` given to fmi2Instantiate to that instance's
:class:`FmuLog`, which passes it to the logger ``orchestration.master.fmu`` (at a level by its
status) and keeps the last few for error reports. FMI 3.0's callback takes the message formatted
already; the same routing, by the ``instanceEnvironment`` given to fmi3InstantiateCoSimulation,
serves it (:meth:`FmuLog.fmi3_logger`).
"""

from __future__ import annotations

import collections
import itertools
import logging
import weakref
from ctypes import byref

from fmpy import calloc, free
from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Discard,
    fmi2Error,
    fmi2Fatal,
    fmi2OK,
    fmi2Warning,
)

from fmpy.fmi3 import fmi3LogMessageCallback

from .errors import STATUS_NAMES

__all__ = ["FmuLog", "fmu_logger", "shortened", "MESSAGE_LIMIT"]

logger = logging.getLogger(__name__)
fmu_logger = logging.getLogger("orchestration.master.fmu")

_LEVELS = {fmi2OK: logging.DEBUG, fmi2Warning: logging.WARNING, fmi2Discard: logging.WARNING,
           fmi2Error: logging.ERROR, fmi2Fatal: logging.ERROR}
_TARGETS: "weakref.WeakValueDictionary[int, FmuLog]" = weakref.WeakValueDictionary()
_ENVIRONMENTS = itertools.count(1)


#: The characters of one FMU message that are kept (logged, and quoted in error reports).
MESSAGE_LIMIT = 4000


def _text(raw: bytes | None) -> str:
    return raw.decode("utf-8", "replace") if raw else ""


def shortened(text: str) -> str:
    """``text``, cut to :data:`MESSAGE_LIMIT` characters with a note of what was cut."""
    if len(text) <= MESSAGE_LIMIT:
        return text
    return f"{text[:MESSAGE_LIMIT]}... ({len(text) - MESSAGE_LIMIT} more characters)"


def _dispatch(environment, instance_name, status, category, message) -> None:
    try:  # never let an exception cross the C boundary
        target = _TARGETS.get(environment or 0)
        if target is not None:
            target.record(status, category, message)
        else:
            label = STATUS_NAMES.get(status, status)
            fmu_logger.log(_LEVELS.get(status, logging.ERROR), "%s: [%s] %s",
                           _text(instance_name) or "?", label, shortened(_text(message)))
    except Exception:
        pass


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)
#: FMI 3.0's logMessage(instanceEnvironment, status, category, message): no instance name.
_LOG_MESSAGE = fmi3LogMessageCallback(lambda environment, status, category, message:
                                      _dispatch(environment, None, status, category, message))


class FmuLog:
    """The log of one FMU instance: every message to ``logging``, the last ``limit`` kept.

    Parameters
    ----------
    instance : str
        The instance name (prefixes each logged message).
    limit : int
        How many recent messages :attr:`messages` keeps.
    """

    def __init__(self, instance: str, limit: int):
        self.instance = instance
        self.messages: collections.deque[str] = collections.deque(maxlen=limit)
        self._environment = next(_ENVIRONMENTS)

    def record(self, status: int, category: bytes | None, message: bytes | None) -> None:
        text, cat = shortened(_text(message)), _text(category)
        label = STATUS_NAMES.get(status, str(status))
        self.messages.append(f"[{label}] {cat + ': ' if cat else ''}{text}")
        fmu_logger.log(_LEVELS.get(status, logging.ERROR), "%s: [%s] %s", self.instance, label, text,
                       extra={"fmi_status": status})   # the command line holds back what an error reports

    def callbacks(self) -> fmi2CallbackFunctions:
        """Callback functions for fmi2Instantiate that route this instance's messages here.

        The FMU keeps a pointer to the structure: the caller must keep it alive as long as the
        instance.
        """
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _LOGGER
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        callbacks.componentEnvironment = self._environment
        _TARGETS[self._environment] = self
        try:
            from fmpy.logging import addLoggerProxy  # formats the variadic message in C

            addLoggerProxy(byref(callbacks))
        except Exception as exc:  # pragma: no cover - platform without the proxy
            logger.warning("fmpy's logger proxy is unavailable (%s): FMU messages are not formatted", exc)
        return callbacks

    def fmi3_logger(self) -> tuple[int, fmi3LogMessageCallback]:
        """``(instanceEnvironment, logMessage)`` for fmi3InstantiateCoSimulation that route this
        instance's messages here (the callback is the process's one)."""
        _TARGETS[self._environment] = self
        return self._environment, _LOG_MESSAGE

    def close(self) -> None:
        """Stop routing messages here (later ones go to ``logging`` under the FMU's name)."""
        _TARGETS.pop(self._environment, None)
