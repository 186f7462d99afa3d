"""FMUs out of process: an instance's FMU loaded with fmpy in a process of its own (a proxy FMU).

As libcosim's proxy-fmu and ecos' proxyfmu do, an isolated instance's FMU runs in a child
process (:mod:`.proxy_child`, started with this Python), and :class:`FmuProxy` stands in the
master for the fmpy slave (``FMU2Slave``, ``FMU3Slave``) it would otherwise hold: the
life-cycle calls (``setupExperiment``, ``terminate``, fmpy's setters, the FMU state methods...)
are forwarded by name, their arguments and results pickled; the compiled calls of every step
(:func:`~.exchange.compile_transfers`, :func:`~.exchange.compile_do_steps`) are registered in the
child once and then cost one round trip each on a Unix socket pair, with a compact binary
encoding: an 8-byte request header and the values' bytes, a 12-byte reply header (the FMI
status, the sizes of the values and of the FMU's log messages) and the values' bytes, received
straight into the master's value arrays. The FMU's log messages come back with the reply of the
call that logged them and go to the instance's :class:`~.fmu_log.FmuLog`.

What the FMU does to its process does not reach the master's: a segfault, an abort, an exit or a
stack overflow ends the child, and the call in progress raises :class:`ProcessFault` (an
``FMICallException`` of status fatal, with the signal or the exit status in its ``detail``); so
does a doStep that has not returned after ``step_timeout`` seconds, the child then killed. A
call interrupted in the master (Ctrl-C, SIGTERM) leaves the channel mid-exchange: the proxy is
then :attr:`~FmuProxy.broken` and is only killed.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from fmpy.fmi1 import FMICallException

from .fmi import FATAL, STORAGES, FmiVersion

__all__ = ["FmuProxy", "ProcessFault", "State", "REQUEST", "REPLY", "STEP", "STEP_RESULTS", "LOAD", "CALL", "COMPILE",
           "EXIT", "OK", "RAISED", "FAILED"]

#: A request: operation, payload bytes; a reply: status, values bytes, log bytes.
REQUEST, REPLY = struct.Struct("<II"), struct.Struct("<iII")
#: A doStep's payload (t, h, noSetFMUStatePriorToCurrentPoint) and its reply (fmi3DoStep's outputs).
STEP, STEP_RESULTS = struct.Struct("<ddi"), struct.Struct("<???d")
#: The operations; a compiled call's is its number from :data:`COMPILE`'s reply (>= 16).
LOAD, CALL, COMPILE, EXIT = range(4)
#: The statuses of a reply to LOAD, CALL and COMPILE: a result, an FMICallException, another exception.
OK, RAISED, FAILED = 0, -1, -2

_WARNING = 1
_REAPING = 5.0   # seconds a child whose socket closed has to end before it is killed


class ProcessFault(FMICallException):
    """The FMU's process ended (or was killed) in an FMI call: status fatal, and ``detail`` says how."""

    def __init__(self, function: str, detail: str):
        super().__init__(function=function, status=FATAL)
        self.detail = detail

    def __str__(self) -> str:
        return f"{self.function} failed: {self.detail}"


class State:
    """An FMU state held in the child (fmi2GetFMUstate's, fmi3GetFMUState's), by its number there."""

    __slots__ = ("number",)

    def __init__(self, number: int):
        self.number = number


def _how_it_ended(returncode: int) -> str:
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        return f"the FMU's process killed by {name} ({-returncode})"
    return f"the FMU's process exiting with status {returncode}"


def _child_environment() -> dict[str, str]:
    """This environment, with the folder of the ``orchestration`` package first on PYTHONPATH."""
    here = str(Path(__file__).resolve().parents[2])
    environment = dict(os.environ)
    environment["PYTHONPATH"] = os.pathsep.join(p for p in (here, environment.get("PYTHONPATH")) if p)
    return environment


