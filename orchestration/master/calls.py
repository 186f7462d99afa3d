"""What a compiled FMI call of :mod:`.exchange` calls, told to the compiled loop (:mod:`.compiled`).

Every action of the exchange and every doStep that the C loop can make itself carries a
:class:`NativeCall` (its ``native`` attribute): the FMI function's address, the instance, the
value references, the buffer and how values move between that buffer and the
:class:`~.exchange.Signals` arrays. A leaf: both sides import it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

__all__ = ["NativeCall", "GET", "SET", "DO_STEP2", "DO_STEP3", "DIRECT", "SCATTER", "GATHER", "CONVERT"]

#: The kinds of call (``c/stepping.c``'s enum).
GET, SET, DO_STEP2, DO_STEP3 = 0, 1, 2, 3
#: How the values of a get or set move (``c/stepping.c``'s enum).
DIRECT, SCATTER, GATHER, CONVERT = 0, 1, 2, 3


@dataclass(frozen=True)
class NativeCall:
    """What a compiled action of :mod:`.exchange` calls, for the C loop.

    Attributes
    ----------
    kind : int
        :data:`GET`, :data:`SET`, :data:`DO_STEP2` or :data:`DO_STEP3`.
    function : int
        The FMI function's address.
    instance : int
        The fmi2Component or fmi3Instance.
    vrs : ctypes array or None
        The value references (a get or set).
    buffer : int
        The address the call reads or writes the values at.
    counts : bool
        The call takes nValues (FMI 3.0).
    move : int
        How the values move between the buffer and ``array``: :data:`DIRECT` (the buffer is in the
        array), :data:`SCATTER` (a get: into the slots ``index``), :data:`GATHER` (a set: from
        them), :data:`CONVERT` (a set from an array of another type, cast as numpy does).
    array, index : numpy arrays or None
        The Signals array and the slots of a move.
    buffer_dtype : numpy dtype or None
        The buffer's type (a move).
    results : StepResults or None
        fmi3DoStep's outputs.
    refusal : callable or None
        ``refusal(t)``: the error of an fmi3DoStep that asks for event mode or returns early.
    """

    kind: int
    function: int
    instance: int
    vrs: Any = None
    buffer: int = 0
    counts: bool = False
    move: int = DIRECT
    array: np.ndarray | None = None
    index: np.ndarray | None = None
    buffer_dtype: Any = None
    results: Any = None
    refusal: Callable | None = None
