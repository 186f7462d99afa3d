"""Helpers of the fmus tests: build the demo FMUs once, run an instance through fmpy.

Not a conftest (tests/conftest.py is shared): the test modules import it by name.
"""
from __future__ import annotations

import atexit
import functools
import hashlib
import math
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
import xml.etree.ElementTree as ET
from ctypes import byref
from pathlib import Path

import fmpy
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, free)
from fmpy.logging import addLoggerProxy

from fmus.packaging.builder import build_fmu

HERE = Path(__file__).resolve().parent
OK, WARNING, DISCARD, ERROR, FATAL = range(5)

DEMOS = {
    "lag": (HERE / "demo_slave.py", HERE / "demolib_v1" / "demolib"),
    "counter": (HERE / "demo_slave_b.py", HERE / "demolib_v2" / "demolib"),
}


def model_description(fmu: Path) -> ET.Element:
    """The parsed modelDescription.xml of an .fmu file."""
    with zipfile.ZipFile(fmu) as archive:
        return ET.fromstring(archive.read("modelDescription.xml"))


def variables_by_name(root: ET.Element) -> dict[str, ET.Element]:
    """The ScalarVariable elements of a modelDescription by name."""
    return {v.get("name"): v for v in root.iter("ScalarVariable")}


def temporary_folder(prefix: str) -> Path:
    """A folder removed when the test process ends."""
    folder = Path(tempfile.mkdtemp(prefix=prefix))
    atexit.register(shutil.rmtree, folder, True)
    return folder


@functools.lru_cache(maxsize=None)
def demo_fmu(name: str = "lag", status_shim: bool = True) -> Path:
    """The demo FMU ``name`` ("lag" or "counter"), built once per test session."""
    module, package = DEMOS[name]
    out = temporary_folder(f"fmus_{name}_{'shim' if status_shim else 'plain'}_")
    return build_fmu(module, out, packages=[package], status_shim=status_shim)


@functools.lru_cache(maxsize=None)
def unzipped(fmu: Path) -> Path:
    """``fmu`` extracted once."""
    return Path(extract(str(fmu), unzipdir=str(temporary_folder("fmus_unzipped_"))))


def status_of(call, *args) -> int:
    """The fmi2Status of an fmpy call (fmpy raises for anything worse than fmi2Warning)."""
    try:
        call(*args)
    except FMICallException as e:
        return e.status
    return OK


class Instance:
    """One FMU instance driven through fmpy's FMU2Slave, with every log message kept.

    ``messages`` holds (status, category, text) as the master's logger callback got them.
    """

    def __init__(self, fmu: Path, name: str = "instance", unzip_dir: Path | None = None):
        self.description = read_model_description(str(fmu))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.messages: list[tuple[int, str, str]] = []
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self._callbacks))  # formats the printf-style message
        self.fmu = FMU2Slave(guid=self.description.guid,
                             unzipDirectory=str(unzip_dir or unzipped(fmu)),
                             modelIdentifier=self.description.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(loggingOn=True, callbacks=self._callbacks)
        self.time = 0.0

    def _log(self, environment, instance, status, category, message):
        self.messages.append((status, (category or b"").decode(), message.decode()))

    def vr(self, name: str) -> int:
        return self.variables[name].valueReference

    def start(self, parameters: dict | None = None, start_time: float = 0.0) -> "Instance":
        """setupExperiment, Initialization Mode with ``parameters`` set, exit."""
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        for name, value in (parameters or {}).items():
            self.set(name, value)
        self.fmu.exitInitializationMode()
        self.time = start_time
        return self

    def set(self, name: str, value) -> None:
        kind = self.variables[name].type
        setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger,
                  "Boolean": self.fmu.setBoolean}[kind]
        setter([self.vr(name)], [value])

    def get(self, name: str):
        kind = self.variables[name].type
        getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                  "Boolean": self.fmu.getBoolean}[kind]
        value = getter([self.vr(name)])[0]
        return bool(value) if kind == "Boolean" else value

    def outputs(self) -> list:
        """Every output, as a list (Real values as exact hex strings, for bitwise comparison)."""
        result = []
        for v in self.description.modelVariables:
            if v.causality == "output":
                value = self.get(v.name)
                result.append(value.hex() if isinstance(value, float) else value)
        return result

    def step(self, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def log_text(self, at_least: int = ERROR) -> str:
        """All messages with at least status ``at_least``, one per line."""
        return "\n".join(text for status, _, text in self.messages if status >= at_least)

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def exact_lag(t: float, u: float, x0: float = 0.5, k: float = 2.0) -> float:
    """The demo lag's exact solution for a constant u."""
    return u + (x0 - u) * math.exp(-k * t)


# Modules that must not be importable where an FMU proves to be self-contained.
PROJECT_MODULES = ("fmus", "plant", "controller", "orchestration", "pythonfmu", "demolib", "demo_slave")

_FRESH_PRELUDE = f"""
import importlib.util
for _name in {PROJECT_MODULES!r}:
    assert importlib.util.find_spec(_name) is None, _name + " is importable: not a fresh environment"
"""


def fresh_venv(cache_dir: Path, requirements: str) -> Path:
    """The python of a virtual environment with only fmpy and ``requirements`` installed.

    Kept in ``cache_dir`` (pytest's cache) under a key of the Python version, fmpy's version
    and the requirements: made once (about 15 s here), then reused.
    """
    key = hashlib.sha256(f"{sys.version}|fmpy=={fmpy.__version__}|{requirements}".encode()).hexdigest()[:16]
    venv = cache_dir / key
    python = venv / "bin" / "python"
    if not (venv / "complete").is_file():
        subprocess.run([sys.executable, "-m", "venv", "--clear", str(venv)], check=True, timeout=300)
        (venv / "requirements.txt").write_text(requirements)
        subprocess.run([str(python), "-m", "pip", "install", "--quiet", f"fmpy=={fmpy.__version__}",
                        "-r", str(venv / "requirements.txt")],
                       check=True, timeout=1200, capture_output=True)
        (venv / "complete").write_text("ok\n")
    return python


def run_in_fresh_venv(fmu: Path, script: str, cache_dir: Path, work_dir: Path) -> str:
    """Run ``script`` (argv[1] is the FMU's path) in a fresh environment made from the FMU's
    own resources/requirements.txt, isolated (python -I) from this project; its stdout.

    The script first asserts that none of :data:`PROJECT_MODULES` can be imported there.
    """
    with zipfile.ZipFile(fmu) as archive:
        requirements = archive.read("resources/requirements.txt").decode()
    python = fresh_venv(cache_dir, requirements)
    path = work_dir / "run_in_fresh_venv.py"
    path.write_text(_FRESH_PRELUDE + script)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    result = subprocess.run([str(python), "-I", str(path), str(fmu)], cwd=work_dir, env=env,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout
