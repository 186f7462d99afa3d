"""The process of an isolated FMU: ``python -m orchestration.master.proxy_child FD``.

It serves the requests of one :class:`~.proxy.FmuProxy` on the socket FD (the protocol is in
:mod:`.proxy`): it loads the FMU with fmpy, calls the slave's methods by name, and runs the
calls the master compiled (gets, sets and doSteps straight into the FMU's functions, on buffers
made once) until the master asks it to exit or closes its end. It ignores Ctrl-C (the master,
in the same process group, handles it) and dies with the master (Linux: PR_SET_PDEATHSIG).
"""

from __future__ import annotations

import ctypes
import itertools
import pickle
import signal
import socket
import sys
from typing import Any
from ctypes import c_double, c_int, c_size_t, c_uint, c_void_p

import numpy as np
from fmpy.fmi1 import FMICallException

from .fmi import FMI2, FMI3, STORAGES, StepResults
from .fmu_log import FmuLog, shortened
from .proxy import CALL, COMPILE, EXIT, FAILED, LOAD, OK, Inbox, RAISED, REPLY, REQUEST, STEP, STEP_RESULTS, State

_VERSIONS = {FMI2.version: FMI2, FMI3.version: FMI3}
_FIRST_COMPILED = 16


class ForwardedLog(FmuLog):
    """The FMU's messages kept for the reply of the call that logged them (shortened as the master's log would)."""

    def __init__(self, instance: str):
        super().__init__(instance, 1)
        self.pending: list[tuple[int, bytes, bytes]] = []

    def record(self, status: int, category: bytes | None, message: bytes | None) -> None:
        text = shortened((message or b"").decode("utf-8", "replace"))
        self.pending.append((status, category or b"", text.encode("utf-8")))


class Server:
    """One FMU's slave and the calls compiled on it."""

    def __init__(self, channel: socket.socket):
        self.channel = channel
        self.fmu = self.fmi = self.log = None
        self.callbacks = None
        self.states: dict[int, Any] = {}
        self._numbers = itertools.count()
        self.compiled: list = []

    def serve(self) -> None:
        inbox = Inbox(self.channel)
        while True:
            header = inbox.take(REQUEST.size)
            if header is None:
                return
            operation, size = REQUEST.unpack(header)
            payload = inbox.take(size) if size else b""
            if payload is None:
                return
            if operation >= _FIRST_COMPILED:
                self._reply(*self.compiled[operation - _FIRST_COMPILED](payload))
            elif operation == EXIT:
                self._reply(OK, b"")
                return
            else:
                self._reply(*self._pickled(operation, pickle.loads(payload)))

    def _reply(self, status: int, data) -> None:
        logged = b""
        if self.log is not None and self.log.pending:
            logged = pickle.dumps(self.log.pending)
            self.log.pending = []
        self.channel.sendall(b"".join((REPLY.pack(status, len(data), len(logged)), data, logged)))

    def _pickled(self, operation: int, message) -> tuple[int, bytes]:
        try:
            if operation == LOAD:
                result = self._load(*message)
            elif operation == COMPILE:
                result = self._compile(*message)
            elif operation == CALL:
                result = self._call(*message)
            else:
                raise ValueError(f"unknown operation {operation}")
            return OK, pickle.dumps(result)
        except FMICallException as exc:
            return RAISED, pickle.dumps((exc.function, exc.status))
        except Exception as exc:
            return FAILED, pickle.dumps(str(exc))

    def _load(self, version: str, guid: str, folder: str, model_identifier: str, instance_name: str) -> None:
        self.fmi = _VERSIONS[version]
        self.log = ForwardedLog(instance_name)
        self.fmu = self.fmi.slave(guid=guid, unzipDirectory=folder, modelIdentifier=model_identifier,
                                  instanceName=instance_name)

    def _call(self, name: str, args: tuple):
        if name == "instantiate":
            self.callbacks = self.fmi.instantiate(self.fmu, self.log, *args)
            return None
        held = [a.number for a in args if isinstance(a, State)]
        result = getattr(self.fmu, name)(*(self.states[a.number] if isinstance(a, State) else a for a in args))
        if name in (self.fmi.state_methods[0], "deSerializeFMUstate", "deserializeFMUState"):
            number = next(self._numbers)
            self.states[number] = result
            return State(number)
        if name == self.fmi.state_methods[2]:
            for number in held:
                del self.states[number]
        return result

    # ------------------------------------------------------------------ compiled calls
    def _compile(self, kind: str, function: str, storage: str | None, vrs: list[int]) -> int:
        dll = self.fmu.dll
        raw = dll._FuncPtr((function, dll))
        raw.restype = c_int
        component = c_void_p(self.fmu.component)
        if kind == "step":
            call = self._step(raw, component)
        elif STORAGES[storage].dtype is object:
            call = self._objects(kind, storage, vrs)
        else:
            call = self._values(kind, raw, component, storage, vrs)
        self.compiled.append(call)
        return _FIRST_COMPILED + len(self.compiled) - 1

    def _values(self, kind: str, raw, component, storage: str, vrs: list[int]):
        n = c_size_t(len(vrs))
        c_vrs = (c_uint * len(vrs))(*vrs)
        buffer = np.zeros(len(vrs), dtype=STORAGES[storage].dtype)
        pointer = buffer.ctypes.data_as(ctypes.POINTER(STORAGES[storage].ctype))
        raw_bytes = memoryview(buffer).cast("B")
        count = (n,) if self.fmi.counts_values else ()
        if kind == "get":
            return lambda payload: (raw(component, c_vrs, n, pointer, *count), raw_bytes)

        def set_(payload):
            raw_bytes[:] = payload
            return raw(component, c_vrs, n, pointer, *count), b""
        return set_

    def _objects(self, kind: str, storage: str, vrs: list[int]):
        """fmpy's getString / setString / getBinary / setBinary, the values pickled."""
        name = self.fmi.functions[storage]
        getter, setter = getattr(self.fmu, f"get{name}"), getattr(self.fmu, f"set{name}")

        def call(payload):
            try:
                if kind == "get":
                    return OK, pickle.dumps(list(getter(vrs)))
                setter(vrs, pickle.loads(payload))
                return OK, b""
            except FMICallException as exc:
                return exc.status, b""
        return call

    def _step(self, raw, component):
        boolean = STORAGES[self.fmi.storages["Boolean"]].ctype
        flags = boolean(False), boolean(True)
        point, size = c_double(), c_double()
        if not self.fmi.step_results:
            def do_step(payload):
                point.value, size.value, no_set_prior = STEP.unpack(payload)
                return raw(component, point, size, flags[no_set_prior]), b""
            return do_step
        results = StepResults()
        outputs = results.references()

        def do_step3(payload):
            point.value, size.value, no_set_prior = STEP.unpack(payload)
            status = raw(component, point, size, flags[no_set_prior], *outputs)
            return status, STEP_RESULTS.pack(results.event_handling_needed.value, results.terminate_simulation.value,
                                             results.early_return.value, results.last_successful_time.value)
        return do_step3


def _die_with_parent() -> None:
    try:
        libc = ctypes.CDLL(None)
        libc.prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):   # not Linux: the closed socket ends the child instead
        pass


def main(argv: list[str]) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent()
    channel = socket.socket(fileno=int(argv[1]))
    Server(channel).serve()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
