"""The reference trajectory compiled: the native twin of :meth:`controller.trajectory.Trajectory.evaluate`
with the inverse kinematics of :mod:`controller.inverse_kinematics` (``trajectory_native.c`` beside
this module, the same operations in the same order: the results are the Python path's bit for
bit, which the tests hold).

The library is compiled when an FMU that embeds this module is built and sits beside it as
``libtrajectory_native.so`` (see the FMU builder); :func:`find` loads it from there, once per
process, and returns None where it is not (no C compiler at build time, another platform): the
trajectory then runs its pure-Python path. :class:`NativeLibrary` loads one from any path (the
tests).
"""
from __future__ import annotations

import ctypes
import os
import struct
from pathlib import Path
from typing import Sequence

from plant.compiled import load_once

__all__ = ["LIBRARY", "N_FLAT", "NativeLibrary", "NativeTrajectory", "find"]

#: Where the compiled library is looked for: beside this module.
LIBRARY = Path(__file__).with_name("libtrajectory_native.so")

#: The values of one evaluation: theta[4], omega[4], load[2], tip1[2], tip2[2], grip.
N_FLAT = 15
_IO = 16   # t, the 14 reals, the grip flag (one byte of the last double)


class NativeLibrary:
    """The compiled library at ``path`` (``OSError`` if it cannot be loaded)."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        library = ctypes.CDLL(str(self.path))
        self.evaluate = library.trajectory_evaluate
        self.evaluate.argtypes = None   # ctypes arrays are passed as pointers, unchecked: the fast call
        self.evaluate.restype = ctypes.c_int
        for name in ("trajectory_n_consts", "trajectory_n_io"):
            getattr(library, name).restype = ctypes.c_int
        self.n_consts = library.trajectory_n_consts()
        self.n_io = library.trajectory_n_io()
        #: The address of the trajectory's evaluate for a caller in C (see :class:`NativeTrajectory`).
        self.model_evaluate = ctypes.cast(library.trajectory_model_evaluate, ctypes.c_void_p).value

    def trajectory(self, constants: Sequence[float]) -> "NativeTrajectory":
        return NativeTrajectory(self, constants)


class NativeTrajectory:
    """The compiled reference of one set of trajectory constants.

    Parameters
    ----------
    library : NativeLibrary
    constants : sequence of float
        The constants in the order of ``trajectory_native.c`` (built by
        :class:`controller.trajectory.Trajectory`, which owns their meaning).

    :meth:`evaluate` returns None where the Python path raises (or where the C code leaves the
    decision to it); the caller then runs the Python path, which raises with its full message.
    A caller in C (an FMU's native entry point) calls ``library.model_evaluate`` with
    :attr:`address`: the 14 reals and the grip flag as 0.0 or 1.0 at a time, the same numbers.
    """

    class _Model(ctypes.Structure):
        _fields_ = [("consts", ctypes.c_void_p), ("io", ctypes.c_double * _IO)]

    def __init__(self, library: NativeLibrary, constants: Sequence[float]):
        self.library = library
        values = [float(v) for v in constants]
        if len(values) != library.n_consts or library.n_io != _IO:
            raise ValueError(f"{library.path}: the library expects {library.n_consts} constants and "
                             f"{library.n_io} values, this module gives {len(values)} and {_IO} "
                             f"(a library of another version)")
        self._consts = (ctypes.c_double * len(values))(*values)
        self._io = (ctypes.c_double * _IO)()
        self.evaluate = self._evaluator()
        self._model = self._Model(ctypes.addressof(self._consts))
        self.address = ctypes.addressof(self._model)

    def _evaluator(self):
        """The hot path as a closure over its few objects (no attribute look-ups per call):
        one pack of t, the C call, one unpack of the 14 reals and the grip byte as a tuple."""
        io, consts, call = self._io, self._consts, self.library.evaluate
        pack = struct.Struct("=d").pack_into
        unpack = struct.Struct("=14d?").unpack_from   # the grip flag comes out as a bool
        offset = ctypes.sizeof(ctypes.c_double)

        def evaluate(t):
            """The 15 values of :meth:`Trajectory.evaluate_flat` at the float ``t``, or None (then
            run Python)."""
            pack(io, 0, t)
            if call(consts, io):
                return None
            return unpack(io, offset)

        return evaluate


_found: list = []


def find() -> NativeLibrary | None:
    """The library beside this module, loaded once per process; None if it is not there or does
    not load (then the trajectory runs in Python)."""
    return load_once(LIBRARY, NativeLibrary, _found)
