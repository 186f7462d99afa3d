"""The differential host: the same call sequences on two FMUs of one adapter, every answer recorded.

    python differential.py FMU_FOLDER FMI [SCRIPT ...]

loads the extracted FMU in FMU_FOLDER (FMI 2 or 3) with ctypes, runs each script of
:data:`SCRIPTS` (or those named) on it and prints one JSON object: script -> its records, one
per call, with the call, its status, what it returned (Real values as exact hex strings, FMU
states by the order they were taken) and the messages it logged ([status, category, text], the
FMI 2.0 ones formatted as a host's printf formats them). test_differential.py runs it on the
pythonfmu FMU and on the standalone FMU of the same adapter and compares the two.

A script calls the FMU only through :class:`Driver`, whose methods are the same in both FMI
versions; it names variables by their role (:meth:`Driver.role`), so the generic scripts run on
any adapter's FMU, and the lag's own (``lag_...``) where its variables are.
"""
from __future__ import annotations

import ctypes
import json
import os
import sys
from ctypes import POINTER, byref, c_bool, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p

import fmpy
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import fmi3IntermediateUpdateCallback, fmi3LogMessageCallback
from fmpy.logging import addLoggerProxy

__all__ = ["Driver", "run"]

_C_TYPES = {"Real": c_double, "Float64": c_double, "Integer": c_int, "Int32": ctypes.c_int32,
            "Boolean2": c_int, "Boolean3": c_bool, "Int64": ctypes.c_int64, "UInt64": ctypes.c_uint64,
            "String": c_char_p}
_TYPE3 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def _value(x):
    return x.hex() if isinstance(x, float) else x.decode() if isinstance(x, bytes) else x


