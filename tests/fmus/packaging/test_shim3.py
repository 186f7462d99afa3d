"""The FMI 3.0 shim (fmus/c/shim/fmi3_shim.c) around pythonfmu3's export library, with fmpy as the host.

A small FMU is built with pythonfmu3's own builder from ``shim3_slave.py`` (its values attached to
the shim, see that module), then its binary is swapped for the shim, pythonfmu3's library beside
it as ``libpythonfmu-export.so``, as fmus.packaging ships it. Each test checks one of the things the
shim adds to pythonfmu3: the reported status, the fast path, fmi3DoStep's outputs, the experiment,
the checks of a careless host (pythonfmu3 alone aborts or crashes on most of them), FMU states and
a clean exit of the process.
"""
from __future__ import annotations

import ctypes
import dataclasses
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from types import SimpleNamespace
from urllib.parse import quote

import fmpy
import pytest
import pythonfmu3
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import (FMU3Slave, fmi3ClockUpdateCallback, fmi3IntermediateUpdateCallback,
                        fmi3LockPreemptionCallback, fmi3LogMessageCallback, fmi3UnlockPreemptionCallback)
from fmpy.validation import validate_fmu
from pythonfmu3.builder import FmuBuilder

import reliability.test_endurance as endurance
from external import skip_without_compiler
from fmus.packaging.native import compiler
from fmus.packaging.shim import REAL_LIBRARY_NAME, Declared, compile_shim, python_binding

SLAVE = Path(__file__).with_name("shim3_slave.py")
MODEL = "Shim3Probe"
PLATFORM = "x86_64-linux"
FMPY_HEADERS = Path(fmpy.__file__).parent / "c-code"
PYTHONFMU3_LIBRARY = (Path(pythonfmu3.__file__).parent / "resources" / "binaries" / PLATFORM
                      / "libpythonfmu-export.so")
OK, ERROR = 0, 3


# ---------------------------------------------------------------- the FMU and its instances

@pytest.fixture(scope="module")
def fmu3(tmp_path_factory) -> Path:
    """The probe FMU with the shim as its binary."""
    folder = tmp_path_factory.mktemp("shim3")
    built = FmuBuilder.build_FMU(SLAVE, dest=folder / "pythonfmu3", canGetAndSetFMUState=True,
                                 canSerializeFMUState=True, canHandleVariableCommunicationStepSize=True)
    with zipfile.ZipFile(built) as archive:
        shim = compile_shim(Declared.of(archive.read("modelDescription.xml")))
    if shim is None:
        skip_without_compiler("no C compiler (or not Linux): the FMI 3.0 shim cannot be built here")
    path = folder / f"{MODEL}.fmu"
    with zipfile.ZipFile(built) as source, zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as target:
        for item in source.infolist():
            data = shim if item.filename == f"binaries/{PLATFORM}/{MODEL}.so" else source.read(item)
            target.writestr(item, data)
        target.writestr(f"binaries/{PLATFORM}/{REAL_LIBRARY_NAME}", PYTHONFMU3_LIBRARY.read_bytes())
    return path


def _unzipped(fmu: Path, folder: Path) -> SimpleNamespace:
    extract(str(fmu), str(folder))
    description = read_model_description(str(folder / "modelDescription.xml"))
    return SimpleNamespace(folder=folder, token=description.guid,
                           binary=folder / "binaries" / PLATFORM / f"{MODEL}.so",
                           vr=SimpleNamespace(**{v.name: v.valueReference for v in description.modelVariables}))


@pytest.fixture(scope="module")
def unzipped(fmu3, tmp_path_factory) -> SimpleNamespace:
    return _unzipped(fmu3, tmp_path_factory.mktemp("unzipped"))


