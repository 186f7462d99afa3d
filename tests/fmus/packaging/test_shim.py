"""The shim's C (fmus/c/shim/) on the probe FMU (shim_probe.py), FMI 2.0 and 3.0: its compilation
units, what is compiled in (the token, the capabilities, the Python), instantiation on several
threads, a careless native offer, and the Python a host without one gets (FMUS_PYTHON, and a
message for every failure to start it).

Each run that might hang or crash (a deadlock, an access out of bounds, a host without Python)
runs in a process of its own, with a timeout.
"""
from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path
from types import SimpleNamespace

import pytest
from fmpy import extract, read_model_description

from fmus.packaging.builder import build_fmu
from fmus.packaging.native import compiler
from fmus.packaging.shim import (CORE_UNITS, SHIM_FOLDER, VERSION_UNITS, Declared, PythonBinding, canonical_python,
                                 compile_shim, python_binding)

HERE = Path(__file__).resolve().parent
PROBE = HERE / "shim_probe.py"
MODEL = "ShimProbe"
PLATFORMS = {2: "linux64", 3: "x86_64-linux"}
OTHER_PYTHON = Path(sys.base_prefix).parent / "3.12.1" / "bin" / "python3.12"   # pyenv's, if there

pytestmark = pytest.mark.skipif(compiler() is None or python_binding() is None,
                                reason="the shim needs a C compiler and a shared libpython with its headers")


# ---------------------------------------------------------------- the units

@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("bound", [True, False], ids=["with a Python", "for a Python host"])
def test_every_unit_compiles_without_a_warning(fmi, bound):
    declared = Declared(fmi, "{token}", True, False)
    assert compile_shim(declared, python_binding() if bound else None, warnings=("-Wextra", "-Werror"))


def test_the_units_are_small_and_the_fmi_types_are_the_standard_s():
    """One concept a unit, ~400 lines at most; the FMI functions' units include the standard's
    headers (fmi_headers) and declare no FMI type of their own."""
    files = sorted([*SHIM_FOLDER.glob("*.c"), *SHIM_FOLDER.glob("*.h")])
    assert {f.name for f in files if f.suffix == ".c"} == {*CORE_UNITS, *VERSION_UNITS[2], *VERSION_UNITS[3]}
    assert {f.name: n for f in files if (n := len(f.read_text().splitlines())) > 400} == {}
    for file in files:
        assert not re.search(r"typedef[^;]*\bfmi[23][A-Z]\w*\s*;", file.read_text()), file.name
    assert '#include "fmi2Functions.h"' in (SHIM_FOLDER / "fmi2_shim.c").read_text()
    assert '#include "fmi3Functions.h"' in (SHIM_FOLDER / "fmi3_real.h").read_text()


# ---------------------------------------------------------------- the probe FMU

@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def probe(request, tmp_path_factory) -> SimpleNamespace:
    """The probe FMU of one version, built and unzipped."""
    fmi = request.param
    folder = tmp_path_factory.mktemp(f"shim_probe{fmi}")
    fmu = build_fmu(PROBE, folder / "built", fmi=fmi)
    return _unzipped(fmu, folder / "unzipped", fmi)


def _unzipped(fmu: Path, folder: Path, fmi: int) -> SimpleNamespace:
    extract(str(fmu), str(folder))
    description = read_model_description(str(folder / "modelDescription.xml"))
    with zipfile.ZipFile(fmu) as archive:
        declared = Declared.of(archive.read("modelDescription.xml"))
    return SimpleNamespace(fmu=fmu, folder=folder, fmi=fmi, token=description.guid, declared=declared,
                           binary=folder / "binaries" / PLATFORMS[fmi] / f"{MODEL}.so",
                           vr={v.name: v.valueReference for v in description.modelVariables})


def _copy(probe: SimpleNamespace, folder: Path, shim: bytes | None = None) -> SimpleNamespace:
    """The unzipped probe once more in `folder` (a library of its own path), with `shim` as binary."""
    copy = _unzipped(probe.fmu, folder, probe.fmi)
    if shim is not None:
        copy.binary.write_bytes(shim)
    return copy


def _run(script: str, *args, env: dict | None = None, timeout: float = 60) -> subprocess.CompletedProcess:
    try:
        return subprocess.run([sys.executable, "-c", script, *map(str, args)], capture_output=True, text=True,
                              timeout=timeout, env={**os.environ, **(env or {})})
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"no answer in {timeout} s (a deadlock?)\n{e.stderr}")


