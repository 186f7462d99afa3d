"""Build Faulty, an FMI 2.0 co-simulation FMU written in C (``c/faulty.c``) that misbehaves on request.

Its output ``y`` is the time its last step reached; the first step that reaches ``fault_time``
does what ``fault`` says (:data:`FAULTS`): segfault, busy loop, abort, exit(0), stack overflow
or a huge log message. The reliability tests run it in a master's process and out of it.

Value references::

    Real    0 fault_time (parameter)   1 y (output, no dependencies)
    Integer 0 fault (parameter)
"""

from __future__ import annotations

import hashlib
import uuid
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from .c_fmu import FMI2_HEADERS, c_compiler, package_c_fmu

__all__ = ["FAULTS", "SOURCE", "build_faulty_fmu"]

SOURCE = Path(__file__).parent / "c" / "faulty.c"
#: The values of the parameter ``fault``.
FAULTS = {"none": 0, "segfault": 1, "busy loop": 2, "abort": 3, "exit": 4, "stack overflow": 5, "huge message": 6}


def build_faulty_fmu(dest: Path, name: str = "Faulty") -> Path:
    """Compile ``faulty.c`` and package it as ``dest/<name>.fmu``; returns that path
    (RuntimeError without a C compiler or when the compilation fails)."""
    compiler = c_compiler()
    if compiler is None:
        raise RuntimeError("no C compiler found (set CC, or install gcc)")
    digest = hashlib.sha256(SOURCE.read_bytes()).hexdigest()
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"faulty:{name}/{digest}")) + "}"
    # -O0: the fault's code stays as written (no loop or recursion the optimizer may reason away)
    command = [compiler, "-shared", "-fPIC", "-O0", "-Wall", "-fvisibility=hidden", f"-I{FMI2_HEADERS}",
               f'-DMODEL_GUID="{guid}"', str(SOURCE), "-o", "LIBRARY"]
    return package_c_fmu(SOURCE, command, name, _model_description(name, guid), Path(dest))


def _model_description(name: str, guid: str) -> bytes:
    root = Element("fmiModelDescription", fmiVersion="2.0", modelName=name, guid=guid,
                   description="An FMU that misbehaves on request (fault, at fault_time)",
                   generationTool="tests/tiny_fmus/faulty_fmu.py", variableNamingConvention="flat",
                   numberOfEventIndicators="0")
    SubElement(root, "CoSimulation", modelIdentifier=name, canHandleVariableCommunicationStepSize="true")
    variables = SubElement(root, "ModelVariables")
    for variable, vr, kind, causality, start in (("fault_time", 0, "Real", "parameter", "0.5"),
                                                 ("y", 1, "Real", "output", None),
                                                 ("fault", 0, "Integer", "parameter", "0")):
        attrib = {"name": variable, "valueReference": str(vr), "causality": causality,
                  "variability": "fixed" if causality == "parameter" else "continuous"}
        if causality == "parameter":
            attrib["initial"] = "exact"
        element = SubElement(SubElement(variables, "ScalarVariable", attrib), kind)
        if start is not None:
            element.set("start", start)
    structure = SubElement(root, "ModelStructure")
    SubElement(SubElement(structure, "Outputs"), "Unknown", index="2", dependencies="")
    SubElement(SubElement(structure, "InitialUnknowns"), "Unknown", index="2", dependencies="")
    indent(root)
    return tostring(root, encoding="utf-8", xml_declaration=True)