class Probe:
    """fmpy's FMU3Slave on the unzipped FMU, with the messages it logged and raw calls."""

    def __init__(self, unzipped: SimpleNamespace):
        self.unzipped, self.vr, self.log = unzipped, unzipped.vr, []
        self.fmu = FMU3Slave(guid=unzipped.token, unzipDirectory=str(unzipped.folder), modelIdentifier=MODEL,
                             instanceName="probe")
        self.lib = self.fmu.dll
        self._callbacks = []

    def _logger(self, environment, status, category, message):
        self.log.append((status, message.decode(errors="replace")))

    def messages(self) -> str:
        return "\n".join(message for _, message in self.log)

    def instantiate(self, token: bytes | None = None, resources: str | bytes | None = "default", *,
                    logger: bool = True, event_mode: bool = False):
        """The raw fmi3InstantiateCoSimulation (an int, or None)."""
        if resources == "default":
            resources = os.path.join(self.unzipped.folder, "resources") + os.sep
        log = fmi3LogMessageCallback(self._logger) if logger else fmi3LogMessageCallback()
        self._callbacks.append(log)
        return self.lib.fmi3InstantiateCoSimulation(
            b"raw", self.unzipped.token.encode() if token is None else token,
            resources.encode() if isinstance(resources, str) else resources, False, False, event_mode, False,
            None, 0, None, log, fmi3IntermediateUpdateCallback())

    def started(self, start: float = 0.0) -> FMU3Slave:
        """The FMU3Slave instantiated and initialised at `start`, u = 3, n = 2, flag true."""
        self.fmu.instantiate(logMessage=self._logger)
        self.fmu.enterInitializationMode(startTime=start, stopTime=start + 10.0)
        self.fmu.setFloat64([self.vr.u], [3.0])
        self.fmu.setInt32([self.vr.n], [2])
        self.fmu.setBoolean([self.vr.flag], [True])
        self.fmu.exitInitializationMode()
        return self.fmu

    def step(self, t: float, h: float, null: int | None = None) -> tuple[int, list[int], float]:
        """The raw fmi3DoStep, its three flags pre-set to garbage bytes (`null`: that output NULL)."""
        flags, last = (ctypes.c_uint8 * 3)(0xAB, 0xCD, 0xEF), ctypes.c_double(-7.0)
        pointers = [ctypes.cast(ctypes.byref(flags, i), ctypes.POINTER(ctypes.c_bool)) for i in range(3)]
        pointers.append(ctypes.pointer(last))
        if null is not None:
            pointers[null] = None
        status = self.lib.fmi3DoStep(self.fmu.component, t, h, True, *pointers)
        return status, list(flags), last.value


@pytest.fixture
def probe(unzipped):
    probe = Probe(unzipped)
    yield probe
    if getattr(probe.fmu, "component", None):
        probe.lib.fmi3FreeInstance(probe.fmu.component)


# ---------------------------------------------------------------- the library

def test_the_shim_exports_every_fmi3_function_of_the_standard(unzipped):
    """Defined against the standard's own prototypes (fmi3Functions.h, included: see test_shim.py)."""
    names = re.findall(r"FMI3_Export\s+\w+TYPE\s+(fmi3\w+);", (FMPY_HEADERS / "fmi3Functions.h").read_text())
    assert len(names) == 75
    shim = ctypes.CDLL(str(unzipped.binary))
    assert [n for n in [*names, "fmus_report_status", "fmus_attach", "fmus_experiment"] if not hasattr(shim, n)] == []
    shim.fmi3GetVersion.restype = ctypes.c_char_p
    assert shim.fmi3GetVersion() == b"3.0"


def test_the_fmu_validates(fmu3):
    assert validate_fmu(str(fmu3)) == []


# ---------------------------------------------------------------- the FMI functions

def test_values_pass_and_a_get_after_a_step_is_answered_without_python(probe):
    fmu, vr = probe.started(start=1.5), probe.vr
    assert fmu.doStep(1.5, 0.5) == (False, False, False, 2.0)
    python_gets = fmu.getInt32([vr.gets])[0]
    assert fmu.getFloat64([vr.y, vr.x]) == [6.0, 1.5]
    assert fmu.getInt32([vr.nb]) == [3]           # n + flag: the fast Int32 and Boolean sets reached Python
    assert fmu.getBoolean([vr.flag]) == [True]
    assert fmu.getInt32([vr.gets]) == [python_gets]  # the shim answered those getFloat64 itself
    fmu.setBoolean([vr.flag], [False])
    fmu.setFloat64([vr.u], [-1.0])
    assert fmu.doStep(2.0, 0.5)[3] == 2.5
    assert (fmu.getFloat64([vr.y, vr.x]), fmu.getInt32([vr.nb])) == ([-2.0, 1.0], [2])
    # forwarded to Python: a variable outside the attached kinds, and nValues != nValueReferences
    assert fmu.getFloat64([vr.time]) == [2.5]
    fmu.getFloat64([vr.y], nValues=0)
    assert fmu.getInt32([vr.gets]) == [python_gets + 2]


def test_fmus_experiment_gives_the_start_time_during_enter_initialization_mode_only(probe):
    fmu = probe.started(start=4.25)
    assert fmu.getFloat64([probe.vr.t0]) == [4.25]   # what the slave read in enter_initialization_mode
    start = ctypes.c_double(-1.0)
    experiment = ctypes.CDLL(str(probe.unzipped.binary)).fmus_experiment
    assert experiment(None, None, ctypes.byref(start), None, None) == 0 and start.value == -1.0


