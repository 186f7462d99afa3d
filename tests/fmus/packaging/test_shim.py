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

from external import skip_without_compiler
from fmus.packaging.builder import build_fmu
from fmus.packaging.native import compiler
from fmus.packaging.shim import (CORE_UNITS, SHIM_FOLDER, VERSION_UNITS, Declared, PythonBinding, canonical_python,
                                 compile_shim, python_binding)

HERE = Path(__file__).resolve().parent
PROBE = HERE / "shim_probe.py"
MODEL = "ShimProbe"
PLATFORMS = {2: "linux64", 3: "x86_64-linux"}
OTHER_PYTHON = Path(sys.base_prefix).parent / "3.12.1" / "bin" / "python3.12"   # pyenv's, if there

pytestmark = pytest.mark.skipif(python_binding() is None, reason="the shim needs a shared libpython with its headers")


@pytest.fixture(autouse=True)
def _a_compiler():
    if compiler() is None:
        skip_without_compiler("the shim needs a C compiler")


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


# ---------------------------------------------------------------- a host without Python

C_HOST = r"""
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
typedef void (*logger_t)(void *, const char *, int, const char *, const char *, ...);
typedef struct { logger_t logger; void *allocate, *free, *step_finished, *environment; } Callbacks;
typedef void *(*instantiate_t)(const char *, int, const char *, const char *, const Callbacks *, int, int);
typedef int (*setup_t)(void *, int, double, double, int, double);
typedef int (*call_t)(void *);
typedef int (*reals_t)(void *, const unsigned *, size_t, double *);
typedef int (*step_t)(void *, double, double, int);
static void logger(void *env, const char *name, int status, const char *category, const char *message, ...)
{
    va_list args;
    (void)env, (void)name, (void)category;
    va_start(args, message);
    printf("[%d] ", status);
    vprintf(message, args);
    printf("\n");
    va_end(args);
}
#define F(type, name) ((type)dlsym(lib, name))
int main(int argc, char **argv)   /* FMU binary, GUID, resources URI, loggingOn, vr of u, vr of y */
{
    void *lib = argc == 7 ? dlopen(argv[1], RTLD_NOW | RTLD_LOCAL) : NULL, *c;
    Callbacks callbacks = {logger, (void *)calloc, (void *)free, NULL, NULL};
    unsigned u, y;
    double two = 2.0, value = 0.0;
    if (!lib)
        return 10;
    u = (unsigned)atoi(argv[5]);
    y = (unsigned)atoi(argv[6]);
    c = F(instantiate_t, "fmi2Instantiate")("c", 1, argv[2], argv[3], &callbacks, 0, atoi(argv[4]));
    if (!c) {
        printf("no instance\n");
        return 0;
    }
    if (F(setup_t, "fmi2SetupExperiment")(c, 0, 0.0, 0.0, 0, 0.0) || F(call_t, "fmi2EnterInitializationMode")(c) ||
        F(call_t, "fmi2ExitInitializationMode")(c) || F(reals_t, "fmi2SetReal")(c, &u, 1, &two) ||
        F(step_t, "fmi2DoStep")(c, 0.0, 0.5, 1) || F(reals_t, "fmi2GetReal")(c, &y, 1, &value) ||
        F(call_t, "fmi2Terminate")(c))
        return 12;
    F(void (*)(void *), "fmi2FreeInstance")(c);
    printf("y=%g\n", value);
    return 0;
}
"""


@pytest.fixture(scope="module")
def c_host(tmp_path_factory) -> Path:
    """An FMI 2.0 host in C (no Python in its process): instantiate, u = 2, one step, print y."""
    folder = tmp_path_factory.mktemp("c_host")
    (folder / "host.c").write_text(C_HOST)
    subprocess.run([*compiler().split(), "-Wall", "-Wextra", "-Werror", "-o", str(folder / "host"),
                    str(folder / "host.c"), "-ldl"], check=True, capture_output=True)
    return folder / "host"


@pytest.fixture(scope="module")
def probe2(tmp_path_factory) -> SimpleNamespace:
    folder = tmp_path_factory.mktemp("shim_probe_c_host")
    return _unzipped(build_fmu(PROBE, folder / "built"), folder / "unzipped", 2)


