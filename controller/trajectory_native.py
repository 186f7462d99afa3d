"""The reference trajectory compiled: the native twin of :meth:`controller.trajectory.Trajectory.evaluate`
with the inverse kinematics of :mod:`controller.inverse_kinematics` (``trajectory_native.c`` beside
this module, the same operations in the same order: the results are the Python path's bit for
bit, and it fails exactly where the Python path raises, which the tests hold).

The C model is one plain struct without state (fmus/c/standalone/model.h): ``trajectory_setup``
builds the constants from the parameter values as :class:`~controller.trajectory.Trajectory` does,
``trajectory_evaluate`` is ``evaluate_flat``, ``trajectory_explain`` says what Python raises where
it fails. The Python trajectory takes its values from ``trajectory_reference``. The memory
layouts are defined here and generated into ``trajectory_layout.h`` (:data:`HEADER`).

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

from plant.compiled import DOUBLE, CompiledModel, ModelLibrary, load_once
from plant.layout import Header, Layout, array, enum, parameter_layout

from . import trajectory
from .inverse_kinematics import _TWO_PI, SINGULARITY_TOLERANCE, WORKSPACE_TOLERANCE
from .trajectory import FLAT_ORDER, TrajectoryParameters

__all__ = ["LIBRARY", "N_FLAT", "PARAMETERS", "CONSTS", "VALUES", "REFERENCE", "HEADER", "NativeLibrary",
           "NativeTrajectory", "find"]

#: Where the compiled library is looked for: beside this module.
LIBRARY = Path(__file__).with_name("libtrajectory_native.so")

#: The parameter values trajectory_setup reads: the FMU's parameter variables, in order.
PARAMETERS = parameter_layout(TrajectoryParameters)
#: What trajectory_setup builds, Trajectory._native_constants' order (Python's values).
CONSTS = Layout(("rate", 1), ("t_grasp", 1), ("t_switch", 1), ("tip1_start", 2), ("tip2_start", 2),
                ("tip1_final", 2), ("tip2_final", 2), ("circle", 2), ("circle_r", 1), ("psi_start", 1),
                ("psi_final", 1), ("half_d1", 1), ("load_wait", 2), ("base", 2), ("L", 4), ("elbow", 2),
                ("centre", 2), ("singularity", 1), ("two_pi", 1))
#: The values (Trajectory.evaluate_flat: FLAT_ORDER), grip as 0.0 or 1.0.
VALUES = Layout(*((name, {"theta": 4, "omega": 4, "grip": 1}.get(name, 2)) for name in FLAT_ORDER))
#: trajectory_reference's in and out values: t, the values (grip as one byte, read as a bool).
REFERENCE = Layout(("t", 1), *VALUES.fields)
#: The values of one evaluation.
N_FLAT = VALUES.size
#: The constants of the trajectory's definition that trajectory_setup needs (trajectory.py's,
#: inverse_kinematics.py's): no value is written twice.
FIXED = (trajectory._RATE, trajectory.GRIP_TIME_TOLERANCE, *trajectory._ELBOW_SIGN, *trajectory._SHOULDER_CENTRE,
         SINGULARITY_TOLERANCE, _TWO_PI, WORKSPACE_TOLERANCE)

HEADER = Header("controller/trajectory_layout.h",
                "The layouts of controller/trajectory_native.py for controller/trajectory_native.c.", lambda: [
    enum("TRAJECTORY_P", PARAMETERS, "the parameters (TrajectoryParameters' fields)"),
    enum("TRAJECTORY_C", CONSTS, "the constants trajectory_setup builds"),
    enum("TRAJECTORY_O", VALUES, "the values (Trajectory.evaluate_flat)"),
    enum("TRAJECTORY_REF", REFERENCE, "trajectory_reference's values"),
    array("double", "TRAJECTORY_FIXED", FIXED, "rate, grip time tolerance, elbow signs, shoulder centres, "
                                               "singularity tolerance, 2 pi, workspace tolerance"),
], checksum_name="TRAJECTORY_LAYOUT")

class NativeLibrary(ModelLibrary):
    """The compiled library at ``path`` (``OSError`` if it cannot be loaded, ``ValueError`` if it is
    of another version: its layouts are not this module's): the model's functions
    (:class:`~plant.compiled.ModelLibrary`, no state) and the hot path, ``trajectory_reference``."""

    prefix, header = "trajectory", HEADER
    parameters, consts = PARAMETERS, CONSTS

    def __init__(self, path: str | os.PathLike):
        super().__init__(path)
        self.reference = self.function("reference")

    def trajectory(self, params: TrajectoryParameters) -> "NativeTrajectory":
        """The C model of ``params``, set up."""
        return NativeTrajectory(self, params)


class NativeTrajectory(CompiledModel):
    """One C model of the reference (the struct of trajectory_native.c), built by trajectory_setup
    (:class:`~plant.compiled.CompiledModel`), its ``consts`` :data:`CONSTS`."""

    def __init__(self, library: NativeLibrary, params: TrajectoryParameters):
        super().__init__(library, params)
        self._io = (ctypes.c_double * REFERENCE.size)()
        #: The hot path: ``reference(t)`` gives the 15 values of :meth:`Trajectory.evaluate_flat` at
        #: the float t (grip a bool), or None where Python raises.
        self.reference = self._reference()

    def _reference(self):
        """The hot path as a closure over its few objects (no attribute look-ups per call): one
        pack of t, the C call, one unpack of the 14 reals and the grip byte as a tuple."""
        io, model, call = self._io, self.memory, self.library.reference
        pack = struct.Struct("=d").pack_into
        unpack = struct.Struct(f"={N_FLAT - 1}d?").unpack_from   # the grip flag comes out as a bool
        offset = REFERENCE.offset("theta") * DOUBLE

        def reference(t):
            pack(io, 0, t)
            if call(model, io):
                return None
            return unpack(io, offset)

        return reference

    def evaluate(self, t: float) -> tuple[int, tuple[float, ...]]:
        """(code, values): trajectory_evaluate at t (code 0: evaluate_flat's values, grip 0.0 or 1.0)."""
        out = (ctypes.c_double * VALUES.size)()
        return self.library.evaluate(self.address, t, None, out), tuple(out)


_found: list = []


def find() -> NativeLibrary | None:
    """The library beside this module, loaded once per process; None if it is not there or does
    not load (then the trajectory runs in Python)."""
    return load_once(LIBRARY, NativeLibrary, _found)
