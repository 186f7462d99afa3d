"""The modelDescription.xml of an adapter class, from its table and class attributes alone.

Units with their SI base units, legal causality/variability/initial, the true dependencies of
every output (``depends_on``), InitialUnknowns, the default experiment and the capability flags
that :class:`~fmus.runtime.slave.AdapterSlave` implements. The GUID is a hash of the rest of the
description, so an unchanged interface gives the same file, and no generation date is written.
"""
from __future__ import annotations

import hashlib
import uuid
from xml.etree.ElementTree import Element, SubElement, tostring

from pythonfmu import __version__ as PYTHONFMU_VERSION

from .variables import BASE_UNITS, BOOLEAN, EXACT, INPUT, INTEGER, OUTPUT, PARAMETER, REAL, base_unit

__all__ = ["model_description", "CAPABILITIES"]

_FMI_TYPES = {REAL: "Real", INTEGER: "Integer", BOOLEAN: "Boolean"}

#: The CoSimulation capability flags: what the adapter base implements, not build options.
CAPABILITIES = {
    "needsExecutionTool": "true",  # a Python interpreter with the requirements
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false",
    "maxOutputDerivativeOrder": "0",
    "canRunAsynchronuously": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "false",
    "providesDirectionalDerivative": "false",
}


def _real(x: float) -> str:
    """A double as text that reads back bit for bit."""
    return repr(float(x))


def _header(cls) -> Element:
    attrib = {"fmiVersion": "2.0", "modelName": cls.model_identifier, "guid": ""}
    for key in ("description", "author", "version", "copyright", "license"):
        value = getattr(cls, key, None)
        if value:
            attrib[key] = " ".join(str(value).split())
    attrib["generationTool"] = f"fmus.runtime on PythonFMU {PYTHONFMU_VERSION}"
    attrib["variableNamingConvention"] = "structured"
    root = Element("fmiModelDescription", attrib)
    SubElement(root, "CoSimulation", {"modelIdentifier": cls.model_identifier, **CAPABILITIES})
    return root


def _units(root: Element, table) -> None:
    units = sorted({v.unit for v in table.variables if v.type == REAL})
    if units:
        definitions = SubElement(root, "UnitDefinitions")
        for unit in units:
            node = SubElement(definitions, "Unit", {"name": unit})
            exponents = base_unit(unit)
            SubElement(node, "BaseUnit", {b: str(exponents[b]) for b in BASE_UNITS if b in exponents})


def _experiment(root: Element, experiment) -> None:
    if experiment is None:
        return
    attrib = {}
    for key, value in (("startTime", experiment.start_time), ("stopTime", experiment.stop_time),
                       ("tolerance", experiment.tolerance), ("stepSize", experiment.step_size)):
        if value is not None:
            attrib[key] = _real(value)
    SubElement(root, "DefaultExperiment", attrib)


def _variables(root: Element, table) -> None:
    model_variables = SubElement(root, "ModelVariables")
    for vr, v in enumerate(table.variables):
        attrib = {"name": v.name, "valueReference": str(vr), "description": v.description,
                  "causality": v.causality, "variability": v.variability}
        if v.causality != INPUT:
            attrib["initial"] = v.initial
        node = SubElement(model_variables, "ScalarVariable", attrib)
        typed = {}
        if v.type == REAL:
            typed["unit"] = v.unit
        for key in ("min", "max", "start"):
            value = getattr(v, key)
            if value is not None:
                typed[key] = (_real(value) if v.type == REAL else
                              str(value).lower() if v.type == BOOLEAN else str(int(value)))
        SubElement(node, _FMI_TYPES[v.type], typed)


def _structure(root: Element, table) -> None:
    structure = SubElement(root, "ModelStructure")
    index = {v.name: vr + 1 for vr, v in enumerate(table.variables)}  # ModelStructure indices are 1-based
    outputs = [v for v in table.variables if v.causality == OUTPUT]
    parameters = [index[v.name] for v in table.variables if v.causality == PARAMETER and v.initial == EXACT]
    if not outputs:
        return
    node = SubElement(structure, "Outputs")
    for v in outputs:
        deps = sorted(index[d] for d in v.depends_on)
        SubElement(node, "Unknown", {"index": str(index[v.name]), "dependencies": " ".join(map(str, deps))})
    initial_unknowns = [v for v in outputs if v.initial != EXACT]
    if initial_unknowns:
        node = SubElement(structure, "InitialUnknowns")
        for v in initial_unknowns:
            # In Initialization Mode an output may depend on every parameter and on the inputs
            # it depends on directly (never on the other inputs).
            deps = sorted(set(parameters) | {index[d] for d in v.depends_on})
            SubElement(node, "Unknown", {"index": str(index[v.name]), "dependencies": " ".join(map(str, deps))})


def model_description(cls) -> Element:
    """The complete modelDescription.xml of the adapter class ``cls`` as an element tree."""
    table = cls.table
    root = _header(cls)
    _units(root, table)
    if cls.log_categories:
        categories = SubElement(root, "LogCategories")
        for name, text in cls.log_categories.items():
            SubElement(categories, "Category", {"name": name, "description": text})
    _experiment(root, cls.default_experiment)
    _variables(root, table)
    _structure(root, table)
    digest = hashlib.sha256(tostring(root, encoding="utf-8")).digest()
    root.set("guid", "{" + str(uuid.UUID(bytes=digest[:16], version=5)) + "}")
    return root