@pytest.fixture(scope="module")
def other_venv(tmp_path_factory) -> Path:
    """A second virtual environment of the base interpreter, with nothing installed (the probe
    needs nothing but what it embeds): its ``bin/python3.X``."""
    folder = tmp_path_factory.mktemp("other venv")
    base = Path(sys.base_prefix, "bin", f"python{sys.version_info[0]}.{sys.version_info[1]}")
    subprocess.run([str(base), "-m", "venv", "--without-pip", str(folder / "env")], check=True, capture_output=True,
                   timeout=120)
    return folder / "env" / "bin" / base.name


def _host_run(c_host: Path, fmu: SimpleNamespace, logging_on: bool = False, **environment) -> subprocess.CompletedProcess:
    """The C host on `fmu`, in a process with only PATH and `environment` (no PYTHON* variables)."""
    return subprocess.run([str(c_host), str(fmu.binary), fmu.token, (fmu.folder / "resources").as_uri(),
                           str(int(logging_on)), str(fmu.vr["u"]), str(fmu.vr["y"])],
                          env={"PATH": "/usr/bin:/bin", **environment}, capture_output=True, text=True, timeout=120)


def _bound(probe2: SimpleNamespace, folder: Path, **binding) -> SimpleNamespace:
    """The probe with a shim bound to another Python than the build's (`binding`: PythonBinding's
    fields that differ)."""
    shim = compile_shim(probe2.declared, dataclasses.replace(python_binding(), **binding))
    return _copy(probe2, folder, shim)


def test_a_host_without_python_starts_the_build_s(c_host, probe2, tmp_path):
    report = tmp_path / "python.txt"
    done = _host_run(c_host, probe2, SHIM_PROBE_REPORT=str(report))
    assert (done.returncode, done.stdout, done.stderr) == (0, "y=4\n", "")
    assert report.read_text().split("\n")[0] == sys.prefix      # the build's environment


def test_fmus_python_names_the_python_to_start(c_host, probe2, other_venv, tmp_path):
    """A Python of the same version elsewhere (another virtual environment here): its libpython is
    found from its layout (pyvenv.cfg's home), its environment is the FMU's (sys.prefix)."""
    gone = tmp_path / "gone-venv" / "bin" / "python3"
    fmu = _bound(probe2, tmp_path / "gone", executable=str(gone))
    done = _host_run(c_host, fmu)
    message = f"fmus shim: the Python environment this FMU was built with is gone: {gone} is not an executable"
    assert done.stdout.startswith(f"[4] {message}") and "no instance" in done.stdout
    assert message in done.stderr                              # also there: some hosts show no log
    report = tmp_path / "python.txt"
    done = _host_run(c_host, fmu, FMUS_PYTHON=str(other_venv), SHIM_PROBE_REPORT=str(report))
    assert (done.returncode, done.stdout, done.stderr) == (0, "y=4\n", "")
    prefix, executable = report.read_text().split("\n")[:2]
    assert (prefix, executable) == (str(other_venv.parents[1]), str(other_venv))
    # the same interpreter named by a symbolic link elsewhere: the same environment
    link = tmp_path / "link"
    link.symlink_to(other_venv.parent, target_is_directory=True)
    done = _host_run(c_host, fmu, FMUS_PYTHON=str(link / other_venv.name), SHIM_PROBE_REPORT=str(report))
    assert (done.returncode, done.stdout) == (0, "y=4\n"), done.stderr


def _failure(c_host, fmu, **environment) -> str:
    """The message of a host without Python that could not start one: the same on stderr and in
    the log (loggingOn false), and no instance."""
    done = _host_run(c_host, fmu, **environment)
    assert done.returncode == 0 and done.stdout.endswith("no instance\n"), (done.stdout, done.stderr)
    logged = done.stdout.splitlines()[0]
    assert logged.startswith("[4] fmus shim: ") and logged[4:] in done.stderr, (done.stdout, done.stderr)
    return logged[4:]


