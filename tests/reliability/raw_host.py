"""A careless FMI 2.0 host: raw calls through ctypes, as any C importer can make them.

    python raw_host.py FMU_FOLDER CASE

runs the call sequence ``CASE`` (a function below) on the extracted FMU in FMU_FOLDER and prints
one JSON object: what the case observed (statuses, whether fmi2Instantiate returned NULL,
values) and ``log``, the messages the FMU logged as ``[status, text]``. A crash shows as the
process's exit status, so the tests run every case in a process of its own. The cases use the
FMU's first Real input and output, fixed Real parameter, Integer and Boolean variable.
"""
from __future__ import annotations

import ctypes
import json
import os
import sys
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from urllib.parse import quote

import fmpy
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy

CO_SIMULATION, MODEL_EXCHANGE = 1, 0

_PROTOTYPES = {
    "fmi2Instantiate": (c_void_p, [c_char_p, c_int, c_char_p, c_char_p, c_void_p, c_int, c_int]),
    "fmi2FreeInstance": (None, [c_void_p]),
    "fmi2SetupExperiment": (c_int, [c_void_p, c_int, c_double, c_double, c_int, c_double]),
    "fmi2EnterInitializationMode": (c_int, [c_void_p]),
    "fmi2ExitInitializationMode": (c_int, [c_void_p]),
    "fmi2Terminate": (c_int, [c_void_p]),
    "fmi2Reset": (c_int, [c_void_p]),
    "fmi2GetReal": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]),
    "fmi2SetReal": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]),
    "fmi2GetInteger": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int)]),
    "fmi2SetInteger": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int)]),
    "fmi2GetBoolean": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int)]),
    "fmi2SetBoolean": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int)]),
    "fmi2DoStep": (c_int, [c_void_p, c_double, c_double, c_int]),
    "fmi2GetFMUstate": (c_int, [c_void_p, c_void_p]),
    "fmi2SetFMUstate": (c_int, [c_void_p, c_void_p]),
    "fmi2FreeFMUstate": (c_int, [c_void_p, c_void_p]),
    "fmi2SerializedFMUstateSize": (c_int, [c_void_p, c_void_p, POINTER(c_size_t)]),
    "fmi2SerializeFMUstate": (c_int, [c_void_p, c_void_p, c_char_p, c_size_t]),
    "fmi2DeSerializeFMUstate": (c_int, [c_void_p, c_char_p, c_size_t, c_void_p]),
}


class Host:
    """The FMU's binary loaded with ctypes, and a logger that keeps every message."""

    def __init__(self, folder: str):
        self.folder = os.path.abspath(folder)
        md = fmpy.read_model_description(self.folder)
        self.guid = md.guid
        self.vr = {v.name: v.valueReference for v in md.modelVariables}

        def first(type_, *causalities, variability=None):
            return next(v.name for v in md.modelVariables if v.type == type_ and v.causality in causalities
                        and variability in (None, v.variability))

        self.input, self.output = first("Real", "input"), first("Real", "output")
        self.parameter = first("Real", "parameter", variability="fixed")
        self.integer, self.boolean = first("Integer", "parameter", "input"), first("Boolean", "input")
        self.log: list[list] = []
        library = os.path.join(self.folder, "binaries", "linux64", md.coSimulation.modelIdentifier + ".so")
        self.lib = ctypes.CDLL(library)
        for name, (restype, argtypes) in _PROTOTYPES.items():
            function = getattr(self.lib, name)
            function.restype, function.argtypes = restype, argtypes
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.fmi2.calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.fmi2.free)
        addLoggerProxy(byref(self.callbacks))

    def _log(self, environment, instance, status, category, message):
        self.log.append([status, message.decode(errors="replace")])

    def uri(self, folder: str | None = None) -> str:
        return "file://" + quote(folder or os.path.join(self.folder, "resources"))

    def instantiate(self, location: str | None = "default", *, name: bytes | None = b"raw",
                    kind: int = CO_SIMULATION, guid: str | None = "default", callbacks: bool = True):
        location = self.uri() if location == "default" else location
        guid = self.guid if guid == "default" else guid
        return self.lib.fmi2Instantiate(name, kind, None if guid is None else guid.encode(),
                                        None if location is None else location.encode(),
                                        byref(self.callbacks) if callbacks else None, 0, 1)

    def started(self):
        """An instance in Step Mode at t = 0."""
        c = self.instantiate()
        assert c, self.log
        assert self.lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == 0, self.log
        assert self.lib.fmi2EnterInitializationMode(c) == 0, self.log
        assert self.lib.fmi2ExitInitializationMode(c) == 0, self.log
        return c

    def set_real(self, c, name: str, value: float) -> int:
        return self.lib.fmi2SetReal(c, (c_uint * 1)(self.vr[name]), 1, (c_double * 1)(value))

    def get_real(self, c, name: str) -> tuple[int, float]:
        value = (c_double * 1)()
        status = self.lib.fmi2GetReal(c, (c_uint * 1)(self.vr[name]), 1, value)
        return status, value[0]

    def set_int(self, setter: str, c, name: str, value: int) -> int:
        return getattr(self.lib, setter)(c, (c_uint * 1)(self.vr[name]), 1, (c_int * 1)(value))

    def step(self, c, t: float, h: float) -> int:
        return self.lib.fmi2DoStep(c, t, h, 1)

    def get_state(self, c, state: c_void_p | None = None) -> tuple[int, c_void_p]:
        state = state if state is not None else c_void_p()
        return self.lib.fmi2GetFMUstate(c, byref(state)), state


