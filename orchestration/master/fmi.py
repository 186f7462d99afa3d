"""The FMI versions the master speaks, FMI 2.0 and FMI 3.0 co-simulation: one table each.

What differs between the versions is data here, so that the rest of the master has one code
path for both:

- :data:`STORAGES`: how values are held between FMI calls (one numpy array per storage in
  :class:`~.exchange.Signals`) and handed to them (their ctypes type). A storage is a C
  representation, shared by the versions where it is the same: an FMI 2.0 Real and an FMI 3.0
  Float64 are both ``float64``, so a connection between them moves the value unconverted, and
  an algebraic loop or an error estimate runs over both;
- :class:`FmiVersion`, :data:`FMI2` and :data:`FMI3`: the fmpy class, each FMI type's storage
  and the type named in its get and set functions (``fmi2GetReal``, ``fmi3GetFloat64``),
  whether those take ``nValues``, the life-cycle functions' names, fmpy's FMU-state methods,
  and the few calls whose arguments differ: instantiation (with the instance's log),
  ``fmi2SetupExperiment``, initialization mode (FMI 3.0 takes the start and stop time there),
  whether a discarded step asks to end the simulation, and the four outputs of ``fmi3DoStep``;
- :func:`version_of`, :func:`unsupported` and :func:`connection_problem`: which table an FMU's
  modelDescription uses, which of its variables the master cannot handle (FMI 3.0 arrays and
  clocks), and whether an output of one type may drive an input of another (mixed systems);
- :func:`read_unsigned_bounds`: the ``min``/``max`` of FMI 3.0 unsigned integer variables,
  which fmpy 0.3.32 does not read.

Both versions report failures the same way (fmpy raises ``FMICallException`` with the status;
the status values are the same: 2 discard, 3 error, 4 fatal).
"""

from __future__ import annotations

import os
from ctypes import (
    byref,
    c_bool,
    c_char_p,
    c_double,
    c_float,
    c_int8,
    c_int16,
    c_int32,
    c_int64,
    c_uint8,
    c_uint16,
    c_uint32,
    c_uint64,
    c_void_p,
)
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np
from fmpy.fmi2 import FMU2Slave, fmi2Terminated
from fmpy.fmi3 import FMU3Slave, fmi3IntermediateUpdateCallback, fmi3ValueReference

from .archives import model_description_xml
from .values import FLOAT_TYPES, INTEGER_RANGES

__all__ = ["Storage", "STORAGES", "FLOAT64", "FmiVersion", "FMI2", "FMI3", "version_of", "unsupported",
           "connection_problem", "read_unsigned_bounds", "StepResults", "DISCARD", "FATAL"]

#: The statuses the master acts on (the same values in FMI 2.0 and 3.0).
DISCARD, FATAL = 2, 4


@dataclass(frozen=True)
class Storage:
    """How the values of one C representation are held and passed.

    Attributes
    ----------
    name : str
        ``"float64"``, ``"int32"``, ``"bool32"`` (an fmi2Boolean: a C int holding 0 or 1),
        ``"bool"`` (an fmi3Boolean: a C bool), ``"str"``, ``"bytes"``...
    dtype : numpy dtype
        Of its value array (``object`` for ``str`` and ``bytes``).
    ctype : ctypes type or None
        Of one value in an FMI call (None for ``bytes``: fmi3Get/SetBinary take sizes and pointers).
    boolean : bool
        Its values are Booleans (given to Python as bool).
    """

    name: str
    dtype: Any
    ctype: Any
    boolean: bool = False


STORAGES: dict[str, Storage] = {s.name: s for s in (
    Storage("float64", np.float64, c_double),
    Storage("float32", np.float32, c_float),
    Storage("int8", np.int8, c_int8),
    Storage("uint8", np.uint8, c_uint8),
    Storage("int16", np.int16, c_int16),
    Storage("uint16", np.uint16, c_uint16),
    Storage("int32", np.int32, c_int32),
    Storage("uint32", np.uint32, c_uint32),
    Storage("int64", np.int64, c_int64),
    Storage("uint64", np.uint64, c_uint64),
    Storage("bool32", np.int32, c_int32, boolean=True),
    Storage("bool", np.bool_, c_bool, boolean=True),
    Storage("str", object, c_char_p),
    Storage("bytes", object, None),
)}
#: The storage of FMI 2.0 Reals and FMI 3.0 Float64s: what loops iterate and error control compares.
FLOAT64 = "float64"


class StepResults:
    """The four outputs of one instance's ``fmi3DoStep``, written by every call (ctypes objects)."""

    __slots__ = ("event_handling_needed", "terminate_simulation", "early_return", "last_successful_time")

    def __init__(self):
        self.event_handling_needed, self.terminate_simulation, self.early_return = c_bool(), c_bool(), c_bool()
        self.last_successful_time = c_double()

    def references(self) -> tuple:
        """The pointers fmi3DoStep writes through."""
        return (byref(self.event_handling_needed), byref(self.terminate_simulation), byref(self.early_return),
                byref(self.last_successful_time))