class FmuProxy:
    """The fmpy slave of one FMU instance, in a child process (see the module docstring).

    Parameters
    ----------
    fmi : FmiVersion
    guid, unzip_directory, model_identifier, instance_name : str
        What fmpy's slave is made of.
    log : FmuLog
        Where the FMU's messages go.
    step_timeout : float, optional
        Seconds a doStep may take before the child is killed (default: no limit).
    """

    def __init__(self, fmi: FmiVersion, guid: str, unzip_directory: str, model_identifier: str,
                 instance_name: str, log, step_timeout: float | None = None):
        self.fmi = fmi
        self.instanceName = instance_name
        self.unzipDirectory = unzip_directory
        self.log = log
        self.step_timeout = step_timeout
        #: An exchange was interrupted midway: the channel is out of step, the child only killed.
        self.broken = False
        self.returncode: int | None = None
        ours, theirs = socket.socketpair()
        try:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "orchestration.master.proxy_child", str(theirs.fileno())],
                pass_fds=(theirs.fileno(),), stdin=subprocess.DEVNULL, env=_child_environment())
        finally:
            theirs.close()
        self._socket = ours
        self._poll = select.poll()
        self._poll.register(ours, select.POLLIN)
        self._header = bytearray(REPLY.size)
        self._header_view = memoryview(self._header)
        try:
            self._request(LOAD, (fmi.version, guid, unzip_directory, model_identifier, instance_name),
                          "loading the FMU")
        except BaseException:
            self.kill()
            raise

    # ------------------------------------------------------------------ the fmpy slave's methods
    def __getattr__(self, name: str) -> Callable:
        if name.startswith("_"):
            raise AttributeError(name)
        return lambda *args: self._request(CALL, (name, args), self.fmi.function(name[0].upper() + name[1:]))

    def instantiate_logged(self, logging_on: bool) -> None:
        """Instantiate with the child's log, which forwards to this proxy's (``FmiVersion.instantiate``)."""
        self._request(CALL, ("instantiate", (logging_on,)), self.fmi.instantiate_function)

    # ------------------------------------------------------------------ the compiled calls
    def compiled_transfer(self, kind: str, function: str, storage: str, vrs: Sequence[int], slots: Sequence[int],
                          values: np.ndarray) -> Callable:
        """The argument-less get (``kind`` "get": the values of ``vrs`` into ``slots`` of
        ``values``) or set ("set": from those slots) of ``function``, run in the child."""
        operation = self._request(COMPILE, (kind, function, storage, list(vrs)), function)
        if STORAGES[storage].dtype is object:   # str, bytes: pickled
            return self._compiled_objects(kind, operation, function, slots, values)
        dtype = np.dtype(STORAGES[storage].dtype)
        contiguous = values.dtype == dtype and all(b == a + 1 for a, b in zip(slots, slots[1:]))
        buffer = values[slots[0]:slots[-1] + 1] if contiguous else np.zeros(len(vrs), dtype=dtype)
        raw = memoryview(buffer).cast("B")
        index = np.asarray(slots, dtype=np.intp)
        run = self._run
        if kind == "get":
            def get():
                run(operation, b"", function, raw)
                if not contiguous:
                    values[index] = buffer
            return get

        def set_():
            if not contiguous:
                buffer[...] = values[index]
            run(operation, raw, function)
        return set_

    def _compiled_objects(self, kind: str, operation: int, function: str, slots: Sequence[int],
                          values: np.ndarray) -> Callable:
        if kind == "get":
            def get():
                for slot, value in zip(slots, pickle.loads(self._run(operation, b"", function))):
                    values[slot] = value
            return get
        return lambda: self._run(operation, pickle.dumps([values[slot] for slot in slots]), function)

    def compiled_do_step(self, function: str, results=None) -> Callable:
        """``do_step(t, h, noSetFMUStatePriorToCurrentPoint)`` run in the child; fmi3DoStep's four
        outputs into ``results`` (:class:`~.fmi.StepResults`)."""
        operation = self._request(COMPILE, ("step", function, None, []), function)
        pack, run = STEP.pack, self._run
        if results is None:
            return lambda t, h, no_set_prior: run(operation, pack(t, h, no_set_prior), function, None, True)
        unpack, exchange = STEP_RESULTS.unpack, self._exchange

        def do_step(t, h, no_set_prior):   # the outputs also of a discarded step (asks_to_end reads them)
            status, outputs = exchange(operation, pack(t, h, no_set_prior), function, None, True)
            (results.event_handling_needed.value, results.terminate_simulation.value, results.early_return.value,
             results.last_successful_time.value) = unpack(outputs)
            if status > _WARNING:
                raise FMICallException(function=function, status=status)
        return do_step

    # ------------------------------------------------------------------ the exchange
    def _run(self, operation: int, payload, function: str, into: memoryview | None = None,
             timed: bool = False) -> bytes | None:
        """One compiled call; raises FMICallException for a status worse than warning."""
        status, data = self._exchange(operation, payload, function, into, timed)
        if status > _WARNING:
            raise FMICallException(function=function, status=status)
        return data

    def _request(self, operation: int, message: Any, function: str) -> Any:
        """A pickled request, its pickled result (or its exception raised here)."""
        status, data = self._exchange(operation, pickle.dumps(message), function)
        result = pickle.loads(data)
        if status == RAISED:
            raise FMICallException(function=result[0] or function, status=result[1])
        if status == FAILED:
            raise Exception(result)   # as fmpy raises it (library loading, instantiation)
        return result

    def _exchange(self, operation: int, payload, function: str, into: memoryview | None = None,
                  timed: bool = False) -> tuple[int, bytes | None]:
        if self.broken or self.returncode is not None:
            raise ProcessFault(function, "the FMU's process is gone (an earlier call ended it)")
        try:
            try:
                self._socket.sendall(b"".join((REQUEST.pack(operation, len(payload)), payload)))
            except (BrokenPipeError, ConnectionResetError):
                raise self._ended(function) from None
            deadline = time.monotonic() + self.step_timeout if timed and self.step_timeout else None
            self._receive(self._header_view, function, deadline)
            status, size, log_size = REPLY.unpack(self._header)
            data = None
            if size:
                target = into if into is not None and len(into) == size else memoryview(bytearray(size))
                self._receive(target, function, deadline)
                data = None if into is not None and target is into else target.tobytes()
            if log_size:
                self._forward_log(function, log_size)
        except ProcessFault:
            raise
        except BaseException:
            self.broken = True
            raise
        return status, data

    def _receive(self, view: memoryview, function: str, deadline: float | None) -> None:
        got, size = 0, len(view)
        while got < size:
            if deadline is not None:
                remaining = deadline - time.monotonic()
                if remaining <= 0 or not self._poll.poll(remaining * 1000):
                    raise self._killed(function)
            n = self._socket.recv_into(view[got:])
            if n == 0:
                raise self._ended(function)
            got += n

    def _forward_log(self, function: str, size: int) -> None:
        buffer = memoryview(bytearray(size))
        self._receive(buffer, function, None)
        for status, category, message in pickle.loads(buffer):
            self.log.record(status, category, message)

    # ------------------------------------------------------------------ the child's end
    def _ended(self, function: str) -> ProcessFault:
        """The child closed its end in ``function``: wait for it, and say how it ended."""
        self._socket.close()
        try:
            self.returncode = self.process.wait(_REAPING)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.returncode = self.process.wait()
        return ProcessFault(function, _how_it_ended(self.returncode))

    def _killed(self, function: str) -> ProcessFault:
        self.kill()
        return ProcessFault(function, f"no return within the step timeout of {self.step_timeout:g} s (the FMU's "
                                      "process killed)")

    def kill(self) -> None:
        """End the child at once (SIGKILL), and reap it."""
        if self.returncode is None:
            self.process.kill()
            self.returncode = self.process.wait()
        self._socket.close()

    def close(self) -> None:
        """Let the child exit (after fmi2FreeInstance or freeLibrary); kill it if it cannot."""
        if self.returncode is None and not self.broken:
            try:
                self._exchange(EXIT, b"", "exit")
                self.returncode = self.process.wait(_REAPING)
            except (FMICallException, subprocess.TimeoutExpired, OSError):
                pass
        self.kill()