# ---------------------------------------------------------------- fmi2Instantiate

def _instantiated(host: Host, **kwargs) -> dict:
    c = host.instantiate(**kwargs)
    if c:
        host.lib.fmi2FreeInstance(c)
    return {"instance": bool(c)}


def uri_triple_slash(host):
    return _instantiated(host, location="file://" + quote(host.folder + "/resources"))


def uri_single_slash(host):
    return _instantiated(host, location="file:" + quote(host.folder + "/resources"))


def uri_localhost(host):
    return _instantiated(host, location="file://localhost" + quote(host.folder + "/resources"))


def uri_upper_case_scheme_and_host(host):
    return _instantiated(host, location="FILE://LocalHost" + quote(host.folder + "/resources"))


def uri_trailing_slash(host):
    return _instantiated(host, location=host.uri() + "/")


def uri_every_octet_encoded(host):
    segments = (host.folder + "/resources").split("/")
    return _instantiated(host, location="file://" + "/".join("".join(f"%{b:02X}" for b in segment.encode())
                                                             for segment in segments))


def uri_remote_host(host):
    return _instantiated(host, location="file://example.org" + quote(host.folder + "/resources"))


def uri_plain_path(host):
    return _instantiated(host, location=host.folder + "/resources")


def uri_http(host):
    return _instantiated(host, location="http://localhost" + quote(host.folder + "/resources"))


def uri_relative(host):
    return _instantiated(host, location="file:resources")


def uri_null(host):
    return _instantiated(host, location=None)


def uri_empty(host):
    return _instantiated(host, location="")


def uri_bad_percent(host):
    return _instantiated(host, location=host.uri() + "%zz")


def uri_encoded_nul(host):
    return _instantiated(host, location=host.uri() + "%00")


def uri_query(host):
    return _instantiated(host, location=host.uri() + "?x=1")


def uri_missing_folder(host):
    return _instantiated(host, location=host.uri(host.folder + "/no-such-folder"))


def uri_a_file(host):
    return _instantiated(host, location=host.uri(host.folder + "/modelDescription.xml"))


def uri_not_the_resources(host):
    return _instantiated(host, location=host.uri(host.folder))


def wrong_guid(host):
    return _instantiated(host, guid="{00000000-0000-0000-0000-000000000000}")


def null_guid(host):
    return _instantiated(host, guid=None)


def model_exchange(host):
    return _instantiated(host, kind=MODEL_EXCHANGE)


def null_instance_name(host):
    return _instantiated(host, name=None)


def null_callbacks(host):
    return _instantiated(host, callbacks=False)


def two_instances(host):
    a, b = host.started(), host.started()
    statuses = [host.step(a, 0.0, 0.1), host.step(b, 0.0, 0.1)]
    host.lib.fmi2FreeInstance(a)
    statuses.append(host.step(b, 0.1, 0.1))
    host.lib.fmi2FreeInstance(b)
    return {"statuses": statuses}


# ---------------------------------------------------------------- FMU states

def set_state_null(host):
    c = host.started()
    statuses = [host.lib.fmi2SetFMUstate(c, None), host.step(c, 0.0, 0.1)]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


def set_state_freed(host):
    c = host.started()
    status, state = host.get_state(c)
    freed = c_void_p(state.value)
    statuses = [status, host.lib.fmi2FreeFMUstate(c, byref(state)), host.lib.fmi2SetFMUstate(c, freed),
                host.step(c, 0.0, 0.1)]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses, "nulled": state.value is None}


def set_state_foreign_pointer(host):
    c = host.started()
    junk = ctypes.create_string_buffer(64)   # readable memory that is no state
    statuses = [host.lib.fmi2SetFMUstate(c, ctypes.addressof(junk)), host.step(c, 0.0, 0.1)]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


def free_state_twice(host):
    c = host.started()
    status, state = host.get_state(c)
    copy = c_void_p(state.value)
    statuses = [status, host.lib.fmi2FreeFMUstate(c, byref(state)), host.lib.fmi2FreeFMUstate(c, byref(copy))]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


def free_state_null(host):
    c = host.started()
    state = c_void_p()
    statuses = [host.lib.fmi2FreeFMUstate(c, byref(state)), host.lib.fmi2FreeFMUstate(c, None)]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


