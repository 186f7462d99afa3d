"""The controller compiled: the native twin of :class:`controller.sampled.SampledController` with the
law of :meth:`controller.sliding_mode.SlidingModeLaw.evaluate` and the fuzzy unit's fast path
(``native.c`` beside this module, the same operations in the same order: the results are the
Python path's bit for bit, and it fails exactly where the Python path raises, which the tests hold).

The C model is one plain struct (fmus/c/standalone/model.h): ``controller_setup`` builds the law
from the parameter values (the nominal arms, the fuzzy output sets, Table 1's consequents), and
rebuilds it keeping the state when a tunable parameter changes; ``controller_evaluate`` is
``output_flat``, ``controller_advance`` is ``advance_flat``, ``controller_explain`` says what
Python raises where they fail. The Python law takes its values from ``controller_law``. The memory
layouts are defined here and generated into ``native_layout.h`` (:data:`HEADER`).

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

from plant.compiled import DOUBLE, CompiledModel, ModelLibrary, load_once
from plant.layout import Header, Layout, array, enum, parameter_layout

from .fuzzy.rules import OUTPUT_TERMS, RULE_TABLE
from .fuzzy.unit import FuzzyUnit
from .sliding_mode import FLAT_ORDER, ControllerParameters, SlidingModeLaw

__all__ = ["LIBRARY", "N_FLAT", "PARAMETERS", "ARM", "OUTPUT_SET", "CONSTS", "STATE", "INPUTS", "FLAT", "LAW",
           "VALUES", "HEADER", "constants", "NativeLibrary", "NativeController", "find"]

#: Where the compiled library is looked for: beside this module.
LIBRARY = Path(__file__).with_name("libnative.so")

#: The parameter values controller_setup reads: the FMU's parameter variables, in order.
PARAMETERS = parameter_layout(ControllerParameters)
#: One nominal arm's constants (plant.arm.TwoLinkArm: only K1..K3 enter M_nom).
ARM = Layout(("K1", 1), ("K2", 1), ("K3", 1))
#: One output's closed-form centroid terms (controller.fuzzy.unit._OutputSet).
OUTPUT_SET = Layout(("width", 5), ("p", 5), ("hl2", 5), ("hr2", 5), ("gap", 4), ("gap_mid", 4))
#: What controller_setup builds (:func:`constants` is Python's): Table 1's consequents as indices
#: into OUTPUT_TERMS ([5 i_e + i_de]) and the output sets, for the fuzzy law (zero for SMC).
CONSTS = Layout(("arm1", ARM.size), ("arm2", ARM.size), ("lambda_rule", 25), ("gamma_rule", 25),
                ("lambda_set", OUTPUT_SET.size), ("gamma_set", OUTPUT_SET.size))
#: The state, ControllerState.pack's order.
STATE = Layout(("u_eq_hat", 4), ("previous_V", 2), ("previous_time", 1), ("has_previous", 1))
#: The C model's inputs, and the law's values (SlidingModeLaw.evaluate_flat, FLAT_ORDER).
INPUTS = Layout(("theta_ref", 4), ("omega_ref", 4), ("theta", 4), ("omega", 4))
FLAT = Layout(*((name, 2 if name == "V" else 4) for name in FLAT_ORDER))
#: The law's in and out values (controller_law), and the C model's values (the law's, then Vdot).
LAW = Layout(*INPUTS.fields, ("u_eq_hat", 4), *FLAT.fields)
VALUES = Layout(*FLAT.fields, ("Vdot", 2))
#: The values of one evaluation of the law.
N_FLAT = FLAT.size


def _table(column: int) -> list[int]:
    term = {t: k for k, t in enumerate(OUTPUT_TERMS)}
    return [term[cell[column]] for row in RULE_TABLE for cell in row]


HEADER = Header("controller/native_layout.h", "The layouts of controller/native.py for controller/native.c.", lambda: [
    enum("CONTROLLER_P", PARAMETERS, "the parameters (ControllerParameters' fields)"),
    enum("CONTROLLER_ARM", ARM, "one nominal arm's constants"),
    enum("CONTROLLER_SET", OUTPUT_SET, "one output set's centroid terms"),
    enum("CONTROLLER_C", CONSTS, "the constants controller_setup builds"),
    enum("CONTROLLER_S", STATE, "the state (ControllerState.pack)"),
    enum("CONTROLLER_IN", INPUTS, "the inputs"),
    enum("CONTROLLER_LAW", LAW, "the law's values (controller_law)"),
    enum("CONTROLLER_O", VALUES, "the values (the law's, then Vdot)"),
    array("unsigned char", "CONTROLLER_LAMBDA_RULE", _table(0), "Table 1: lambda's term of rule [5 i_e + i_de]"),
    array("unsigned char", "CONTROLLER_GAMMA_RULE", _table(1), "Table 1: Gamma's term"),
], checksum_name="CONTROLLER_LAYOUT")


def _output_set_terms(out) -> list[float]:
    return [*out.width, *out.p, *out.hl2, *out.hr2, *out.gap, *out.gap_mid]


def constants(params: ControllerParameters) -> list[float]:
    """The constants of :data:`CONSTS` as Python computes them (what controller_setup must build)."""
    law = SlidingModeLaw(params)
    values = [v for arm in law._arms for v in (arm.K1, arm.K2, arm.K3)]
    unit: FuzzyUnit | None = law._fuzzy
    if unit is None:
        return values + [0.0] * (CONSTS.size - len(values))
    return (values + [float(k) for k in (*unit._lambda_rule, *unit._gamma_rule)]
            + _output_set_terms(unit._lambda_set) + _output_set_terms(unit._gamma_set))


class NativeLibrary(ModelLibrary):
    """The compiled library at ``path`` (``OSError`` if it cannot be loaded, ``ValueError`` if it is
    of another version: its layouts are not this module's): the model's functions
    (:class:`~plant.compiled.ModelLibrary`) and the law's hot path, ``controller_law``."""

    prefix, header = "controller", HEADER
    parameters, inputs, consts, state = PARAMETERS, INPUTS, CONSTS, STATE

    def __init__(self, path: str | os.PathLike):
        super().__init__(path)
        self.law = self.function("law")

    def controller(self, params: ControllerParameters) -> "NativeController":
        """The C model of ``params``, set up."""
        return NativeController(self, params)


class NativeController(CompiledModel):
    """One C model of the controller (the struct of native.c), built by controller_setup
    (:class:`~plant.compiled.CompiledModel`), its :meth:`setup` again with the state kept when a
    tunable parameter changes: its ``state`` (:data:`STATE`, ControllerState.pack's order) is
    where the adapter keeps its ``ControllerState`` (``PackedState``), its ``consts``
    :data:`CONSTS`."""

    def __init__(self, library: NativeLibrary, params: ControllerParameters):
        super().__init__(library, params)
        self._io = (ctypes.c_double * LAW.size)()
        #: The law's hot path: ``law(theta_ref, omega_ref, theta, omega, u_eq_hat)`` gives the 30
        #: values of :meth:`SlidingModeLaw.evaluate_flat`, or None where Python raises.
        self.law = self._law()

    def _law(self):
        """The law's hot path as a closure over its few objects (no attribute look-ups per call):
        one pack of the inputs, the C call, one unpack of the values as a tuple."""
        io, model, call = self._io, self.memory, self.library.law
        pack = struct.Struct(f"={LAW.offset('u')}d").pack_into     # twice as fast as io[0:20] = ...
        unpack = struct.Struct(f"={N_FLAT}d").unpack_from           # and io[20:50] gives a list
        offset = LAW.offset("u") * DOUBLE
        rejected = (struct.error, TypeError, ValueError, OverflowError)

        def evaluate(theta_ref, omega_ref, theta, omega, u_eq_hat):
            """The 30 values of :meth:`SlidingModeLaw.evaluate_flat`, or None where Python raises
            (then the Python path raises with its message)."""
            try:
                pack(io, 0, *theta_ref, *omega_ref, *theta, *omega, *u_eq_hat)
            except rejected:
                return None   # not 4 numbers each: the Python path says what is wrong
            if call(model, io):
                return None
            return unpack(io, offset)

        return evaluate

    # ---------------------------------------------------------------- the model, driven from Python

    def evaluate(self, t: float, inputs: Sequence[float]) -> tuple[int, tuple[float, ...]]:
        """(code, values): controller_evaluate at t (code 0: output_flat's values, then Vdot)."""
        out = (ctypes.c_double * VALUES.size)()
        return self.library.evaluate(self.address, t, (ctypes.c_double * INPUTS.size)(*inputs), out), tuple(out)

    def advance(self, t: float, h: float, values: Sequence[float]) -> int:
        """controller_advance from t over h from the values of :meth:`evaluate` at t."""
        out = (ctypes.c_double * VALUES.size)(*values)
        return self.library.advance(self.address, t, h, t + h, None, out)


_found: list = []


def find() -> NativeLibrary | None:
    """The library beside this module, loaded once per process; None if it is not there or does
    not load (then the law runs in Python)."""
    return load_once(LIBRARY, NativeLibrary, _found)

