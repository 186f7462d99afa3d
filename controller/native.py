"""The control law compiled: the native twin of :meth:`controller.sliding_mode.SlidingModeLaw.evaluate`
with the fuzzy unit's fast path (``native.c`` beside this module, the same operations in the same
order: the results are the Python path's bit for bit, which the tests hold).

The library is compiled when an FMU that embeds this module is built and sits beside it as
``libnative.so`` (see the FMU builder); :func:`find` loads it from there, once per process, and
returns None where it is not (no C compiler at build time, another platform): the law then runs
its pure-Python path. :class:`NativeLibrary` loads one from any path (the tests).
"""
from __future__ import annotations

import ctypes
import os
import struct
from pathlib import Path
from typing import Sequence

from plant.arm import TwoLinkArm
from plant.compiled import load_once

from .fuzzy.unit import FuzzyUnit

__all__ = ["LIBRARY", "N_FLAT", "NativeLaw", "NativeLibrary", "NativeSampled", "find"]

#: Where the compiled library is looked for: beside this module.
LIBRARY = Path(__file__).with_name("libnative.so")

#: The values of one evaluation: u[4], u_eq[4], sigma[4], lambda[4], Gamma[4], e[4], de[4], V[2].
N_FLAT = 30
_IN = 20    # theta_ref[4], omega_ref[4], theta[4], omega[4], u_eq_hat[4]
_IO = _IN + N_FLAT


class NativeLibrary:
    """The compiled library at ``path`` (``OSError`` if it cannot be loaded)."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        library = ctypes.CDLL(str(self.path))
        self.evaluate = library.controller_evaluate
        self.evaluate.argtypes = None   # ctypes arrays are passed as pointers, unchecked: the fast call
        self.evaluate.restype = ctypes.c_int
        for name in ("controller_n_consts", "controller_n_io"):
            getattr(library, name).restype = ctypes.c_int
        self.n_consts = library.controller_n_consts()
        self.n_io = library.controller_n_io()
        library.controller_n_state.restype = ctypes.c_int
        self.n_state = library.controller_n_state()
        #: The addresses of the sampled controller's evaluate and advance (see :class:`NativeSampled`).
        self.sampled_evaluate = ctypes.cast(library.sampled_evaluate, ctypes.c_void_p).value
        self.sampled_advance = ctypes.cast(library.sampled_advance, ctypes.c_void_p).value

    def law(self, arms: Sequence[TwoLinkArm], fuzzy: FuzzyUnit | None, lambda_smc: float,
            Gamma_smc: float) -> "NativeLaw":
        return NativeLaw(self, arms, fuzzy, lambda_smc, Gamma_smc)


def _output_set_terms(out) -> list[float]:
    """A fuzzy unit's ``_OutputSet`` as native.c reads it."""
    return [*out.width, *out.p, *out.hl2, *out.hr2, *out.gap, *out.gap_mid]


class NativeLaw:
    """The compiled law of one set of controller constants.

    Parameters
    ----------
    library : NativeLibrary
    arms : two TwoLinkArm
        The nominal arms of M_nom (only K1, K2, K3 enter).
    fuzzy : FuzzyUnit or None
        The fuzzy unit whose gains the law uses (MIMO-FSMC), or None for the fixed SMC gains.
    lambda_smc, Gamma_smc : float
        The fixed gains of classical SMC.

    :meth:`evaluate` returns None where the Python path raises (or where the C code leaves the
    decision to it); the caller then runs the Python path, which raises with its full message.
    """

    def __init__(self, library: NativeLibrary, arms: Sequence[TwoLinkArm], fuzzy: FuzzyUnit | None,
                 lambda_smc: float, Gamma_smc: float):
        self.library = library
        values = [1.0 if fuzzy is not None else 0.0, float(lambda_smc), float(Gamma_smc)]
        if fuzzy is not None:
            values += [fuzzy._sf_e, fuzzy._sf_de]
        else:
            values += [0.0, 0.0]
        for arm in arms:
            values += [arm.K1, arm.K2, arm.K3]
        if fuzzy is not None:
            values += [float(k) for k in fuzzy._lambda_rule]
            values += [float(k) for k in fuzzy._gamma_rule]
            values += _output_set_terms(fuzzy._lambda_set) + _output_set_terms(fuzzy._gamma_set)
        else:
            values += [0.0] * (2 * 25 + 2 * 28)
        if len(values) != library.n_consts or library.n_io != _IO:
            raise ValueError(f"{library.path}: the library expects {library.n_consts} constants and "
                             f"{library.n_io} values, this module gives {len(values)} and {_IO} "
                             f"(a library of another version)")
        self._consts = (ctypes.c_double * len(values))(*values)
        self._io = (ctypes.c_double * _IO)()
        self.evaluate = self._evaluator()

    def _evaluator(self):
        """The hot path as a closure over its few objects (no attribute look-ups per call):
        one pack of the inputs, the C call, one unpack of the outputs as a tuple."""
        io, consts, call = self._io, self._consts, self.library.evaluate
        pack = struct.Struct(f"={_IN}d").pack_into       # twice as fast as io[0:20] = ...
        unpack = struct.Struct(f"={N_FLAT}d").unpack_from   # and io[20:50] gives a list
        offset = _IN * ctypes.sizeof(ctypes.c_double)
        rejected = (struct.error, TypeError, ValueError, OverflowError)

        def evaluate(theta_ref, omega_ref, theta, omega, u_eq_hat):
            """The 30 values of :meth:`SlidingModeLaw.evaluate_flat`, or None (then run Python)."""
            try:
                pack(io, 0, *theta_ref, *omega_ref, *theta, *omega, *u_eq_hat)
            except rejected:
                return None   # not 4 numbers each: the Python path says what is wrong
            if call(consts, io):
                return None
            return unpack(io, offset)

        return evaluate


class NativeSampled:
    """A :class:`controller.sampled.SampledController` in C, for a caller that evaluates and
    advances it there (an FMU's native entry point): ``library.sampled_evaluate`` and
    ``library.sampled_advance`` called with :attr:`address` are ``output_flat`` and
    ``advance_flat`` on the state in ``state`` (a ctypes array of the 8 floats of
    ``ControllerState.pack``, which they read and write), the same numbers bit for bit.

    Parameters
    ----------
    law : NativeLaw
        The compiled law (kept alive with this object).
    T_filter : float
        The time constant of the u_eq filter.
    state : ctypes array of 8 double
    """

    class _Sampled(ctypes.Structure):
        _fields_ = [("consts", ctypes.c_void_p), ("state", ctypes.c_void_p), ("T_filter", ctypes.c_double),
                    ("io", ctypes.c_double * _IO)]

    def __init__(self, law: NativeLaw, T_filter: float, state):
        if len(state) != law.library.n_state:
            raise ValueError(f"{law.library.path}: the library keeps {law.library.n_state} state values, "
                             f"this state has {len(state)} (a library of another version)")
        self.library, self.law, self.state = law.library, law, state
        self._model = self._Sampled(ctypes.addressof(law._consts), ctypes.addressof(state), float(T_filter))
        self.address = ctypes.addressof(self._model)


_found: list = []


def find() -> NativeLibrary | None:
    """The library beside this module, loaded once per process; None if it is not there or does
    not load (then the law runs in Python)."""
    return load_once(LIBRARY, NativeLibrary, _found)
