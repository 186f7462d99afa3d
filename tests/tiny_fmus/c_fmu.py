"""Build TinyLinear, an FMI 2.0 co-simulation FMU written in C (``c/tiny_linear.c``).

x' = a x + b u, y = c x + d u, integrated exactly over each step with u held; it asks to end
the simulation at ``stop_at``. The master's tests use it as a non-Python FMU: a shared library
with its own state machine, FMU state and log, and a modelDescription.xml written here.

Value references (= ModelVariables order, index - 1)::

    0 a  1 b  2 c  3 d  4 x0  5 stop_at   parameters, fixed, initial exact
    6 u                                   input
    7 y = c x + d u                       output, depends on u (feedthrough: d may be != 0)
    8 x                                   output, no feedthrough (dependencies="")
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

import fmpy

__all__ = ["SOURCE", "VARIABLES", "build_c_fmu", "c_compiler", "compile_command", "package_c_fmu", "require_c_compiler"]

SOURCE = Path(__file__).parent / "c" / "tiny_linear.c"
FMI2_HEADERS = Path(fmpy.__file__).parent / "c-code"

#: name -> (causality, start or None, description), in value-reference order.
VARIABLES = {
    "a": ("parameter", -1.0, "x' = a x + b u"),
    "b": ("parameter", 1.0, "input gain"),
    "c": ("parameter", 1.0, "y = c x + d u"),
    "d": ("parameter", 0.0, "direct feedthrough from u to y"),
    "x0": ("parameter", 0.0, "x(t0)"),
    "stop_at": ("parameter", 1e300, "the FMU requests the end of the simulation at this time"),
    "u": ("input", 0.0, "input, held over each step"),
    "y": ("output", None, "c x + d u"),
    "x": ("output", None, "state"),
}
#: output -> (Outputs dependencies, InitialUnknowns dependencies)
DEPENDENCIES = {"y": (["u"], ["c", "d", "x0", "u"]), "x": ([], ["x0"])}


def c_compiler() -> str | None:
    """The C compiler: ``$CC`` if set, else gcc or cc on the PATH; None if there is none."""
    for candidate in (os.environ.get("CC"), "gcc", "cc"):
        if candidate:
            path = shutil.which(candidate)
            if path:
                return path
    return None


def require_c_compiler(what: str) -> None:
    """Skip the test that builds ``what`` when there is no C compiler, or fail it when ``CI`` is set."""
    from external import require_or_skip

    if c_compiler() is None:
        require_or_skip(f"no C compiler found (install gcc or set CC) to build {what}")


def compile_command(compiler: str, library: Path, guid: str) -> list[str]:
    """The command that compiles ``tiny_linear.c`` into ``library``."""
    return [compiler, "-shared", "-fPIC", "-O2", "-Wall", "-fvisibility=hidden", f"-I{FMI2_HEADERS}",
            f'-DMODEL_GUID="{guid}"', str(SOURCE), "-o", str(library), "-lm"]


def build_c_fmu(dest: Path, name: str = "TinyLinear", *, declare_dependencies: bool = True,
                fmi_version: str = "2.0") -> Path:
    """Compile ``tiny_linear.c`` and package it as ``dest/<name>.fmu``; returns that path.

    Parameters
    ----------
    dest : Path
        Output folder (created if needed).
    name : str
        modelName, modelIdentifier and the library's name: a C identifier.
    declare_dependencies : bool
        Write the ``dependencies`` of ModelStructure (y on u, x on nothing). False writes none,
        as some exporters do: FMI 2.0 then reads every output as depending on every input.
    fmi_version : str
        The ``fmiVersion`` attribute; anything but "2.0" makes an FMU the master must reject.

    Raises
    ------
    RuntimeError
        No C compiler, or the compilation failed (with the compiler's output).
    """
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise ValueError(f"the model name {name!r} is not a C identifier")
    compiler = c_compiler()
    if compiler is None:
        raise RuntimeError("no C compiler found (set CC, or install gcc)")
    # the GUID identifies this source with this modelDescription
    key = f"{name}/{declare_dependencies}/{fmi_version}/{hashlib.sha256(SOURCE.read_bytes()).hexdigest()}"
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "tiny_linear:" + key)) + "}"
    xml = model_description(name, guid, declare_dependencies, fmi_version)
    return package_c_fmu(SOURCE, compile_command(compiler, Path("LIBRARY"), guid), name, xml, Path(dest))


def package_c_fmu(source: Path, command: list[str], name: str, xml: bytes, dest: Path) -> Path:
    """Run the compile ``command`` of ``source`` (its output "LIBRARY", replaced by the library's
    path) and package the library with ``xml`` as ``dest/<name>.fmu``; returns that path."""
    dest.mkdir(parents=True, exist_ok=True)
    library = f"binaries/{fmpy.platform}/{name}{fmpy.sharedLibraryExtension}"
    with tempfile.TemporaryDirectory() as tmp:
        built = Path(tmp) / Path(library).name
        command = [str(built) if part == "LIBRARY" else part for part in command]
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise RuntimeError(f"compiling {source.name} failed:\n{result.stdout}{result.stderr}")
        fmu = dest / f"{name}.fmu"
        with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("modelDescription.xml", xml)
            archive.write(built, library)
    return fmu


def model_description(name: str, guid: str, declare_dependencies: bool = True, fmi_version: str = "2.0") -> bytes:
    """The modelDescription.xml of the FMU compiled with ``guid``."""
    root = Element("fmiModelDescription", fmiVersion=fmi_version, modelName=name, guid=guid,
                   description="First-order linear element x' = a x + b u, y = c x + d u, written in C",
                   generationTool="tests/tiny_fmus/c_fmu.py", variableNamingConvention="flat",
                   numberOfEventIndicators="0")
    SubElement(root, "CoSimulation", modelIdentifier=name, canHandleVariableCommunicationStepSize="true",
               canGetAndSetFMUstate="true", canSerializeFMUstate="true")
    categories = SubElement(root, "LogCategories")
    SubElement(categories, "Category", name="logStatusError", description="errors, discards (always logged)")
    SubElement(categories, "Category", name="logAll", description="calls, when logging is on")
    variables = SubElement(root, "ModelVariables")
    for vr, (variable, (causality, start, description)) in enumerate(VARIABLES.items()):
        attrib = {"name": variable, "valueReference": str(vr), "description": description,
                  "causality": causality,
                  "variability": "fixed" if causality == "parameter" else "continuous"}
        if causality == "parameter":
            attrib["initial"] = "exact"
        real = SubElement(SubElement(variables, "ScalarVariable", attrib), "Real")
        if start is not None:
            real.set("start", repr(start))
    index = {variable: str(i + 1) for i, variable in enumerate(VARIABLES)}
    structure = SubElement(root, "ModelStructure")
    for element, which in (("Outputs", 0), ("InitialUnknowns", 1)):
        unknowns = SubElement(structure, element)
        for output, dependencies in DEPENDENCIES.items():
            unknown = SubElement(unknowns, "Unknown", index=index[output])
            if declare_dependencies:
                unknown.set("dependencies", " ".join(index[d] for d in dependencies[which]))
    indent(root)
    return tostring(root, encoding="utf-8", xml_declaration=True)


def coupled_pair(fmu: Path, fast: float = -20.0, slow: float = -0.5):
    """Two TinyLinear coupled through their states, p.u = q.x and q.u = p.x: in continuous time
    x' = M x with M = [[fast, 1], [1, slow]] and x(0) = (1, 0), so x(t) = expm(M t) x(0).

    Returns the System, M and x(0): a coupled test system with an analytic solution (the
    co-simulation, holding each input over a step, approaches it to first order in h)."""
    import numpy as np

    from orchestration.master import System

    system = System("coupled_pair")
    system.add_instance("p", fmu)
    system.add_instance("q", fmu)
    for name, value in {"a": fast, "b": 1.0, "x0": 1.0}.items():
        system.set_start(f"p.{name}", value)
    for name, value in {"a": slow, "b": 1.0, "x0": 0.0}.items():
        system.set_start(f"q.{name}", value)
    system.connect("q.x", "p.u")
    system.connect("p.x", "q.u")
    return system, np.array([[fast, 1.0], [1.0, slow]]), np.array([1.0, 0.0])


def state_feedback(fmu: Path, feedthrough: bool = True):
    """Two TinyLinear in a feedback loop through x: p.u = q.x, q.u = p.x, and q.y = q.x + q.u
    (q.d = 1). x has no feedthrough, whatever the FMU declares; ``feedthrough=False`` states so
    (System.add_instance)."""
    from orchestration.master import System

    system = System("state_feedback")
    for name in ("p", "q"):
        system.add_instance(name, fmu, feedthrough=feedthrough)
    for name, value in {"a": -1.0, "b": 0.5, "x0": 1.0}.items():
        system.set_start(f"p.{name}", value)
    for name, value in {"a": -0.3, "b": -2.0, "x0": 0.0, "d": 1.0}.items():
        system.set_start(f"q.{name}", value)
    system.connect("q.x", "p.u")
    system.connect("p.x", "q.u")
    return system
