"""Write systems as SSP 1.0 System Structure Descriptions (.ssd) and archives (.ssp).

The subset and its form are described in :mod:`.ssp`, which reads them back. Archives written
here are reproducible (sorted entries, fixed dates): the same system gives the same bytes.
"""

from __future__ import annotations

import io
import os
import zipfile
from pathlib import Path, PurePosixPath
from xml.etree import ElementTree as ET

from .errors import SSPError
from .refs import VariableRef
from .results import write_atomically
from .ssp import DEPENDENCIES_ANNOTATION, FMU_TYPE, OMS, OMS_ANNOTATION, PARAMETER_SET, SSC, SSD, SSD_NAME, SSV
from .system import Component, System
from .values import format_text, item_name, ssp_type

__all__ = ["build_ssd", "write_ssd", "write_ssp"]

_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def build_ssd(system: System, sources: dict[str, str],
              default_experiment: tuple[float, float] | None = None,
              step_size: float | None = None) -> ET.ElementTree:
    """The SSD document of ``system``; ``sources`` maps each instance to its component source,
    ``default_experiment`` is an optional (start time, stop time), ``step_size`` an optional
    communication step for the system's OpenModelica annotation (:func:`write_ssp`)."""
    root = ET.Element(f"{{{SSD}}}SystemStructureDescription", {"version": "1.0", "name": system.name})
    element = ET.SubElement(root, f"{{{SSD}}}System", {"name": system.name})
    elements = ET.SubElement(element, f"{{{SSD}}}Elements")
    starts = system.start_values
    enumerations: dict[tuple, str] = {}  # (FMU type name, items) -> its unique name in the SSD
    for component in system.components():
        node = ET.SubElement(
            elements,
            f"{{{SSD}}}Component",
            {"name": component.name, "type": FMU_TYPE, "source": sources[component.name]},
        )
        connectors = [
            v for v in component.model_description.modelVariables if v.causality in ("input", "output")
        ]
        if connectors:
            parent = ET.SubElement(node, f"{{{SSD}}}Connectors")
            for variable in connectors:
                connector = ET.SubElement(
                    parent, f"{{{SSD}}}Connector", {"name": variable.name, "kind": variable.causality}
                )
                if variable.type != "Enumeration":
                    ET.SubElement(connector, f"{{{SSC}}}{ssp_type(variable.type)}")
                elif variable.declaredType is not None and variable.declaredType.items:
                    ET.SubElement(connector, f"{{{SSC}}}Enumeration",
                                  {"name": _enumeration_name(enumerations, variable.declaredType)})
        values = [(ref, value) for ref, value in starts.items() if ref.instance == component.name]
        if values:
            bindings = ET.SubElement(node, f"{{{SSD}}}ParameterBindings")
            binding = ET.SubElement(bindings, f"{{{SSD}}}ParameterBinding")
            holder = ET.SubElement(binding, f"{{{SSD}}}ParameterValues")
            parameter_set = ET.SubElement(
                holder, f"{{{SSV}}}ParameterSet", {"version": "1.0", "name": PARAMETER_SET}
            )
            parameters = ET.SubElement(parameter_set, f"{{{SSV}}}Parameters")
            for ref, value in values:
                variable = system.variable(ref)
                kind = variable.type
                # SSV: an Enumeration value is an item name (a number only if the FMU lists no items)
                text = (item_name(variable, value) if kind == "Enumeration" else None) or format_text(kind, value)
                parameter = ET.SubElement(parameters, f"{{{SSV}}}Parameter", {"name": ref.name})
                ET.SubElement(parameter, f"{{{SSV}}}{ssp_type(kind)}", {"value": text})
        annotation = _dependencies_annotation(system, component)
        if annotation is not None:  # the last child of ssd:Component (SSP 1.0 schema)
            ET.SubElement(node, f"{{{SSD}}}Annotations").append(annotation)
    if system.connections:
        connections = ET.SubElement(element, f"{{{SSD}}}Connections")
        for connection in system.connections:
            ET.SubElement(
                connections,
                f"{{{SSD}}}Connection",
                {
                    "startElement": connection.source.instance,
                    "startConnector": connection.source.name,
                    "endElement": connection.target.instance,
                    "endConnector": connection.target.name,
                },
            )
    if step_size is not None:   # the last child of ssd:System (SSP 1.0 schema)
        ET.SubElement(element, f"{{{SSD}}}Annotations").append(_step_size_annotation(step_size))
    if enumerations:  # after ssd:System (SSP 1.0: System, Enumerations, Units, DefaultExperiment, ...)
        definitions = ET.SubElement(root, f"{{{SSD}}}Enumerations")
        for (_, items), name in enumerations.items():
            enumeration = ET.SubElement(definitions, f"{{{SSC}}}Enumeration", {"name": name})
            for item, value in items:
                ET.SubElement(enumeration, f"{{{SSC}}}Item", {"name": item, "value": str(value)})
    if default_experiment is not None:
        # after ssd:System and ssd:Enumerations
        start, stop = default_experiment
        ET.SubElement(root, f"{{{SSD}}}DefaultExperiment", {"startTime": repr(float(start)),
                                                           "stopTime": repr(float(stop))})
    tree = ET.ElementTree(root)
    ET.indent(tree)
    return tree