@dataclass(frozen=True)
class FmiVersion:
    """What the master needs to know of one FMI version (see the module docstring).

    Attributes
    ----------
    version : str
        ``"2.0"`` or ``"3.0"``.
    slave : type
        The fmpy class of a co-simulation instance.
    storages : mapping
        FMI type -> storage name (an FMI 2.0 Enumeration is an ``int32``, an FMI 3.0 one an ``int64``).
    functions : mapping
        Storage -> the type in the names of its get and set functions and fmpy's setters.
    counts_values : bool
        The get and set functions take ``nValues`` after the values (FMI 3.0: arrays).
    instantiate_function, initialize_function, do_step : str
        The FMI functions that instantiate, enter initialization mode and step.
    state_methods : tuple of str
        fmpy's methods that get, set and free an FMU state.
    instantiate : callable
        ``instantiate(fmu, log, logging_on)``: instantiate with the instance's
        :class:`~.fmu_log.FmuLog`; returns what must be kept alive as long as the instance.
    setup_experiment : callable or None
        ``setup_experiment(fmu, start, stop)`` before the start values are set (FMI 2.0).
    enter_initialization_mode : callable
        ``enter_initialization_mode(fmu, start, stop)``; ``stop`` None: not defined.
    step_results : bool
        Its doStep has outputs (:class:`StepResults`, FMI 3.0).
    asks_to_end : callable
        ``asks_to_end(fmu, results)``: after a discarded step, whether the FMU asks to end the
        simulation (FMI 2.0: fmi2GetBooleanStatus(fmi2Terminated); FMI 3.0: terminateSimulation).
    """

    version: str
    slave: type
    storages: Mapping[str, str]
    functions: Mapping[str, str]
    counts_values: bool
    instantiate_function: str
    initialize_function: str
    do_step: str
    state_methods: tuple[str, str, str]
    instantiate: Callable
    setup_experiment: Callable | None
    enter_initialization_mode: Callable
    step_results: bool
    asks_to_end: Callable

    @property
    def name(self) -> str:
        return f"FMI {self.version}"

    def function(self, name: str) -> str:
        """The FMI function ``name`` of this version (``"DoStep"`` -> ``"fmi3DoStep"``)."""
        return f"fmi{self.version[0]}{name}"

    def get(self, storage: str) -> str:
        """The FMI function that reads values of ``storage`` (``fmi2GetReal``, ``fmi3GetInt8``...)."""
        return self.function(f"Get{self.functions[storage]}")

    def set(self, storage: str) -> str:
        """The FMI function that sets values of ``storage``."""
        return self.function(f"Set{self.functions[storage]}")

    def setter(self, storage: str) -> str:
        """fmpy's method that sets values of ``storage`` from Python values (``setReal``...)."""
        return f"set{self.functions[storage]}"

    def storage(self, variable) -> str:
        """The storage of a modelDescription variable's values."""
        return self.storages[variable.type]

    def __repr__(self) -> str:
        return f"<{self.name}>"


def _instantiate2(fmu: FMU2Slave, log, logging_on: bool):
    callbacks = log.callbacks()
    fmu.instantiate(visible=False, callbacks=callbacks, loggingOn=logging_on)
    return callbacks


def _instantiate3(fmu: FMU3Slave, log, logging_on: bool):
    """fmi3InstantiateCoSimulation without event mode or early return, the instance's log as the
    instanceEnvironment (fmpy's ``instantiate`` passes NULL, so messages could not be routed)."""
    environment, log_message = log.fmi3_logger()
    resources = os.path.join(fmu.unzipDirectory, "resources") + os.path.sep
    fmu.component = fmu.fmi3InstantiateCoSimulation(
        fmu.instanceName.encode("utf-8"), fmu.guid.encode("utf-8"), resources.encode("utf-8"),
        False, bool(logging_on), False, False, (fmi3ValueReference * 0)(), 0, c_void_p(environment), log_message,
        fmi3IntermediateUpdateCallback())
    if not fmu.component:
        raise Exception("fmi3InstantiateCoSimulation returned NULL (the FMU's log says why)")
    return log_message


def _terminated2(fmu: FMU2Slave, results) -> bool:
    return bool(fmu.getBooleanStatus(fmi2Terminated))


def _terminated3(fmu: FMU3Slave, results: StepResults) -> bool:
    return bool(results.terminate_simulation.value)


FMI2 = FmiVersion(
    version="2.0", slave=FMU2Slave,
    storages={"Real": "float64", "Integer": "int32", "Enumeration": "int32", "Boolean": "bool32", "String": "str"},
    functions={"float64": "Real", "int32": "Integer", "bool32": "Boolean", "str": "String"},
    counts_values=False,
    instantiate_function="fmi2Instantiate", initialize_function="fmi2EnterInitializationMode",
    do_step="fmi2DoStep", state_methods=("getFMUstate", "setFMUstate", "freeFMUstate"),
    instantiate=_instantiate2,
    setup_experiment=lambda fmu, start, stop: fmu.setupExperiment(None, start, stop),
    enter_initialization_mode=lambda fmu, start, stop: fmu.enterInitializationMode(),
    step_results=False, asks_to_end=_terminated2,
)