def test_a_reported_error_is_fmi3_error_and_the_instance_goes_on(probe):
    fmu, vr = probe.started(), probe.vr
    with pytest.raises(FMICallException) as setter:
        fmu.setInt32([vr.fail], [-1])               # the slave reports fmi3Error, pythonfmu3 said OK
    assert setter.value.status == ERROR
    fmu.setInt32([vr.fail], [1])
    assert probe.step(0.0, 0.5) == (ERROR, [0, 0, 0], 0.0)
    fmu.setInt32([vr.fail], [0])
    assert probe.step(0.0, 0.5) == (OK, [0, 0, 0], 0.5)
    assert "fail = -1: must not be negative" in probe.messages() and "do_step: fail = 1" in probe.messages()


def test_do_step_sets_all_its_outputs_and_refuses_a_null_one(probe):
    probe.started()
    assert probe.step(0.0, 0.25) == (OK, [0, 0, 0], 0.25)   # pythonfmu3 leaves the garbage bytes
    for null in range(4):
        assert probe.step(0.25, 0.25, null=null)[0] == ERROR
    assert probe.step(0.25, 0.25) == (OK, [0, 0, 0], 0.5)
    assert "fmi3DoStep: eventHandlingNeeded is NULL" in probe.messages()


def test_a_careless_host_gets_fmi3_error_and_a_message_not_a_crash(probe):
    lib, folder = probe.lib, probe.unzipped.folder
    resources = str(folder / "resources")
    refused = {
        b"wrong-token": 'instantiationToken "wrong-token" is not this FMU\'s instantiationToken',
        None: "resourcePath is NULL",
        "": "resourcePath is empty",
        "resources/": "it is neither an absolute path nor a file: URI",
        str(folder / "missing") + "/": "is not a folder",
        str(folder) + "/": "has no slavemodule.txt",
        "file://example.org" + quote(resources): "it names a remote host",
    }
    for argument, message in refused.items():
        token, path = (argument, "default") if isinstance(argument, bytes) else (None, argument)
        assert not probe.instantiate(token, path), argument
        assert message in probe.messages(), (argument, probe.log)
    assert not probe.instantiate(b"wrong-token", logger=False)          # no logger: nothing logged
    assert not probe.instantiate(event_mode=True)                        # no hasEventMode
    assert "but this FMU has no event mode" in probe.messages()
    for uri in ("file://" + quote(resources), "file:" + quote(resources) + "/"):
        c = probe.instantiate(resources=uri)
        assert c, (uri, probe.log)
        lib.fmi3FreeInstance(c)
    # no instance, a freed one
    c = probe.instantiate()
    lib.fmi3FreeInstance(c)
    lib.fmi3FreeInstance(c)
    lib.fmi3FreeInstance(None)
    value = (ctypes.c_double * 1)()
    vr = (ctypes.c_uint * 1)(probe.vr.y)
    for handle in (None, c):
        assert lib.fmi3GetFloat64(handle, vr, 1, value, 1) == ERROR
        assert lib.fmi3EnterInitializationMode(handle, False, 0.0, 0.0, False, 0.0) == ERROR
        assert lib.fmi3Terminate(handle) == ERROR
    # what pythonfmu3 implements by throwing through C (the host aborts) or not at all
    c = probe.instantiate()
    floats = (ctypes.c_float * 1)()
    assert lib.fmi3GetFloat32(c, vr, 1, floats, 1) == ERROR
    assert lib.fmi3GetFloat32(c, vr, 0, floats, 0) == OK
    assert lib.fmi3SetTime(c, 1.0) == ERROR
    assert lib.fmi3GetClock(c, vr, 1, (ctypes.c_bool * 1)()) == ERROR
    assert lib.fmi3EnterEventMode(c) == ERROR
    assert lib.fmi3GetFloat64(c, None, 1, value, 1) == ERROR
    lib.fmi3FreeInstance(c)
    log = fmi3LogMessageCallback(probe._logger)
    assert not lib.fmi3InstantiateModelExchange(b"me", probe.unzipped.token.encode(), resources.encode(), False,
                                                False, None, log)
    assert not lib.fmi3InstantiateScheduledExecution(b"se", probe.unzipped.token.encode(), resources.encode(),
                                                     False, False, None, log, fmi3ClockUpdateCallback(),
                                                     fmi3LockPreemptionCallback(), fmi3UnlockPreemptionCallback())
    for message in ("fmi3GetFloat32: this FMU has no Float32 variables", "fmi3SetTime: model exchange only",
                    "fmi3GetClock: this FMU has no Clock variables", "fmi3EnterEventMode: the instance was "
                    "created with eventModeUsed false", "fmi3GetFloat64: valueReferences is NULL",
                    "fmi3InstantiateModelExchange: this FMU supports co-simulation only",
                    "fmi3InstantiateScheduledExecution: this FMU supports co-simulation only"):
        assert message in probe.messages()