class Driver:
    """One FMU's binary, its calls recorded (see the module docstring)."""

    def __init__(self, folder: str, fmi: int):
        self.fmi, self.folder = fmi, os.path.abspath(folder)
        md = fmpy.read_model_description(self.folder)
        self.token = md.guid
        self.variables = {v.name: v for v in md.modelVariables}
        self.feedthrough = {unknown.variable.name for unknown in md.outputs if unknown.dependencies}
        platform = "linux64" if fmi == 2 else "x86_64-linux"
        self.lib = ctypes.CDLL(os.path.join(self.folder, "binaries", platform, md.coSimulation.modelIdentifier + ".so"))
        self.records: list[dict] = []
        self._log: list[list] = []
        self._states: dict[int, int] = {}
        if fmi == 2:
            self.callbacks = fmi2CallbackFunctions()
            self.callbacks.logger = fmi2CallbackLoggerTYPE(
                lambda env, name, status, category, text: self._log.append(
                    [status, (category or b"").decode(), text.decode()]))
            self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.fmi2.calloc)
            self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.fmi2.free)
            addLoggerProxy(byref(self.callbacks))   # formats the printf-style message, as a host does
        else:
            self.logger = fmi3LogMessageCallback(
                lambda env, status, category, text: self._log.append(
                    [status, (category or b"").decode(), text.decode()]))

    # ------------------------------------------------------------------ names

    def f(self, name: str):
        """The FMI function ``name`` without its prefix, in this version's spelling."""
        if self.fmi == 3:
            name = name.replace("FMUstate", "FMUState").replace("DeSerialize", "Deserialize")
        return getattr(self.lib, f"fmi{self.fmi}{name}")

    def role(self, role: str) -> str | None:
        """The first variable of a role: "input" (a Real input without bounds), "bounded_input",
        "boolean_input", "output" (a Real output with feedthrough, else any), "state" (a Real output
        without), "boolean_output", "fixed" (a fixed Real parameter), "tunable", "integer" (an
        Integer parameter), "bounded_integer"; None if the FMU has none."""
        def first(predicate):
            return next((v.name for v in self.variables.values() if predicate(v)), None)
        real = ("Real", "Float64")
        def output(v):
            return v.type in real and v.causality == "output"

        return {
            "input": lambda: first(lambda v: v.type in real and v.causality == "input" and v.min is None
                                   and v.max is None),
            "bounded_input": lambda: first(lambda v: v.type in real and v.causality == "input" and v.min is not None),
            "boolean_input": lambda: first(lambda v: v.type == "Boolean" and v.causality == "input"),
            "output": lambda: first(lambda v: output(v) and v.name in self.feedthrough) or first(output),
            "state": lambda: first(lambda v: output(v) and v.name not in self.feedthrough),
            "boolean_output": lambda: first(lambda v: v.type == "Boolean" and v.causality == "output"),
            "fixed": lambda: first(lambda v: v.type in real and v.causality == "parameter"
                                   and v.variability == "fixed"),
            "tunable": lambda: first(lambda v: v.causality == "parameter" and v.variability == "tunable"),
            "integer": lambda: first(lambda v: v.type in ("Integer", "Int32") and v.causality == "parameter"),
            "bounded_integer": lambda: first(lambda v: v.type in ("Integer", "Int32") and v.max is not None),
        }[role]()

    def vr(self, name) -> int:
        return name if isinstance(name, int) else self.variables[name].valueReference

    def kind(self, name) -> str:
        """The FMI 2.0 type name of a variable ("Real", "Integer", "Boolean")."""
        return {"Float64": "Real", "Int32": "Integer"}.get(self.variables[name].type, self.variables[name].type)

    # ------------------------------------------------------------------ recording

    def record(self, call: str, status, **observed):
        """Keep a call's record; the FMU's own token reads <token> (each build has its own)."""
        log = [[status_, category, text.replace(self.token, "<token>")] for status_, category, text in self._log]
        self.records.append({"call": call, "status": status, **observed, "log": log})
        self._log = []
        return status

    def state_id(self, handle) -> int | None:
        if not handle:
            return None
        return self._states.setdefault(handle, len(self._states))

    # ------------------------------------------------------------------ life cycle

    def instantiate(self, name: str = "instance", logging: bool = True, token: str | None = "default"):
        token = self.token if token == "default" else token
        encoded = None if token is None else token.encode()
        resources = os.path.join(self.folder, "resources")
        if self.fmi == 2:
            self.lib.fmi2Instantiate.restype = c_void_p
            c = self.lib.fmi2Instantiate(name.encode(), 1, encoded, ("file://" + resources).encode(),
                                         byref(self.callbacks), 0, int(logging))
        else:
            self.lib.fmi3InstantiateCoSimulation.restype = c_void_p
            self.lib.fmi3InstantiateCoSimulation.argtypes = [
                c_char_p, c_char_p, c_char_p, c_bool, c_bool, c_bool, c_bool, POINTER(c_uint), c_size_t, c_void_p,
                fmi3LogMessageCallback, fmi3IntermediateUpdateCallback]
            c = self.lib.fmi3InstantiateCoSimulation(name.encode(), encoded, (resources + os.sep).encode(), False,
                                                     logging, False, False, None, 0, None, self.logger,
                                                     fmi3IntermediateUpdateCallback())
        self.record("instantiate", "instance" if c else "NULL")
        return c

    def simple(self, c, name: str) -> int:
        """A function of the instance alone (ExitInitializationMode, Terminate, Reset...)."""
        return self.record(name, self.f(name)(c_void_p(c)))

    def free(self, c) -> None:
        self.f("FreeInstance")(c_void_p(c))
        self.record("FreeInstance", None)

    def enter(self, c, start: float = 0.0) -> int:
        """Initialization Mode from ``start`` (FMI 2.0: setupExperiment first)."""
        if self.fmi == 2:
            self.record("SetupExperiment", self.lib.fmi2SetupExperiment(
                c_void_p(c), 0, c_double(0.0), c_double(start), 0, c_double(0.0)))
            return self.record("EnterInitializationMode", self.lib.fmi2EnterInitializationMode(c_void_p(c)))
        return self.record("EnterInitializationMode", self.lib.fmi3EnterInitializationMode(
            c_void_p(c), False, c_double(0.0), c_double(start), False, c_double(0.0)))

    def setup_experiment(self, c, start: float) -> int:
        """FMI 2.0's setupExperiment alone (FMI 3.0: none; recorded as such)."""
        if self.fmi == 3:
            return self.record("SetupExperiment", "none in FMI 3.0")
        return self.record("SetupExperiment", self.lib.fmi2SetupExperiment(
            c_void_p(c), 0, c_double(0.0), c_double(start), 0, c_double(0.0)))

    def started(self, name: str = "instance", start: float = 0.0, logging: bool = True, parameters=()):
        """An instance in Step Mode at ``start``, the ``parameters`` ((name, value) pairs) set in
        Initialization Mode."""
        c = self.instantiate(name, logging)
        self.enter(c, start)
        for variable, value in parameters:
            self.set(c, [variable], [value])
        self.simple(c, "ExitInitializationMode")
        return c

    def debug(self, c, on: bool, categories) -> int:
        names = (c_char_p * max(1, len(categories)))(*[n.encode() for n in categories])
        return self.record("SetDebugLogging", self.f("SetDebugLogging")(
            c_void_p(c), int(on) if self.fmi == 2 else c_bool(on), c_size_t(len(categories)), names))

    # ------------------------------------------------------------------ values

    def _arrays(self, names, kind):
        vrs = [self.vr(n) for n in names]
        return (c_uint * max(1, len(vrs)))(*vrs), len(vrs)

    def get(self, c, names, kind: str | None = None, n_values: int | None = None) -> tuple[int, list]:
        """The values of ``names`` (names or value references) as one call of ``kind``'s getter."""
        kind = kind or self.kind(names[0])
        vrs, n = self._arrays(names, kind)
        c_type = _C_TYPES[kind + str(self.fmi) if kind == "Boolean" else kind]
        count = n if n_values is None else n_values
        values = (c_type * max(1, n))()
        if self.fmi == 2:
            status = getattr(self.lib, f"fmi2Get{kind}")(c_void_p(c), vrs, c_size_t(n), values)
        else:
            status = getattr(self.lib, f"fmi3Get{_TYPE3.get(kind, kind)}")(c_void_p(c), vrs, c_size_t(n), values,
                                                                          c_size_t(count))
        got = [_value(values[i]) for i in range(n)]
        if kind == "Boolean":
            got = [bool(x) for x in got]
        self.record(f"get{kind}", status, names=[str(x) for x in names], values=got)
        return status, got

    def set(self, c, names, values, kind: str | None = None) -> int:
        kind = kind or self.kind(names[0])
        vrs, n = self._arrays(names, kind)
        c_type = _C_TYPES[kind + str(self.fmi) if kind == "Boolean" else kind]
        array = (c_type * max(1, len(values)))(*values)
        if self.fmi == 2:
            status = getattr(self.lib, f"fmi2Set{kind}")(c_void_p(c), vrs, c_size_t(n), array)
        else:
            status = getattr(self.lib, f"fmi3Set{_TYPE3.get(kind, kind)}")(c_void_p(c), vrs, c_size_t(n), array,
                                                                          c_size_t(len(values)))
        return self.record(f"set{kind}", status, names=[str(x) for x in names],
                           values=[_value(float(v)) if kind == "Real" else _value(v) for v in values])

    # ------------------------------------------------------------------ steps and states

    def step(self, c, t: float, h: float) -> int:
        if self.fmi == 2:
            return self.record("DoStep", self.lib.fmi2DoStep(c_void_p(c), c_double(t), c_double(h), 1),
                               at=[_value(float(t)), _value(float(h))])
        flags, last = [c_bool(True) for _ in range(3)], c_double(-7.0)
        status = self.lib.fmi3DoStep(c_void_p(c), c_double(t), c_double(h), True, *map(byref, flags), byref(last))
        return self.record("DoStep", status, at=[_value(float(t)), _value(float(h))],
                           flags=[f.value for f in flags], last=_value(last.value))

    def get_state(self, c, state=None) -> tuple[int, int | None]:
        handle = c_void_p(state)
        status = self.f("GetFMUstate")(c_void_p(c), byref(handle))
        self.record("GetFMUstate", status, state=self.state_id(handle.value))
        return status, handle.value

    def set_state(self, c, state) -> int:
        return self.record("SetFMUstate", self.f("SetFMUstate")(c_void_p(c), c_void_p(state)),
                           state=self.state_id(state))

    def free_state(self, c, state) -> int:
        handle = c_void_p(state)
        status = self.f("FreeFMUstate")(c_void_p(c), byref(handle))
        return self.record("FreeFMUstate", status, nulled=handle.value is None)

    def serialize(self, c, state, size: int | None = None) -> tuple[int, bytes]:
        """The bytes of ``state`` (fmiXSerializedFMUstateSize, then a buffer of ``size`` or that many)."""
        needed = c_size_t()
        status = self.f("SerializedFMUstateSize")(c_void_p(c), c_void_p(state), byref(needed))
        buffer = ctypes.create_string_buffer(max(1, needed.value if size is None else size))
        if status == 0:
            status = self.f("SerializeFMUstate")(c_void_p(c), c_void_p(state), buffer,
                                                 c_size_t(needed.value if size is None else size))
        self.record("SerializeFMUstate", status, size=needed.value)
        return status, buffer.raw[:needed.value]

    def deserialize(self, c, data: bytes, state=None) -> tuple[int, int | None]:
        handle = c_void_p(state)
        status = self.f("DeSerializeFMUstate")(c_void_p(c), data, c_size_t(len(data)), byref(handle))
        self.record("DeSerializeFMUstate", status, state=self.state_id(handle.value))
        return status, handle.value

    def status_of(self, c, kind: str, status_kind: int):
        """FMI 2.0's fmi2GetXStatus (kind "Real", "Boolean"...)."""
        c_type = {"": c_int, "Real": c_double, "Integer": c_int, "Boolean": c_int, "String": c_char_p}[kind]
        value = c_type()
        status = getattr(self.lib, f"fmi2Get{kind}Status")(c_void_p(c), c_int(status_kind), byref(value))
        shown = _value(value.value) if kind in ("Real", "Boolean") and status == 0 else None
        return self.record(f"Get{kind}Status", status, value=shown)


def run(folder: str, fmi: int, names=None) -> dict:
    """{script: its records} of the scripts ``names`` (default: all) on the FMU in ``folder``."""
    from differential_scripts import SCRIPTS

    out = {}
    for name, script in SCRIPTS.items():
        if names and name not in names:
            continue
        driver = Driver(folder, fmi)
        if script(driver) is not False:      # a script returns False where the FMU lacks its variables
            out[name] = driver.records
    return out


if __name__ == "__main__":
    print(json.dumps(run(sys.argv[1], int(sys.argv[2]), sys.argv[3:])))