def test_every_failure_to_start_python_is_a_message_logging_on_or_not(c_host, probe2, other_venv, tmp_path):
    assert "FMUS_PYTHON=/no/python3 is not an executable" in _failure(c_host, probe2, FMUS_PYTHON="/no/python3")
    assert "FMUS_PYTHON=bin/python3 is not an absolute path" in _failure(c_host, probe2, FMUS_PYTHON="bin/python3")
    missing = tmp_path / "lib" / "libpython3.so.1.0"
    assert (f"cannot load the Python library this FMU was built with: {missing}: cannot open shared object file"
            in _failure(c_host, _bound(probe2, tmp_path / "nolib", libpython=str(missing))))
    assert (f"cannot load the Python library {missing} (FMUS_LIBPYTHON={missing})"
            in _failure(c_host, probe2, FMUS_LIBPYTHON=str(missing)))
    other_home = Path(sys.base_prefix).parent / "elsewhere"
    assert (f"PYTHONHOME={other_home} is not the installation of the Python this FMU starts "
            f"({python_binding().executable}, installed in {os.path.realpath(sys.base_prefix)})"
            in _failure(c_host, probe2, PYTHONHOME=str(other_home)))
    assert _host_run(c_host, probe2, PYTHONHOME=sys.base_prefix).stdout == "y=4\n"   # its own: fine
    # a venv without its base
    broken = tmp_path / "broken" / "bin" / "python3"
    broken.parent.mkdir(parents=True)
    broken.symlink_to(other_venv)
    (broken.parents[1] / "pyvenv.cfg").write_text(f"home = {tmp_path / 'nowhere' / 'bin'}\n")
    assert (f"FMUS_PYTHON={broken}: its installation {tmp_path / 'nowhere'} has no "
            f"{Path(python_binding().libpython).name} in lib/" in _failure(c_host, probe2, FMUS_PYTHON=str(broken)))
    # the slave cannot be created (pythonfmu says why only with loggingOn): the shim says so anyway
    done = _host_run(c_host, probe2, SHIM_PROBE_FAIL="1")
    assert ("[3] fmi2Instantiate of 'c': pythonfmu could not create the Python slave (instantiate with "
            "loggingOn for pythonfmu's messages)") in done.stdout


@pytest.mark.skipif(not OTHER_PYTHON.is_file(), reason=f"no other Python version here ({OTHER_PYTHON})")
def test_a_python_of_another_version_is_refused_with_a_message(c_host, probe2):
    version = f"{sys.version_info[0]}.{sys.version_info[1]}"
    assert (f"FMUS_PYTHON={OTHER_PYTHON}: its installation {OTHER_PYTHON.parents[1]} has no "
            f"{Path(python_binding().libpython).name} in lib/: it must be a Python {version} built with "
            f"--enable-shared") in _failure(c_host, probe2, FMUS_PYTHON=str(OTHER_PYTHON))
    library = next((OTHER_PYTHON.parents[1] / "lib").glob("libpython3.*.so.1.0"))
    assert (f"{library} (FMUS_LIBPYTHON={library}) is Python 3.12.1, but this FMU was built for Python {version}"
            in _failure(c_host, probe2, FMUS_LIBPYTHON=str(library)))


# ---------------------------------------------------------------- the same bytes

def test_the_interpreter_s_spellings_give_the_same_fmu(tmp_path):
    """``python -m ...`` runs sys.prefix/bin/python, a console script bin/python3: one environment,
    one FMU (the shim names the interpreter as canonical_python does)."""
    spellings = [Path(sys.prefix, "bin", name) for name in ("python", "python3")]
    spellings = [path for path in spellings if path.is_file()]
    assert len(spellings) == 2, "this environment has no python and python3 to compare"
    script = ("import sys; from fmus.packaging.builder import build_fmu; from fmus.packaging.shim import "
              "canonical_python; print(sys.executable, canonical_python()); build_fmu(sys.argv[1], sys.argv[2])")
    built, named = [], set()
    for i, python in enumerate(spellings):
        done = subprocess.run([str(python), "-c", script, str(PROBE), str(tmp_path / str(i))], capture_output=True,
                              text=True, timeout=300, env={**os.environ, "PYTHONPATH": str(HERE.parents[2])})
        assert done.returncode == 0, done.stderr
        executable, canonical = done.stdout.split()
        assert executable == str(python)
        named.add(canonical)
        built.append((tmp_path / str(i) / f"{MODEL}.fmu").read_bytes())
    assert named == {canonical_python()} and built[0] == built[1]