def test_fmu_states_are_got_set_serialized_and_checked(probe):
    fmu, vr, lib = probe.started(), probe.vr, probe.lib
    fmu.doStep(0.0, 1.0)
    state = fmu.getFMUState()
    fmu.doStep(1.0, 1.0)
    assert fmu.getFloat64([vr.x]) == [6.0]
    fmu.setFMUState(state)
    assert fmu.getFloat64([vr.x]) == [3.0]
    data = fmu.serializeFMUState(state)
    roomy = ctypes.create_string_buffer(len(data) + 64)
    assert lib.fmi3SerializeFMUState(fmu.component, state, ctypes.cast(roomy, ctypes.POINTER(ctypes.c_uint8)),
                                     len(roomy)) == OK
    assert roomy.raw[:len(data)] == data
    assert lib.fmi3SerializeFMUState(fmu.component, state, ctypes.cast(roomy, ctypes.POINTER(ctypes.c_uint8)),
                                     len(data) - 1) == ERROR
    fmu.doStep(1.0, 1.0)
    restored = fmu.deserializeFMUState(data)
    fmu.setFMUState(restored)
    assert fmu.getFloat64([vr.x]) == [3.0]
    freed = ctypes.c_void_p(state.value)
    fmu.freeFMUState(state)
    assert state.value is None
    assert lib.fmi3SetFMUState(fmu.component, freed) == ERROR
    assert lib.fmi3FreeFMUState(fmu.component, ctypes.byref(freed)) == ERROR
    assert lib.fmi3GetFMUState(fmu.component, None) == ERROR
    assert "fmi3SetFMUState: the FMU state was freed" in probe.messages()
    assert "cannot hold the state" in probe.messages()
    fmu.freeFMUState(restored)


@pytest.mark.parametrize("damage", ["removed", "garbled", "made capable"])
def test_the_token_and_the_capabilities_are_compiled_in(fmu3, tmp_path, damage):
    """What the modelDescription.xml declared when the shim was built, whatever the unzipped file
    says later: removed or unreadable, it used to grant every capability and check no token."""
    with zipfile.ZipFile(fmu3) as archive:
        declared = Declared.of(archive.read("modelDescription.xml"))
    assert declared.can_get_and_set_state and declared.can_serialize_state
    incapable = compile_shim(dataclasses.replace(declared, can_get_and_set_state=False, can_serialize_state=False))
    unzipped = _unzipped(fmu3, tmp_path / "incapable")
    unzipped.binary.write_bytes(incapable)
    description = unzipped.folder / "modelDescription.xml"
    if damage == "removed":
        description.unlink()
    elif damage == "garbled":
        description.write_bytes(b"\x00<fmiModelDescription instantiationToken='wrong-token'")
    else:
        description.write_text(description.read_text().replace('="false"', '="true"'))
    probe = Probe(unzipped)
    assert not probe.instantiate(b"wrong-token")
    assert f'instantiationToken "wrong-token" is not this FMU\'s instantiationToken "{declared.token}"' in probe.messages()
    try:
        probe.started()
        state, size = ctypes.c_void_p(), ctypes.c_size_t()
        assert probe.lib.fmi3GetFMUState(probe.fmu.component, ctypes.byref(state)) == ERROR
        assert probe.lib.fmi3SerializedFMUStateSize(probe.fmu.component, state, ctypes.byref(size)) == ERROR
        assert ('fmi3GetFMUState: this FMU does not support it (canGetAndSetFMUState is not "true" in its '
                'modelDescription.xml)') in probe.messages()
        assert "canSerializeFMUState is not \"true\"" in probe.messages()
    finally:
        probe.lib.fmi3FreeInstance(probe.fmu.component)


# ---------------------------------------------------------------- the process