FMI3 = FmiVersion(
    version="3.0", slave=FMU3Slave,
    storages={"Float64": "float64", "Float32": "float32", "Int8": "int8", "UInt8": "uint8", "Int16": "int16",
              "UInt16": "uint16", "Int32": "int32", "UInt32": "uint32", "Int64": "int64", "UInt64": "uint64",
              "Enumeration": "int64", "Boolean": "bool", "String": "str", "Binary": "bytes"},
    functions={"float64": "Float64", "float32": "Float32", "int8": "Int8", "uint8": "UInt8", "int16": "Int16",
               "uint16": "UInt16", "int32": "Int32", "uint32": "UInt32", "int64": "Int64", "uint64": "UInt64",
               "bool": "Boolean", "str": "String", "bytes": "Binary"},
    counts_values=True,
    instantiate_function="fmi3InstantiateCoSimulation", initialize_function="fmi3EnterInitializationMode",
    do_step="fmi3DoStep", state_methods=("getFMUState", "setFMUState", "freeFMUState"),
    instantiate=_instantiate3,
    setup_experiment=None,
    enter_initialization_mode=lambda fmu, start, stop: fmu.enterInitializationMode(None, start, stop),
    step_results=True, asks_to_end=_terminated3,
)

def version_of(model_description) -> FmiVersion | None:
    """The table of a modelDescription's ``fmiVersion`` ("2.0"; "3.0" and its revisions "3.x"), or None."""
    version = model_description.fmiVersion or ""
    if version == "2.0":
        return FMI2
    return FMI3 if version.startswith("3.") else None


def unsupported(variable, fmi: FmiVersion) -> str | None:
    """Why the master cannot exchange, set or record ``variable``, or None if it can."""
    if getattr(variable, "dimensions", None):
        return "an array (it has dimensions); the master handles scalar variables only"
    if variable.type not in fmi.storages:
        what = " (clocks need event mode, which the master does not use)" if variable.type == "Clock" else ""
        return f"of type {variable.type}, which the master does not support{what}"
    return None


def _integer_range(variable, fmi: FmiVersion) -> tuple[int, int]:
    kind = variable.type
    if kind == "Enumeration":  # the range of its storage
        kind = {"int32": "Integer", "int64": "Int64"}[fmi.storage(variable)]
    return INTEGER_RANGES[kind]


def connection_problem(source, source_fmi: FmiVersion, target, target_fmi: FmiVersion) -> str | None:
    """Why an output ``source`` (a modelDescription variable of an FMU of ``source_fmi``) cannot
    drive an input ``target``, or None if it can ("" if the two types are all there is to say).

    The types must correspond: the same type; any two floating-point types (Real, Float64,
    Float32: a value is rounded to a Float32 target); integer types where every value of the
    source's type is one of the target's (Int8 -> Integer, Integer -> Int64, UInt16 -> Int32,
    not Int64 -> Integer); Boolean to Boolean, String to String, Binary to Binary; an
    Enumeration to an Enumeration whose storage holds the value of every item of the source's
    type (an FMI 3.0 Enumeration is an Int64, an FMI 2.0 one an Integer).
    """
    kind, other = source.type, target.type
    if source_fmi is target_fmi and kind == other:
        return None
    if kind in FLOAT_TYPES and other in FLOAT_TYPES:
        return None
    if kind in INTEGER_RANGES and other in INTEGER_RANGES:
        (low, high), (lowest, highest) = INTEGER_RANGES[kind], INTEGER_RANGES[other]
        if lowest <= low and high <= highest:
            return None
        return (f"not every {kind} value fits in {other} (an integer output drives only an integer input whose "
                "type holds every value of the output's)")
    if kind == other and kind in ("Boolean", "String", "Binary"):
        return None
    if kind == other == "Enumeration":
        lowest, highest = _integer_range(target, target_fmi)
        items = getattr(source.declaredType, "items", None) or []
        outside = [item for item in items if not lowest <= int(item.value) <= highest]
        if not outside:
            return None
        return (f"the item {outside[0].name}={outside[0].value} of {source.declaredType.name} does not fit in "
                f"{target_fmi.name}'s Enumeration [{lowest}, {highest}]")
    return ""  # no correspondence: the two types say it


def read_unsigned_bounds(model_description, fmu: str | os.PathLike) -> None:
    """Set the ``min`` and ``max`` of the FMI 3.0 UInt8 ... UInt64 variables of
    ``model_description`` from the modelDescription.xml of ``fmu`` (a file or a folder):
    fmpy 0.3.32 reads the bounds only of types named Float... or Int..., so it leaves theirs None."""
    unsigned = {v.name: v for v in model_description.modelVariables
                if v.type.startswith("UInt") and v.min is None and v.max is None}
    if not unsigned:
        return
    for element in model_description_xml(fmu).iterfind("ModelVariables/*"):
        variable = unsigned.get(element.get("name"))
        if variable is not None:
            variable.min, variable.max = element.get("min"), element.get("max")
