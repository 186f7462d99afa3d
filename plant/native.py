"""The plant compiled: the native twin of :class:`plant.model.DualArmModel` (``native.c`` beside
this module, the same floating point operations in the same order: the results are the Python
path's bit for bit, and it fails exactly where the Python path raises, which the tests hold).

The C model is one plain struct (fmus/c/standalone/model.h): ``plant_setup`` builds it from the
parameter values, ``plant_evaluate`` and ``plant_advance`` are ``output_vector`` and ``step``,
``plant_explain`` says what Python raises where they fail. The pythonfmu FMU's entry point steps
it (:class:`NativePlant`, its state in the struct), a standalone FMU's FMI layer too, and the
Python path takes its RK4 pieces from it. Its memory layouts are defined here (:data:`CONSTS`,
:data:`STATE` ...) and generated into ``native_layout.h`` (:data:`HEADER`).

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

from .compiled import DOUBLE, CompiledModel, ModelLibrary, load_once
from .dynamics import arms
from .kinematics import arm_bases
from .layout import Header, Layout, enum, parameter_layout
from .model import PlantOutputs, PlantState
from .parameters import PlantParameters

__all__ = ["LIBRARY", "PARAMETERS", "ARM", "CONSTS", "STATE", "INPUTS", "OUTPUTS", "PIECE", "HEADER", "constants",
           "NativeLibrary", "NativePlant", "find"]

#: Where the compiled library is looked for: beside this module.
LIBRARY = Path(__file__).with_name("libnative.so")

#: The parameter values plant_setup reads: the FMU's parameter variables, in order.
PARAMETERS = parameter_layout(PlantParameters)
#: One arm's constants (plant.arm.TwoLinkArm).
ARM = Layout(("K1", 1), ("K2", 1), ("K3", 1), ("la", 1), ("lb", 1), ("ba", 1), ("bb", 1))
#: What plant_setup builds from the parameters (:func:`constants` is Python's).
CONSTS = Layout(("arm1", ARM.size), ("arm2", ARM.size), ("mu", 1), ("g", 1), ("base1_x", 1), ("base2_x", 1))
#: The state, PlantState.pack's order.
STATE = Layout(*zip(PlantState._fields, (8, 4, 1, 2)))
#: The C model's inputs (a Boolean as 0.0 or 1.0) and values: the adapter's.
INPUTS = Layout(("u", 4), ("grip", 1))
OUTPUTS = Layout.of_names(PlantOutputs.NAMES)
#: An RK4 piece's in and out values (plant_rk4_piece, plant_forces): the forces at its end, if
#: they could be computed (has_F), for the step that ends there.
PIECE = Layout(("x", 8), ("tau", 4), ("mass", 1), ("a", 1), ("b", 1), ("max_substep", 1), ("guess", 2),
               ("has_guess", 1), ("F", 4), ("has_F", 1))

HEADER = Header("plant/native_layout.h", "The layouts of plant/native.py for plant/native.c.", lambda: [
    enum("PLANT_P", PARAMETERS, "the parameters (PlantParameters' fields)"),
    enum("PLANT_ARM", ARM, "one arm's constants"),
    enum("PLANT_C", CONSTS, "the constants plant_setup builds"),
    enum("PLANT_S", STATE, "the state (PlantState.pack)"),
    enum("PLANT_IN", INPUTS, "the inputs"),
    enum("PLANT_O", OUTPUTS, "the values (PlantOutputs.NAMES)"),
    enum("PLANT_IO", PIECE, "an RK4 piece's values"),
], checksum_name="PLANT_LAYOUT")


def constants(params: PlantParameters) -> list[float]:
    """The constants of :data:`CONSTS` as Python computes them (what plant_setup must build)."""
    arm1, arm2 = arms(params)
    values = [v for arm in (arm1, arm2) for v in (arm.K1, arm.K2, arm.K3, arm.la, arm.lb, arm.ba, arm.bb)]
    return values + [params.mu, params.g, *arm_bases(params.d2)]


_PIECE_IN = struct.Struct(f"{PIECE.offset('F')}d")   # x .. has_guess
_X, _GUESS, _F = struct.Struct("8d"), struct.Struct("2d"), struct.Struct("4d")


class NativeLibrary(ModelLibrary):
    """The compiled library at ``path`` (``OSError`` if it cannot be loaded, ``ValueError`` if it is
    of another version: its layouts are not this module's): the model's functions
    (:class:`~plant.compiled.ModelLibrary`) and the plant's own, the RK4 pieces and forces of the
    Python path and the noise rows."""

    prefix, header = "plant", HEADER
    parameters, inputs, consts, state = PARAMETERS, INPUTS, CONSTS, STATE

    def __init__(self, path: str | os.PathLike):
        super().__init__(path)
        self.rk4_piece, self.forces = self.function("rk4_piece"), self.function("forces")
        self.noise_row = self.function("noise_row", None, (ctypes.c_double, ctypes.c_double, ctypes.c_double,
                                                           ctypes.c_void_p))
        #: The address of the advance for the pythonfmu shim (which refuses non-finite outputs
        #: itself, see native.c), for :meth:`AdapterSlave.offer_native`.
        self.shim_advance_address = self.address("shim_advance")

    def plant(self, params: PlantParameters) -> "NativePlant":
        """The C model of ``params``, set up."""
        return NativePlant(self, params)


class NativePlant(CompiledModel):
    """One C model of the plant (the struct of native.c), built by plant_setup from ``params``
    (:class:`~plant.compiled.CompiledModel`): its ``state`` (:data:`STATE`, PlantState.pack's
    order) is where the adapter keeps its ``PlantState`` (``PackedState``), its ``consts``
    :data:`CONSTS`."""

    def __init__(self, library: NativeLibrary, params: PlantParameters):
        super().__init__(library, params)
        self._io = (ctypes.c_double * PIECE.size)()
        self._end = None   # (x_b, tau, mass, guess, F) of the last piece: F is computed with it

    # ---------------------------------------------------------------- the Python path's pieces

    def rk4_piece(self, x: Sequence[float], tau: Sequence[float], mass: float, a: float, b: float,
                  max_substep: float, guess=None):
        """(x_b, guess) as :func:`plant.integrators.rk4` with the model's derivative, or None where
        that raises (the caller runs the Python path then, which raises with its message)."""
        io = self._io
        _PIECE_IN.pack_into(io, 0, *x, *tau, mass, a, b, max_substep,
                            *((0.0, 0.0, 0.0) if guess is None else (*guess, 1.0)))
        if self.library.rk4_piece(self.memory, io):
            self._end = None
            return None
        x_b = _X.unpack_from(io, 0)
        guess_b = _GUESS.unpack_from(io, PIECE.offset("guess") * DOUBLE) if io[PIECE.offset("has_guess")] else None
        self._end = None if not io[PIECE.offset("has_F")] else \
            (x_b, tau, mass, guess_b, _F.unpack_from(io, PIECE.offset("F") * DOUBLE))
        return x_b, guess_b

    def forces(self, x: Sequence[float], tau: Sequence[float], mass: float, guess=None):
        """F = (F1, Fs1y, F2, Fs2y) at ``x`` as :meth:`plant.model.DualArmModel.forces`, or None.

        At the end of the last :meth:`rk4_piece` (the same objects passed back, as a step does)
        they were computed in the same call (where they could be: else this call fails)."""
        end = self._end
        if end is not None and end[0] is x and end[1] is tau and end[2] == mass and end[3] is guess:
            return end[4]
        io = self._io
        _PIECE_IN.pack_into(io, 0, *x, *tau, mass, 0.0, 0.0, 0.0,
                            *((0.0, 0.0, 0.0) if guess is None else (*guess, 1.0)))
        if self.library.forces(self.memory, io):
            return None
        return _F.unpack_from(io, PIECE.offset("F") * DOUBLE)

    # ---------------------------------------------------------------- the model, driven from Python

    def evaluate(self, t: float) -> tuple[int, tuple[float, ...]]:
        """(code, values): plant_evaluate at t (code 0: the values of ``output_vector``)."""
        out = (ctypes.c_double * OUTPUTS.size)()
        return self.library.evaluate(self.address, t, None, out), tuple(out)

    def advance(self, t: float, h: float, end: float, u: Sequence[float], grip: bool) -> tuple[int, tuple[float, ...]]:
        """(code, values at ``end``): plant_advance from t over h with u and grip held."""
        out = (ctypes.c_double * OUTPUTS.size)()
        inputs = (ctypes.c_double * INPUTS.size)(*u, 1.0 if grip else 0.0)
        return self.library.advance(self.address, t, h, end, inputs, out), tuple(out)


_found: list = []


def find() -> NativeLibrary | None:
    """The library beside this module, loaded once per process; None if it is not there or does
    not load (then the plant runs in Python)."""
    return load_once(LIBRARY, NativeLibrary, _found)