C_HOST = r"""
#include <dlfcn.h>
#include <stdbool.h>
#include <stdio.h>
typedef void *(*instantiate_t)(const char *, const char *, const char *, bool, bool, bool, bool,
                               const unsigned *, size_t, void *, void *, void *);
typedef int (*enter_t)(void *, bool, double, double, bool, double);
typedef int (*call_t)(void *);
typedef int (*values_t)(void *, const unsigned *, size_t, double *, size_t);
typedef int (*step_t)(void *, double, double, bool, bool *, bool *, bool *, double *);
static void logger(void *env, int status, const char *category, const char *message)
{
    fprintf(stderr, "[%d] %s\n", status, message);
}
int main(int argc, char **argv)   /* FMU binary, token, resources, vr of u, y, t0 */
{
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL), *c;
    unsigned u, y, t0;
    double three = 3.0, value[2], last = 0.0;
    bool event, terminate, early;
    if (!lib || sscanf(argv[4], "%u", &u) != 1 || sscanf(argv[5], "%u", &y) != 1 ||
        sscanf(argv[6], "%u", &t0) != 1)
        return 10;
    c = ((instantiate_t)dlsym(lib, "fmi3InstantiateCoSimulation"))(
        "c", argv[2], argv[3], false, false, false, false, NULL, 0, NULL, (void *)logger, NULL);
    if (!c)
        return 11;
    if (((enter_t)dlsym(lib, "fmi3EnterInitializationMode"))(c, false, 0.0, 0.5, false, 0.0) ||
        ((values_t)dlsym(lib, "fmi3SetFloat64"))(c, &u, 1, &three, 1) ||
        ((call_t)dlsym(lib, "fmi3ExitInitializationMode"))(c) ||
        ((step_t)dlsym(lib, "fmi3DoStep"))(c, 0.5, 0.5, true, &event, &terminate, &early, &last) ||
        ((values_t)dlsym(lib, "fmi3GetFloat64"))(c, &y, 1, value, 1) ||
        ((values_t)dlsym(lib, "fmi3GetFloat64"))(c, &t0, 1, value + 1, 1) ||
        ((call_t)dlsym(lib, "fmi3Terminate"))(c))
        return 12;
    ((void (*)(void *))dlsym(lib, "fmi3FreeInstance"))(c);
    printf("y=%g t0=%g last=%g flags=%d%d%d\n", value[0], value[1], last, event, terminate, early);
    return 0;
}
"""


def test_a_host_without_python_runs_the_fmu_in_the_build_python(unzipped, tmp_path):
    """A C program, no Python in the process: the shim starts the build's interpreter first."""
    if python_binding() is None:
        pytest.skip("this Python cannot be bound (the shim then needs a Python host; the reason is logged)")
    (tmp_path / "host.c").write_text(C_HOST)
    subprocess.run([*compiler().split(), "-o", str(tmp_path / "host"), str(tmp_path / "host.c"), "-ldl"],
                   check=True, capture_output=True)
    vr = unzipped.vr
    environment = {k: v for k, v in os.environ.items() if k not in ("PYTHONHOME", "PYTHONPATH")}
    process = subprocess.run([str(tmp_path / "host"), str(unzipped.binary), unzipped.token,
                              os.path.join(unzipped.folder, "resources") + os.sep, str(vr.u), str(vr.y), str(vr.t0)],
                             capture_output=True, text=True, timeout=120, env=environment)
    assert (process.returncode, process.stdout) == (0, "y=6 t0=0.5 last=1 flags=000\n"), process.stderr

def test_a_process_that_ran_the_fmu_exits_with_status_0(fmu3):
    process = subprocess.run([sys.executable, "-c", endurance.SCRIPT, str(fmu3)], capture_output=True, text=True,
                             timeout=120)
    assert process.returncode == 0, process.stderr


@pytest.mark.slow
def test_no_memory_error_in_the_shim_or_pythonfmu3_up_to_the_exit_of_the_process(fmu3, tmp_path):
    """The FMI 2.0 check (tests/reliability/test_endurance.py) on this FMU: pythonfmu3 has the same
    release of a freed block at exit, which the shim fixes alike."""
    folder = tmp_path / "fmus"
    folder.mkdir()
    shutil.copy(fmu3, folder / "LoadTrajectory.fmu")   # the FMU that check runs
    endurance.test_no_memory_error_in_the_fmu_binaries_up_to_the_exit_of_the_process(folder, tmp_path)
    # it looks for the shim in binaries/linux64/: the FMI 3.0 one is in binaries/x86_64-linux/
    records = re.split(r"\n==\d+== \n", (tmp_path / "valgrind.log").read_text())
    ours = [r for r in records if re.search(r"Invalid|uninitialised|free'd", r) and f"/binaries/{PLATFORM}/" in r]
    assert ours == [], "\n\n".join(ours)
