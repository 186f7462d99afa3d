"""The plant's hot path compiled: the native twin of :func:`plant.dynamics.accelerations` and of
:func:`plant.integrators.rk4` (``native.c`` beside this module, the same operations in the same
order: the results are the Python path's bit for bit, which the tests hold).

The library is compiled when an FMU that embeds this module is built and sits beside it as
``libnative.so`` (see the FMU builder); :func:`find` loads it from there, once per process, and
returns None where it is not (no C compiler at build time, another platform): the model then
runs its pure-Python path. :class:`NativeLibrary` loads one from any path (the tests).
"""
from __future__ import annotations

import ctypes
import os
import struct
from pathlib import Path
from typing import Sequence

from .arm import TwoLinkArm
from .compiled import load_once

__all__ = ["LIBRARY", "NativeLibrary", "NativeDynamics", "NativePlant", "find"]

#: Where the compiled library is looked for: beside this module.
LIBRARY = Path(__file__).with_name("libnative.so")

_IO = 23   # x[8], tau[4], mass, a, b, max_substep, guess[2], has_guess, F[4]
_IN, _X, _GUESS, _F = struct.Struct("19d"), struct.Struct("8d"), struct.Struct("2d"), struct.Struct("4d")


class NativeLibrary:
    """The compiled library at ``path`` (``OSError`` if it cannot be loaded)."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        library = ctypes.CDLL(str(self.path))
        self.rk4_piece = library.dualarm_rk4_piece
        self.forces = library.dualarm_forces
        for f in (self.rk4_piece, self.forces):
            f.argtypes = None   # ctypes arrays are passed as pointers, unchecked: the fast call
            f.restype = ctypes.c_int
        for name in ("dualarm_n_consts", "dualarm_n_state", "dualarm_n_parameters"):
            getattr(library, name).restype = ctypes.c_int
        self.n_consts = library.dualarm_n_consts()
        self.n_state = library.dualarm_n_state()
        self.n_parameters = library.dualarm_n_parameters()
        #: The addresses of the stepping model's evaluate and advance (see :class:`NativePlant`).
        self.plant_evaluate = ctypes.cast(library.plant_evaluate, ctypes.c_void_p).value
        self.plant_advance = ctypes.cast(library.plant_advance, ctypes.c_void_p).value

    def dynamics(self, arm1: TwoLinkArm, arm2: TwoLinkArm, mu: float, g: float) -> "NativeDynamics":
        return NativeDynamics(self, arm1, arm2, mu, g)


class NativeDynamics:
    """The compiled right-hand side and RK4 piece of one set of plant constants.

    :meth:`rk4_piece` and :meth:`forces` return None where the force solve did not converge;
    the caller then runs the Python path, which raises the error with its full message.
    """

    def __init__(self, library: NativeLibrary, arm1: TwoLinkArm, arm2: TwoLinkArm, mu: float, g: float):
        self.library = library
        values = [v for arm in (arm1, arm2) for v in (arm.K1, arm.K2, arm.K3, arm.la, arm.lb, arm.ba, arm.bb)]
        values += [mu, g]
        if len(values) != library.n_consts:
            raise ValueError(f"{library.path}: the library expects {library.n_consts} constants, "
                             f"this module gives {len(values)} (a library of another version)")
        self._consts = (ctypes.c_double * len(values))(*values)
        self._io = (ctypes.c_double * _IO)()
        self._end = None   # (x_b, tau, mass, guess, F) of the last piece: F is computed with it

    def rk4_piece(self, x: Sequence[float], tau: Sequence[float], mass: float, a: float, b: float,
                  max_substep: float, guess=None):
        """(x_b, guess) as :func:`plant.integrators.rk4` with the model's derivative, or None."""
        io = self._io
        _IN.pack_into(io, 0, *x, *tau, mass, a, b, max_substep,
                      *((0.0, 0.0, 0.0) if guess is None else (*guess, 1.0)))
        if self.library.rk4_piece(self._consts, io):
            self._end = None
            return None
        x_b, guess_b = _X.unpack_from(io, 0), (_GUESS.unpack_from(io, 16 * 8) if io[18] else None)
        self._end = (x_b, tau, mass, guess_b, _F.unpack_from(io, 19 * 8))
        return x_b, guess_b

    def forces(self, x: Sequence[float], tau: Sequence[float], mass: float, guess=None):
        """F = (F1, Fs1y, F2, Fs2y) at ``x`` as :meth:`plant.model.DualArmModel.forces`, or None.

        At the end of the last :meth:`rk4_piece` (the same objects passed back, as a step does)
        they were computed in the same call."""
        end = self._end
        if end is not None and end[0] is x and end[1] is tau and end[2] == mass and end[3] is guess:
            return end[4]
        io = self._io
        _IN.pack_into(io, 0, *x, *tau, mass, 0.0, 0.0, 0.0,
                      *((0.0, 0.0, 0.0) if guess is None else (*guess, 1.0)))
        if self.library.forces(self._consts, io):
            return None
        return _F.unpack_from(io, 19 * 8)


class NativePlant:
    """A :class:`plant.model.DualArmModel` whose step runs in C, for a caller that steps it there
    (an FMU's native entry point): ``library.plant_evaluate`` and ``library.plant_advance``
    called with :attr:`address` are ``output_vector`` and ``step`` followed by ``output_vector``
    on the state in ``state`` (a ctypes array of the 15 floats of ``PlantState.pack``, which they
    read and write), the same numbers bit for bit; the C computes the noise rows itself.

    Parameters
    ----------
    model : DualArmModel
        With its compiled dynamics (``model.native``).
    state : ctypes array of 15 double
    """

    class _Plant(ctypes.Structure):
        # p: native.c's parameters (D1 .. MAX_SUBSTEP), io: dualarm_rk4_piece's
        _fields_ = [("consts", ctypes.c_void_p), ("state", ctypes.c_void_p), ("p", ctypes.c_double * 10),
                    ("io", ctypes.c_double * _IO)]

    def __init__(self, model, state):
        dynamics = model.native
        library = dynamics.library
        p, noise = model.params, model.noise
        parameters = (p.d1, model.bases[0], model.bases[1], p.load_mass_initial, p.load_mass_final,
                      p.load_mass_change_time, noise.std, noise.period, float(noise.seed), p.max_substep)
        if len(state) != library.n_state or len(parameters) != library.n_parameters:
            raise ValueError(f"{library.path}: the library keeps {library.n_state} state values and "
                             f"{library.n_parameters} parameters, this module {len(state)} and "
                             f"{len(parameters)} (a library of another version)")
        self.library, self.dynamics, self.state = library, dynamics, state
        self._model = self._Plant(ctypes.addressof(dynamics._consts), ctypes.addressof(state),
                                  (ctypes.c_double * len(parameters))(*parameters))
        self.address = ctypes.addressof(self._model)


_found: list = []


def find() -> NativeLibrary | None:
    """The library beside this module, loaded once per process; None if it is not there or does
    not load (then the plant runs in Python)."""
    return load_once(LIBRARY, NativeLibrary, _found)
