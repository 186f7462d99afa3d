"""The modelDescription.xml of an adapter class, from its table and class attributes alone.

Units with their SI base units, legal causality/variability/initial, the true dependencies of
every output (``depends_on``), InitialUnknowns, the default experiment and the capability flags
that :class:`~fmus.runtime.slave.AdapterSlave` implements. The GUID (FMI 3.0: the
instantiationToken) is a hash of the rest of the description, so an unchanged interface gives
the same file, and no generation date is written.

One table, two writers: FMI 2.0 (``ScalarVariable`` with a typed child, ModelStructure by
1-based index) and FMI 3.0 (``Float64``/``Int32``/``Boolean`` elements, the ``independent``
time variable after the table's variables, ModelStructure by value reference). The variable
names, value references, units and dependencies are the same in both.

Two runtimes, one writer: the pythonfmu build (``runtime="python"``) and the standalone C build
(``runtime="c"``, fmus/c/standalone) differ only where the runtime does: the standalone FMU needs
no execution tool, can serialize its FMU state, names its own generation tool, and an FMI 2.0
one lists its C sources in ``<SourceFiles>`` (FMI 3.0: ``sources/buildDescription.xml``).
"""
from __future__ import annotations

import hashlib
import uuid
from xml.etree.ElementTree import Element, SubElement, tostring

from pythonfmu import __version__ as PYTHONFMU_VERSION

from .variables import BASE_UNITS, BOOLEAN, EXACT, INPUT, INTEGER, OUTPUT, PARAMETER, REAL, base_unit

__all__ = ["model_description", "CAPABILITIES", "CAPABILITIES_FMI3", "RUNTIMES", "STANDALONE_TOOL", "TIME"]

_FMI_TYPES = {2: {REAL: "Real", INTEGER: "Integer", BOOLEAN: "Boolean"},
              3: {REAL: "Float64", INTEGER: "Int32", BOOLEAN: "Boolean"}}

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
#: The same capabilities in FMI 3.0's terms (no event mode, no early return, no intermediate update).
CAPABILITIES_FMI3 = {
    "needsExecutionTool": "true",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUState": "true",
    "canSerializeFMUState": "false",
    "providesDirectionalDerivatives": "false",
    "providesAdjointDerivatives": "false",
    "maxOutputDerivativeOrder": "0",
    "providesIntermediateUpdate": "false",
    "mightReturnEarlyFromDoStep": "false",
    "canReturnEarlyAfterIntermediateUpdate": "false",
    "hasEventMode": "false",
    "canHandleVariableCommunicationStepSize": "true",
}
#: What the standalone C build (runtime "c") declares differently, in either version's terms.
_STANDALONE = {"needsExecutionTool": "false", "canSerializeFMUstate": "true", "canSerializeFMUState": "true"}
#: The runtimes a description is written for.
RUNTIMES = ("python", "c")
#: The generation tool of a standalone FMU.
STANDALONE_TOOL = "fmus.runtime with its standalone C layer (fmus/c/standalone)"
#: The name of FMI 3.0's independent variable; its value reference follows the table's.
TIME = "time"


#: The attribute that identifies the description's version of the FMU.
_TOKEN = {2: "guid", 3: "instantiationToken"}


def _real(x: float) -> str:
    """A double as text that reads back bit for bit."""
    return repr(float(x))


def _header(cls, fmi: int, runtime: str, sources) -> Element:
    attrib = {"fmiVersion": f"{fmi}.0", "modelName": cls.model_identifier, _TOKEN[fmi]: ""}
    for key in ("description", "author", "version", "copyright", "license"):
        value = getattr(cls, key, None)
        if value:
            attrib[key] = " ".join(str(value).split())
    attrib["generationTool"] = (STANDALONE_TOOL if runtime == "c" else
                                f"fmus.runtime on PythonFMU {PYTHONFMU_VERSION}" if fmi == 2 else
                                "fmus.runtime on PythonFMU3's export library")
    attrib["variableNamingConvention"] = "structured"
    root = Element("fmiModelDescription", attrib)
    capabilities = CAPABILITIES if fmi == 2 else CAPABILITIES_FMI3
    if runtime == "c":
        capabilities = {key: _STANDALONE.get(key, value) for key, value in capabilities.items()}
    cosimulation = SubElement(root, "CoSimulation", {"modelIdentifier": cls.model_identifier, **capabilities})
    if fmi == 2 and sources:
        files = SubElement(cosimulation, "SourceFiles")
        for name in sources:
            SubElement(files, "File", {"name": name})
    return root