def _step_size_annotation(step_size: float) -> ET.Element:
    """OpenModelica's annotation of a system run by a fixed-step master at ``step_size``: OMSimulator's
    command line needs it (SSP 1.0 has no place for the step size), the other tools ignore it."""
    annotation = ET.Element(f"{{{SSC}}}Annotation", {"type": OMS_ANNOTATION})
    information = ET.SubElement(ET.SubElement(annotation, f"{{{OMS}}}Annotations"), f"{{{OMS}}}SimulationInformation")
    ET.SubElement(information, f"{{{OMS}}}FixedStepMaster", {"description": "oms-ma", "stepSize": repr(float(step_size))})
    return annotation


def _enumeration_name(enumerations: dict[tuple, str], declared) -> str:
    """The SSD name of an FMU's enumeration type: its own, made unique (``Mode_2``) if another
    FMU's type of the same name has other items."""
    key = (declared.name, tuple((item.name, int(item.value)) for item in declared.items))
    if key not in enumerations:
        taken = set(enumerations.values())
        name, n = declared.name, 1
        while name in taken:
            n += 1
            name = f"{declared.name}_{n}"
        enumerations[key] = name
    return enumerations[key]


def _dependencies_annotation(system: System, component: Component) -> ET.Element | None:
    """The ``ssc:Annotation`` holding the component's feedthrough statements, or None."""
    if component.name in system.without_feedthrough:
        content = ET.Element("Dependencies", {"feedthrough": "false"})
    else:
        declared = system.declared_dependencies
        outputs = [v for v in component.variables_with("output")
                   if VariableRef(component.name, v.name) in declared]
        if not outputs:
            return None
        order = {v.name: i for i, v in enumerate(component.model_description.modelVariables)}
        content = ET.Element("Dependencies")
        for variable in outputs:
            output = ET.SubElement(content, "Output", {"name": variable.name})
            for name in sorted(declared[VariableRef(component.name, variable.name)], key=order.__getitem__):
                ET.SubElement(output, "Input", {"name": name})
    annotation = ET.Element(f"{{{SSC}}}Annotation", {"type": DEPENDENCIES_ANNOTATION})
    annotation.append(content)
    return annotation


def write_ssd(system: System, path: str | os.PathLike, sources: dict[str, str] | None = None) -> None:
    """Write ``system`` as an SSP 1.0 System Structure Description.

    Parameters
    ----------
    system : System
    path : path-like
        The .ssd file to write.
    sources : dict, optional
        Instance -> ``source`` attribute. Default: the FMU's path relative to the .ssd's
        directory (POSIX separators), or a ``file:`` URI if there is no relative path.

    Notes
    -----
    Every input and output becomes a connector, typed by its SSP 1.0 type (an FMI 3.0 Float32
    is an ``ssc:Real``, an Int8 an ``ssc:Integer``; an Enumeration's type defined in the SSD's
    ``ssd:Enumerations``); the start values become one inline ParameterBinding per component
    (Reals in shortest round-trip form, so reading the file back gives the same values;
    Enumerations by item name, Binaries in hexadecimal); the feedthrough statements become the
    component's ``org.dualarm-fsmc.dependencies`` annotation.
    """
    path = Path(path)
    if sources is None:
        sources = {}
        for component in system.components():
            fmu = Path(component.fmu_path).absolute()
            try:
                sources[component.name] = PurePosixPath(Path(os.path.relpath(fmu, path.absolute().parent))).as_posix()
            except ValueError:  # another drive
                sources[component.name] = fmu.as_uri()
    path.parent.mkdir(parents=True, exist_ok=True)
    build_ssd(system, sources).write(path, encoding="UTF-8", xml_declaration=True)


def write_ssp(system: System, path: str | os.PathLike,
              default_experiment: tuple[float, float] | None = None, step_size: float | None = None) -> Path:
    """Write ``system`` as an .ssp archive: ``SystemStructure.ssd`` and ``resources/<fmu>``.

    Instances of the same FMU file share one resource; different files with the same name are
    renamed (``name_2.fmu``...). ``default_experiment`` is an optional (start time, stop time) for
    the SSD, ``step_size`` the communication step written in the system's OpenModelica annotation
    (``org.openmodelica``: a fixed-step master at that step, which OMSimulator's command line
    needs; other tools ignore it). The archive is reproducible (sorted entries, fixed dates; the FMUs stored as they
    are) and written atomically. Returns the path written.
    """
    path = Path(path)
    resources: dict[Path, str] = {}
    sources: dict[str, str] = {}
    used: set[str] = set()
    for component in system.components():
        fmu = Path(component.fmu_path).resolve()
        if fmu not in resources:
            if fmu.is_dir():
                raise SSPError(f"instance {component.name!r}: an extracted FMU directory cannot be packed")
            stem, suffix, n = fmu.stem, fmu.suffix or ".fmu", 1
            name = f"{stem}{suffix}"
            while name in used:
                n += 1
                name = f"{stem}_{n}{suffix}"
            used.add(name)
            resources[fmu] = f"resources/{name}"
        sources[component.name] = resources[fmu]
    buffer = io.BytesIO()
    build_ssd(system, sources, default_experiment, step_size).write(buffer, encoding="UTF-8", xml_declaration=True)
    files = {SSD_NAME: buffer.getvalue() + b"\n", **{arcname: fmu.read_bytes() for fmu, arcname in resources.items()}}
    path.parent.mkdir(parents=True, exist_ok=True)

    def write(temporary: Path) -> None:   # a name of this process and call: two writers do not race
        with zipfile.ZipFile(temporary, "x") as archive:
            for name in sorted(files):
                info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
                info.compress_type = zipfile.ZIP_DEFLATED if name == SSD_NAME else zipfile.ZIP_STORED
                info.create_system = 3  # Unix
                info.external_attr = 0o100644 << 16
                archive.writestr(info, files[name])

    return write_atomically(path, write)