# A host in Python (fmpy), in a process of its own: instantiate, initialise with k, set u, step, read.
_RUN = textwrap.dedent("""
    import json, sys
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave
    folder, token, fmi, k, u, y, steps, calls = sys.argv[1], sys.argv[2], int(sys.argv[3]), *map(int, sys.argv[4:])
    if fmi == 2:
        fmu = FMU2Slave(guid=token, unzipDirectory=folder, modelIdentifier="ShimProbe", instanceName="p")
        fmu.instantiate(loggingOn=True)
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([k], [3.0])
        fmu.exitInitializationMode()
        fmu.setReal([u], [2.0])
        for i in range(3):
            fmu.doStep(i * 0.5, 0.5)
        values = fmu.getReal([y]) + fmu.getInteger([steps, calls])
    else:
        fmu = FMU3Slave(guid=token, unzipDirectory=folder, modelIdentifier="ShimProbe", instanceName="p")
        fmu.instantiate(loggingOn=True)
        fmu.enterInitializationMode(startTime=0.0)
        fmu.setFloat64([k], [3.0])
        fmu.exitInitializationMode()
        fmu.setFloat64([u], [2.0])
        for i in range(3):
            fmu.doStep(i * 0.5, 0.5)
        values = fmu.getFloat64([y]) + fmu.getInt32([steps, calls])
    fmu.terminate()
    fmu.freeInstance()
    print(json.dumps(values))
""")


def _stepped(probe: SimpleNamespace, offer: str | None) -> list:
    vr = probe.vr
    done = _run(_RUN, probe.folder, probe.token, probe.fmi, vr["k"], vr["u"], vr["y"], vr["python_steps"],
                vr["native_calls"], env={"SHIM_PROBE_OFFER": offer or ""})
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def test_the_offered_model_is_stepped_in_c_unless_a_value_reference_is_out_of_range(probe):
    """An offer whose in_vr or out_vr is not an attached value (here 2**31) is left to Python: the
    shim reads and writes only the attached values (before, it read and wrote wherever they
    pointed)."""
    y, python_steps, calls = _stepped(probe, None)
    assert (y, python_steps, calls) == (6.0, 3, 0)      # no offer: Python steps
    y, python_steps, calls = _stepped(probe, "model")
    assert (y, python_steps) == (6.0, 0) and calls > 0  # the offered model, in C (through ctypes)
    for bad in ("input", "output"):
        assert _stepped(probe, bad) == [6.0, 3, 0], bad  # never called: every step in Python


@pytest.mark.parametrize("damage", ["removed", "garbled", "made capable"])
def test_the_token_and_the_capabilities_are_compiled_in(probe, tmp_path, damage):
    """What the modelDescription.xml declared when the FMU was built, whatever the unzipped file
    says later (an unreadable one granted every capability and checked no token)."""
    declared = probe.declared
    assert (declared.can_get_and_set_state, declared.can_serialize_state) == (True, False)
    copy = _copy(probe, tmp_path / "copy")
    description = copy.folder / "modelDescription.xml"
    if damage == "removed":
        description.unlink()
    elif damage == "garbled":
        description.write_bytes(b"\0<fmiModelDescription guid='x' instantiationToken='x'")
    else:
        description.write_text(description.read_text().replace('="false"', '="true"'))
    done = _run(_CAREFUL_HOST, copy.folder, copy.token, copy.fmi)
    assert done.returncode == 0, done.stderr
    observed = json.loads(done.stdout.splitlines()[-1])
    name = "GUID" if probe.fmi == 2 else "instantiationToken"
    serialize = "fmi2SerializedFMUstateSize" if probe.fmi == 2 else "fmi3SerializedFMUStateSize"
    attribute = "canSerializeFMUstate" if probe.fmi == 2 else "canSerializeFMUState"
    assert observed["wrong_token"] is False and observed["right_token"] is True
    assert f'"wrong-token" is not this FMU\'s {name} "{declared.token}"' in "\n".join(observed["log"])
    assert observed["get_state"] == 0 and observed["size"] == 3
    assert (f'{serialize}: this FMU does not support it ({attribute} is not "true" in its '
            f'modelDescription.xml)') in "\n".join(observed["log"])


