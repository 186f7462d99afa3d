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

import collections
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

__all__ = ["FmuProxy", "ProcessFault", "State", "Inbox", "REQUEST", "REPLY", "STEP", "STEP_RESULTS", "LOAD", "CALL",
           "COMPILE", "EXIT", "OK", "RAISED", "FAILED"]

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


class Inbox:
    """What a socket received, taken in order: one ``recv`` takes in as much as has come (a
    request or reply and its values, often several replies)."""

    def __init__(self, channel: socket.socket):
        self._channel = channel
        self._buffer = bytearray(1 << 16)
        self._view = memoryview(self._buffer)
        self._start = self._end = 0   # the unread bytes

    def take(self, size: int, ready: Callable[[], None] | None = None) -> memoryview | None:
        """The next ``size`` bytes (a view, valid until the next call), None at the end of the
        stream; ``ready()`` is called before each ``recv`` (it may raise)."""
        start, end = self._start, self._end
        if end - start < size:
            if len(self._buffer) - start < size:   # make room: what is unread to the front
                unread = self._buffer[start:end]
                if len(self._buffer) < size:
                    self._buffer = bytearray(max(size, 2 * len(self._buffer)))
                    self._view = memoryview(self._buffer)
                self._buffer[:len(unread)] = unread
                start, end = 0, len(unread)
            while end - start < size:
                if ready is not None:
                    ready()
                try:
                    n = self._channel.recv_into(self._view[end:])
                except ConnectionResetError:   # the other end died with requests unread
                    n = 0
                if n == 0:
                    self._start = self._end = 0
                    return None
                end += n
        self._start, self._end = (start + size, end) if start + size < end else (0, 0)
        return self._view[start:start + size]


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
        #: The calls posted whose replies are unread: (function, deadline, the buffer of its values).
        self._pending: collections.deque[tuple[str, float | None, memoryview | None]] = collections.deque()
        self._inbox = Inbox(ours)
        # the child starts and loads the FMU while the master goes on (other children start): see loaded()
        self._loading = True
        self._send(LOAD, pickle.dumps((fmi.version, guid, unzip_directory, model_identifier, instance_name)),
                   "loading the FMU")

    @property
    def alive(self) -> bool:
        """The child is there and in step with the master (neither ended nor :attr:`broken`)."""
        return self.returncode is None and not self.broken

    def loaded(self) -> None:
        """Wait until the child has loaded the FMU (an exception as fmpy's if it could not; the
        child is then killed)."""
        if not self._loading:
            return
        self._loading = False
        try:
            self._decoded(*self._reply("loading the FMU", None, None), "loading the FMU")
        except BaseException:
            self.kill()
            raise

    # ------------------------------------------------------------------ the fmpy slave's methods
    def __getattr__(self, name: str) -> Callable:
        """fmpy's method ``name`` of the slave, called in the child (only methods: the slave's
        other attributes, its ``dll`` and ``component``, are the child's)."""
        fmi = self.__dict__.get("fmi")
        if name.startswith("_") or fmi is None or not callable(getattr(fmi.slave, name, None)):
            raise AttributeError(f"{type(self).__name__} forwards the methods of fmpy's slave, and {name!r} is none")
        return lambda *args: self._request(CALL, (name, args), self.fmi.function(name[0].upper() + name[1:]))

    def instantiate_logged(self, logging_on: bool) -> None:
        """Instantiate with the child's log, which forwards to this proxy's (``FmiVersion.instantiate``)."""
        self._request(CALL, ("instantiate", (logging_on,)), self.fmi.instantiate_function)

    # ------------------------------------------------------------------ the compiled calls
    def compiled_transfer(self, kind: str, function: str, storage: str, vrs: Sequence[int], slots: Sequence[int],
                          values: np.ndarray) -> Callable:
        """The argument-less get (``kind`` "get": the values of ``vrs`` into ``slots`` of
        ``values``) or set ("set": from those slots, posted: see :meth:`settle`) of
        ``function``, run in the child. A numeric get may be split too: ``get.post()`` sends
        it, ``get.collect()`` waits for its values (so that several FMUs answer at once)."""
        operation = self._request(COMPILE, (kind, function, storage, list(vrs)), function)
        if STORAGES[storage].dtype is object:   # str, bytes: pickled
            return self._compiled_objects(kind, operation, function, slots, values)
        dtype = np.dtype(STORAGES[storage].dtype)
        contiguous = values.dtype == dtype and all(b == a + 1 for a, b in zip(slots, slots[1:]))
        buffer = values[slots[0]:slots[-1] + 1] if contiguous else np.zeros(len(vrs), dtype=dtype)
        raw = memoryview(buffer).cast("B")
        index = np.asarray(slots, dtype=np.intp)
        post = self._post
        if kind == "get":
            run = self._run

            def get():
                run(operation, b"", function, raw)
                if not contiguous:
                    values[index] = buffer

            def collect():   # after get.post(): its values, once the reply has come
                self.settle()
                if not contiguous:
                    values[index] = buffer
            get.post, get.collect = lambda: post(operation, b"", function, False, raw), collect
            return get

        def set_():
            if not contiguous:
                buffer[...] = values[index]
            post(operation, raw, function)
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
        """``do_step(t, h, noSetFMUStatePriorToCurrentPoint)`` run in the child: posted (see
        :meth:`settle`), or, with ``results`` (:class:`~.fmi.StepResults`: fmi3DoStep's four
        outputs, which the master checks at once), waited for."""
        operation = self._request(COMPILE, ("step", function, None, []), function)
        pack = STEP.pack
        if results is None:
            post = self._post
            return lambda t, h, no_set_prior: post(operation, pack(t, h, no_set_prior), function, True)
        unpack, exchange = STEP_RESULTS.unpack, self._exchange

        def do_step(t, h, no_set_prior):   # the outputs also of a discarded step (asks_to_end reads them)
            status, outputs = exchange(operation, pack(t, h, no_set_prior), function, None, True)
            (results.event_handling_needed.value, results.terminate_simulation.value, results.early_return.value,
             results.last_successful_time.value) = unpack(outputs)
            if status > _WARNING:
                raise FMICallException(function=function, status=status)
        return do_step

    # ------------------------------------------------------------------ the exchange
    @property
    def posted(self) -> int:
        """How many calls posted are not settled."""
        return len(self._pending)

    def settle(self, calls: int | None = None) -> None:
        """Read the replies of the calls posted (sets and FMI 2.0 doSteps, sent without waiting, so
        that the FMUs of several processes step at once), or of the first ``calls`` of them;
        raise the first failure among them as the failure of its call (FMICallException,
        ProcessFault), every reply read then."""
        failure = None
        left = len(self._pending) if calls is None else calls
        try:
            while self._pending and (left > 0 or failure is not None):
                left -= 1
                function, deadline, into = self._pending[0]
                status, _ = self._reply(function, deadline, into)
                self._pending.popleft()
                if status > _WARNING and failure is None:
                    failure = FMICallException(function=function, status=status)
        except ProcessFault:
            raise
        except BaseException:
            self.broken = True
            raise
        if failure is not None:
            raise failure

    def _post(self, operation: int, payload, function: str, timed: bool = False,
              into: memoryview | None = None) -> None:
        """Send a call whose reply :meth:`settle` reads (its values ``into`` that buffer)."""
        try:
            self._send(operation, payload, function)
            self._pending.append((function, self._deadline(timed), into))
        except ProcessFault:
            raise
        except BaseException:   # (a signal between the send and the append) the reply unaccounted for
            self.broken = True
            raise

    def _run(self, operation: int, payload, function: str, into: memoryview | None = None) -> bytes | None:
        """One compiled call, waited for; raises FMICallException for a status worse than warning."""
        status, data = self._exchange(operation, payload, function, into)
        if status > _WARNING:
            raise FMICallException(function=function, status=status)
        return data

    def _request(self, operation: int, message: Any, function: str) -> Any:
        """A pickled request, its pickled result (or its exception raised here)."""
        return self._decoded(*self._exchange(operation, pickle.dumps(message), function), function)

    @staticmethod
    def _decoded(status: int, data: bytes, function: str) -> Any:
        result = pickle.loads(data)
        if status == RAISED:
            raise FMICallException(function=result[0] or function, status=result[1])
        if status == FAILED:
            raise Exception(result)   # as fmpy raises it (library loading, instantiation)
        return result

    def _exchange(self, operation: int, payload, function: str, into: memoryview | None = None,
                  timed: bool = False) -> tuple[int, bytes | None]:
        """Send a call and wait for its reply (the replies of the calls posted before it first)."""
        self.loaded()
        if self._pending:
            self.settle()
        try:
            self._send(operation, payload, function)
            return self._reply(function, self._deadline(timed), into)
        except ProcessFault:
            raise
        except BaseException:
            self.broken = True
            raise

    def _deadline(self, timed: bool) -> float | None:
        return time.monotonic() + self.step_timeout if timed and self.step_timeout else None

    def _send(self, operation: int, payload, function: str) -> None:
        if self.broken or self.returncode is not None:
            raise ProcessFault(function, "the FMU's process is gone (an earlier call ended it)")
        try:
            self._socket.sendall(b"".join((REQUEST.pack(operation, len(payload)), payload)))
        except (BrokenPipeError, ConnectionResetError):
            raise self._ended(function) from None

    def _reply(self, function: str, deadline: float | None, into: memoryview | None) -> tuple[int, bytes | None]:
        """The next reply: its status, and its values (None if they went ``into`` a buffer, or there are none)."""
        status, size, log_size = REPLY.unpack(self._take(REPLY.size, function, deadline))
        data = None
        if size:
            values = self._take(size, function, deadline)
            if into is not None and len(into) == size:
                into[:] = values
            else:
                data = values.tobytes()
        if log_size:
            for level, category, message in pickle.loads(self._take(log_size, function, deadline)):
                self.log.record(level, category, message)
        return status, data

    def _take(self, size: int, function: str, deadline: float | None) -> memoryview:
        """The next ``size`` bytes of the child's replies."""
        ready = None
        if deadline is not None:
            def ready():
                remaining = deadline - time.monotonic()
                if remaining <= 0 or not self._poll.poll(remaining * 1000):
                    raise self._killed(function)
        taken = self._inbox.take(size, ready)
        if taken is None:
            raise self._ended(function)
        return taken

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