def _units(root: Element, table, fmi: int) -> None:
    units = sorted({v.unit for v in table.variables if v.type == REAL} | ({"s"} if fmi == 3 else set()))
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


def _variables(root: Element, table, fmi: int) -> None:
    model_variables = SubElement(root, "ModelVariables")
    for vr, v in enumerate(table.variables):
        attrib = {"name": v.name, "valueReference": str(vr), "description": v.description,
                  "causality": v.causality, "variability": v.variability}
        if v.causality != INPUT:
            attrib["initial"] = v.initial
        typed = attrib if fmi == 3 else {}
        if v.type == REAL:
            typed["unit"] = v.unit
        for key in ("min", "max", "start"):
            value = getattr(v, key)
            if value is not None:
                typed[key] = (_real(value) if v.type == REAL else
                              str(value).lower() if v.type == BOOLEAN else str(int(value)))
        if fmi == 3:
            SubElement(model_variables, _FMI_TYPES[3][v.type], typed)
        else:
            SubElement(SubElement(model_variables, "ScalarVariable", attrib), _FMI_TYPES[2][v.type], typed)
    if fmi == 3:
        SubElement(model_variables, "Float64", {
            "name": TIME, "valueReference": str(len(table.variables)), "description": "the simulation time",
            "causality": "independent", "variability": "continuous", "unit": "s"})


def _structure(root: Element, table, fmi: int) -> None:
    structure = SubElement(root, "ModelStructure")
    # FMI 2.0 names variables by their 1-based index, FMI 3.0 by value reference
    index = {v.name: vr + (1 if fmi == 2 else 0) for vr, v in enumerate(table.variables)}
    outputs = [v for v in table.variables if v.causality == OUTPUT]
    parameters = [index[v.name] for v in table.variables if v.causality == PARAMETER and v.initial == EXACT]
    if not outputs:
        return
    # FMI 2.0: <Outputs><Unknown index=..>..; FMI 3.0: <Output valueReference=../>..
    outputs_node = SubElement(structure, "Outputs") if fmi == 2 else structure
    key, tag = ("index", "Unknown") if fmi == 2 else ("valueReference", "Output")
    for v in outputs:
        deps = sorted(index[d] for d in v.depends_on)
        SubElement(outputs_node, tag, {key: str(index[v.name]), "dependencies": " ".join(map(str, deps))})
    initial_unknowns = [v for v in outputs if v.initial != EXACT]
    if initial_unknowns:
        node = SubElement(structure, "InitialUnknowns") if fmi == 2 else structure
        tag = "Unknown" if fmi == 2 else "InitialUnknown"
        for v in initial_unknowns:
            # In Initialization Mode an output may depend on every parameter and on the inputs
            # it depends on directly (never on the other inputs).
            deps = sorted(set(parameters) | {index[d] for d in v.depends_on})
            SubElement(node, tag, {key: str(index[v.name]), "dependencies": " ".join(map(str, deps))})


def model_description(cls, fmi: int = 2, runtime: str = "python", sources=()) -> Element:
    """The complete modelDescription.xml of the adapter class ``cls`` as an element tree, for
    FMI 2.0 (``fmi=2``) or FMI 3.0 (``fmi=3``), of its pythonfmu build (``runtime="python"``) or
    its standalone C build (``runtime="c"``; ``sources``: FMI 2.0's ``<SourceFiles>``, the C files
    under ``sources/``)."""
    if fmi not in _TOKEN:
        raise ValueError(f"fmi must be 2 or 3, got {fmi!r}")
    if runtime not in RUNTIMES:
        raise ValueError(f"runtime must be one of {RUNTIMES}, got {runtime!r}")
    table = cls.table
    root = _header(cls, fmi, runtime, sources)
    _units(root, table, fmi)
    if cls.log_categories:
        categories = SubElement(root, "LogCategories")
        for name, text in cls.log_categories.items():
            SubElement(categories, "Category", {"name": name, "description": text.replace("fmi2", f"fmi{fmi}")})
    _experiment(root, cls.default_experiment)
    _variables(root, table, fmi)
    _structure(root, table, fmi)
    digest = hashlib.sha256(tostring(root, encoding="utf-8")).digest()
    root.set(_TOKEN[fmi], "{" + str(uuid.UUID(bytes=digest[:16], version=5)) + "}")
    return root