# A careless host: a wrong token, then the right one, an FMU state and its size.
_CAREFUL_HOST = textwrap.dedent("""
    import ctypes, json, sys
    from fmpy.fmi2 import (FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, free)
    from fmpy.fmi3 import FMU3Slave
    folder, token, fmi = sys.argv[1], sys.argv[2], int(sys.argv[3])
    log = []
    def logger(*args):
        log.append(args[-1].decode(errors="replace") if isinstance(args[-1], bytes) else str(args[-1]))
    kind = FMU2Slave if fmi == 2 else FMU3Slave
    observed = {}
    for key, guid in (("wrong_token", "wrong-token"), ("right_token", token)):
        fmu = kind(guid=guid, unzipDirectory=folder, modelIdentifier="ShimProbe", instanceName="p")
        try:
            if fmi == 2:
                callbacks = fmi2CallbackFunctions()
                callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message: logger(message))
                callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
                callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
                fmu.instantiate(callbacks=callbacks)
            else:
                fmu.instantiate(logMessage=lambda env, status, category, message: logger(message))
            observed[key] = True
        except Exception:
            observed[key] = False
    lib, c = fmu.dll, fmu.component
    state, size = ctypes.c_void_p(), ctypes.c_size_t()
    prefix = "fmi2" if fmi == 2 else "fmi3"
    observed["get_state"] = getattr(lib, prefix + ("GetFMUstate" if fmi == 2 else "GetFMUState"))(c, ctypes.byref(state))
    observed["size"] = getattr(lib, prefix + ("SerializedFMUstateSize" if fmi == 2 else "SerializedFMUStateSize"))(
        c, state, ctypes.byref(size))
    getattr(lib, prefix + ("FreeFMUstate" if fmi == 2 else "FreeFMUState"))(c, ctypes.byref(state))
    fmu.freeInstance()
    observed["log"] = log
    print(json.dumps(observed))
""")


# Instantiations on two threads, each slow (SHIM_PROBE_DELAY), then one by a thread that holds the
# GIL (ctypes.PyDLL) while another thread is inside its instantiation.
_THREADS = textwrap.dedent("""
    import ctypes, json, pathlib, sys, threading, time
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions
    from fmpy.fmi3 import FMU3Slave
    folder, token, fmi, binary, k, u, y = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4], *map(int, sys.argv[5:])
    kind = FMU2Slave if fmi == 2 else FMU3Slave

    def make(name):
        return kind(guid=token, unzipDirectory=folder, modelIdentifier="ShimProbe", instanceName=name)

    def output(fmu, gain):
        if fmi == 2:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.setReal([k], [gain])
            fmu.exitInitializationMode()
            fmu.setReal([u], [1.0])
            fmu.doStep(0.0, 0.5)
            return fmu.getReal([y])[0]
        fmu.enterInitializationMode(startTime=0.0)
        fmu.setFloat64([k], [gain])
        fmu.exitInitializationMode()
        fmu.setFloat64([u], [1.0])
        fmu.doStep(0.0, 0.5)
        return fmu.getFloat64([y])[0]

    warm = make("warm")    # the library loaded (once per process) before the threads
    warm.instantiate()
    fmus = [make("a"), make("b")]
    start = time.perf_counter()
    threads = [threading.Thread(target=fmu.instantiate) for fmu in fmus]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    elapsed = time.perf_counter() - start
    values = [output(fmu, gain) for fmu, gain in zip(fmus, (3.0, 5.0))]

    other = make("c")
    thread = threading.Thread(target=other.instantiate)
    thread.start()
    time.sleep(0.3)        # inside its instantiation now (it sleeps for a second)
    held = ctypes.PyDLL(binary)
    if fmi == 2:
        held.fmi2Instantiate.restype = ctypes.c_void_p
        held.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                         ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
        callbacks = warm.callbacks
        c = held.fmi2Instantiate(b"held", 1, token.encode(), pathlib.Path(folder, "resources").as_uri().encode(),
                                 ctypes.addressof(callbacks), 0, 0)
    else:
        held.fmi3InstantiateCoSimulation.restype = ctypes.c_void_p
        held.fmi3InstantiateCoSimulation.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p] + \\
            [ctypes.c_bool] * 4 + [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        c = held.fmi3InstantiateCoSimulation(b"held", token.encode(), (folder + "/resources/").encode(), False,
                                             False, False, False, None, 0, None, None, None)
    thread.join()
    print(json.dumps({"elapsed": elapsed, "values": values, "held": bool(c), "other": bool(other.component)}))
""")


def test_two_threads_instantiate_side_by_side_and_one_may_hold_the_gil(probe):
    """The instance being created is thread-local (it was a global under a mutex held through the
    whole Python instantiation: instantiations took turns, and a thread holding the GIL while it
    instantiated waited for that mutex while its holder waited for the GIL: a deadlock)."""
    vr = probe.vr
    done = _run(_THREADS, probe.folder, probe.token, probe.fmi, probe.binary, vr["k"], vr["u"], vr["y"],
                env={"SHIM_PROBE_DELAY": "1.0"}, timeout=30)
    assert done.returncode == 0, done.stderr
    observed = json.loads(done.stdout.splitlines()[-1])
    assert observed["elapsed"] < 1.8, observed        # one second each, side by side
    assert observed["values"] == [3.0, 5.0]           # each instance serves its own values
    assert observed["held"] and observed["other"]