def get_state_null_pointer(host):
    c = host.started()
    statuses = [host.lib.fmi2GetFMUstate(c, None)]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


def get_state_in_place(host):
    """FMI 2.0: a state passed to fmi2GetFMUstate is overwritten with the current one."""
    c = host.started()
    s1, state = host.get_state(c)
    address = state.value
    s2 = host.step(c, 0.0, 0.1)
    s3, _ = host.get_state(c, state)          # overwrite: now the state at t = 0.1
    s4 = host.step(c, 0.1, 0.1)
    s5 = host.lib.fmi2SetFMUstate(c, state)
    _, x_restored = host.get_real(c, host.output)
    s6 = host.step(c, 0.1, 0.1)                # the FMU is at t = 0.1 again
    host.lib.fmi2FreeFMUstate(c, byref(state))
    host.lib.fmi2FreeInstance(c)
    return {"statuses": [s1, s2, s3, s4, s5, s6], "same_handle": state.value in (None, address)}


def serialize_unsupported(host):
    """The adapter FMUs declare canSerializeFMUstate="false": every serialization call is refused."""
    c = host.started()
    status, state = host.get_state(c)
    size, data, restored = c_size_t(), ctypes.create_string_buffer(16), c_void_p()
    statuses = [status, host.lib.fmi2SerializedFMUstateSize(c, state, byref(size)),
                host.lib.fmi2SerializeFMUstate(c, state, data, 16),
                host.lib.fmi2DeSerializeFMUstate(c, data, 16, byref(restored)), host.step(c, 0.0, 0.1)]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


def serialized_size_of_freed_state(host):
    c = host.started()
    status, state = host.get_state(c)
    freed = c_void_p(state.value)
    host.lib.fmi2FreeFMUstate(c, byref(state))
    size = c_size_t()
    statuses = [status, host.lib.fmi2SerializedFMUstateSize(c, freed, byref(size))]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


def states_left_at_free_instance(host):
    c = host.started()
    statuses = [host.get_state(c)[0] for _ in range(3)]
    host.lib.fmi2FreeInstance(c)              # frees the three states too
    c = host.started()                        # and the library still works
    statuses.append(host.step(c, 0.0, 0.1))
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


# ---------------------------------------------------------------- instance life cycle

def double_free_instance(host):
    c = host.started()
    host.lib.fmi2FreeInstance(c)
    host.lib.fmi2FreeInstance(c)
    return {"survived": True}


def get_real_after_free(host):
    c = host.started()
    host.lib.fmi2FreeInstance(c)
    return {"statuses": [host.get_real(c, host.output)[0]]}


def do_step_after_free(host):
    c = host.started()
    host.lib.fmi2FreeInstance(c)
    return {"statuses": [host.step(c, 0.0, 0.1)]}


def get_state_after_free(host):
    c = host.started()
    host.lib.fmi2FreeInstance(c)
    return {"statuses": [host.get_state(c)[0]]}


def call_with_null_instance(host):
    return {"statuses": [host.get_real(None, host.output)[0], host.step(None, 0.0, 0.1),
                         host.lib.fmi2Terminate(None)]}


def set_real_after_terminate(host):
    c = host.started()
    statuses = [host.lib.fmi2Terminate(c), host.set_real(c, host.input, 3.0)]
    status, value = host.get_real(c, host.input)
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses + [status], "input": value}


def set_integer_after_terminate(host):
    c = host.started()
    statuses = [host.lib.fmi2Terminate(c), host.set_int("fmi2SetInteger", c, host.integer, 3)]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


def set_boolean_after_terminate(host):
    c = host.started()
    statuses = [host.lib.fmi2Terminate(c), host.set_int("fmi2SetBoolean", c, host.boolean, 1)]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


def step_after_terminate(host):
    c = host.started()
    statuses = [host.lib.fmi2Terminate(c), host.step(c, 0.0, 0.1)]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


def reset_after_terminate_then_set(host):
    c = host.started()
    statuses = [host.lib.fmi2Terminate(c), host.lib.fmi2Reset(c), host.set_real(c, host.input, 3.0)]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


# ---------------------------------------------------------------- bad values (handled before)

def set_real_nan_input(host):
    c = host.started()
    statuses = [host.set_real(c, host.input, float("nan")), host.step(c, 0.0, 0.1)]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


def set_fixed_parameter_after_initialization(host):
    c = host.started()
    statuses = [host.set_real(c, host.parameter, 3.0)]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


def step_at_the_wrong_time(host):
    c = host.started()
    statuses = [host.step(c, 0.5, 0.1)]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


def step_negative(host):
    c = host.started()
    statuses = [host.step(c, 0.0, -0.1)]
    host.lib.fmi2FreeInstance(c)
    return {"statuses": statuses}


def main(argv: list[str]) -> int:
    folder, case = argv
    host = Host(folder)
    observed = globals()[case](host)
    print(json.dumps({**observed, "log": host.log}))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
