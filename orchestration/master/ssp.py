"""Read and write systems as SSP 1.0 System Structure Descriptions (.ssd, .ssp).

Supported subset (what a flat system of FMUs needs):

* ``ssd:System`` with ``ssd:Elements/ssd:Component`` of type
  ``application/x-fmu-sharedlibrary``, ``source`` relative to the .ssd (e.g.
  ``resources/plant.fmu``) or a ``file:`` URI;
* ``ssd:Connectors`` of components, checked against the FMU (name and kind);
* ``ssd:Connections`` between components (``startElement``/``startConnector`` ->
  ``endElement``/``endConnector``), checked like :meth:`System.connect`;
* ``ssd:ParameterBindings`` (on components, and on the system with ``instance.variable``
  names) with inline ``ssd:ParameterValues/ssv:ParameterSet`` or a ``source`` .ssv file, and
  ``prefix``; they become start values. As the standard says, names matching no variable are
  ignored (with a warning); later bindings override earlier ones, system bindings override
  component bindings.
* Enumerations: a connector of an Enumeration variable is typed ``<ssc:Enumeration name="T"/>``,
  ``T`` defined in the SSD's ``ssd:Enumerations`` (``ssc:Item name= value=``, the FMU's items);
  an Enumeration parameter value is written by item name (``<ssv:Enumeration value="Fast"/>``)
  and read back by name or number, resolved through the FMU variable's own items (SSP 1.0:
  the item mapping of the parameterized variable decides).
* The direct-feedthrough statements of :meth:`System.set_feedthrough` and
  :meth:`System.set_dependencies`, as an annotation of type ``org.dualarm-fsmc.dependencies``
  (:data:`DEPENDENCIES_ANNOTATION`), the last child of the ``ssd:Component`` as the schema
  requires; other tools ignore it::

      <ssd:Annotations>
        <ssc:Annotation type="org.dualarm-fsmc.dependencies">
          <Dependencies feedthrough="false"/>          <!-- no output depends on any input -->
        </ssc:Annotation>
      </ssd:Annotations>

  or, per output (an ``Output`` without ``Input`` children has no direct feedthrough)::

          <Dependencies>
            <Output name="y"><Input name="u"/><Input name="enable"/></Output>
            <Output name="tag_out"/>
          </Dependencies>

  (``ssd:Annotations``, of the schema's type ``ssc:TAnnotations``, holds ``ssc:Annotation``
  elements; ``ssc:Annotations`` is read too.) Other annotations are ignored.

Not supported (a clear :class:`~orchestration.errors.SSPError`): nested systems, signal
dictionaries, connections to system connectors, connection transformations, parameter
mappings.

An .ssp is a zip archive holding ``SystemStructure.ssd`` and the FMUs under ``resources/``; it
is extracted to a temporary directory that lives as long as the returned System, and a source
that points outside it (``../x.fmu``, an absolute ``file:`` URI) is refused. Archives written
here are reproducible (sorted entries, fixed dates): the same system gives the same bytes.
"""

from __future__ import annotations

import io
import logging
import os
import shutil
import tempfile
import weakref
import zipfile
from pathlib import Path, PurePosixPath
from urllib.parse import unquote, urlparse
from xml.etree import ElementTree as ET

from .errors import SSPError
from .refs import VariableRef
from .system import Component, System
from .values import format_text, item_name, parse_text

__all__ = ["read_ssd", "read_ssp", "build_ssd", "write_ssd", "write_ssp", "PARAMETER_SET", "SSD_NAME",
           "NS", "SSD", "SSC", "SSV", "DEPENDENCIES_ANNOTATION"]

logger = logging.getLogger(__name__)

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
NS = {"ssd": SSD, "ssc": SSC, "ssv": SSV}
FMU_TYPE = "application/x-fmu-sharedlibrary"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
#: The name of every component's inline parameter set written here: one name for the whole
#: system, so a tool that applies parameter sets by name (ecos: ``--parameterSet``) takes all.
PARAMETER_SET = "start-values"
SSD_NAME = "SystemStructure.ssd"
#: The type of this project's SSP annotation on a component: its direct-feedthrough statements.
DEPENDENCIES_ANNOTATION = "org.dualarm-fsmc.dependencies"
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)

for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)

_KINDS = {"input": "input", "output": "output", "parameter": "parameter", "calculatedParameter": "calculatedParameter"}


# ---------------------------------------------------------------------------- reading
def read_ssd(path: str | os.PathLike, base: str | os.PathLike | None = None, *,
             within: str | os.PathLike | None = None) -> System:
    """Load a :class:`~orchestration.system.System` from an SSP System Structure Description.

    Parameters
    ----------
    path : path-like
        The .ssd file.
    base : path-like, optional
        Directory relative component sources are resolved against (default: the .ssd's).
    within : path-like, optional
        A folder that every source (FMU, parameter file) must lie in: :func:`read_ssp` passes
        the extracted archive, so an .ssp cannot make the master load files from elsewhere.

    Returns
    -------
    System

    Raises
    ------
    SSPError
        Unreadable file, or an unsupported or inconsistent construct.
    InvalidConnectionError, StartValueError, DependencyError
        A connection, start value or dependency statement that a Python-built system would
        reject too.
    """
    path = Path(path)
    base = Path(base) if base is not None else path.parent
    within = Path(within).resolve() if within is not None else None
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise SSPError(f"cannot read {path}: {exc}") from exc
    if root.tag != f"{{{SSD}}}SystemStructureDescription":
        raise SSPError(f"{path}: the root element is {root.tag}, not ssd:SystemStructureDescription")
    element = root.find("ssd:System", NS)
    if element is None:
        raise SSPError(f"{path}: no ssd:System element")
    system = System(element.get("name") or root.get("name") or "system")

    if element.find("ssd:Connectors/ssd:Connector", NS) is not None:
        logger.warning("%s: system-level connectors are ignored", path)
    for child in element.findall("ssd:Elements/*", NS):
        tag = child.tag.split("}")[-1]
        if tag != "Component":
            raise SSPError(f"{path}: element <{tag} name={child.get('name')!r}> is not supported (only Components)")
        _read_component(system, child, base, path, within)

    for connection in element.findall("ssd:Connections/ssd:Connection", NS):
        _read_connection(system, connection, path)
    # system bindings take precedence over component bindings (SSP 1.0, ParameterBinding)
    for binding in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        for name, value, kind in _read_binding(binding, path.parent, path, within):
            try:
                ref = VariableRef.parse(name)
            except ValueError:
                logger.warning("%s: system parameter %r names no instance variable; ignored", path, name)
                continue
            _apply(system, ref, value, kind, path)
    return system


def _read_component(system: System, element: ET.Element, base: Path, path: Path, within: Path | None) -> None:
    name = element.get("name")
    kind = element.get("type", FMU_TYPE)
    if kind != FMU_TYPE:
        raise SSPError(f"{path}: component {name!r} has type {kind!r}; only {FMU_TYPE} is supported")
    source = element.get("source")
    if not source:
        raise SSPError(f"{path}: component {name!r} has no source")
    component = system.add_instance(name, _resolve(source, base, path, within))
    for connector in element.findall("ssd:Connectors/ssd:Connector", NS):
        cname, ckind = connector.get("name"), connector.get("kind")
        variable = component.variables.get(cname)
        if variable is None:
            raise SSPError(f"{path}: connector {name}.{cname} matches no variable of {component.fmu_path.name}")
        if ckind in _KINDS and variable.causality != _KINDS[ckind]:
            raise SSPError(
                f"{path}: connector {name}.{cname} is declared {ckind} but the FMU variable's "
                f"causality is {variable.causality}"
            )
    for binding in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        for pname, value, vkind in _read_binding(binding, path.parent, path, within):
            _apply(system, VariableRef(name, pname), value, vkind, path)
    annotations = [*element.findall("ssd:Annotations/ssc:Annotation", NS),
                   *element.findall("ssc:Annotations/ssc:Annotation", NS)]  # the latter: lenient
    for annotation in annotations:
        if annotation.get("type") == DEPENDENCIES_ANNOTATION:
            _read_dependencies(system, name, annotation, path)


_BOOLEANS = {"true": True, "1": True, "false": False, "0": False}


def _read_dependencies(system: System, instance: str, annotation: ET.Element, path: Path) -> None:
    """Apply a component's ``org.dualarm-fsmc.dependencies`` annotation."""
    where = f"{path}: component {instance!r}: annotation {DEPENDENCIES_ANNOTATION}"
    content = annotation.find("Dependencies")
    if content is None:
        raise SSPError(f"{where} has no <Dependencies> element")
    feedthrough = content.get("feedthrough", "true").strip()
    if feedthrough not in _BOOLEANS:
        raise SSPError(f"{where}: feedthrough={feedthrough!r} is not true or false")
    if not _BOOLEANS[feedthrough]:
        system.set_feedthrough(instance, False)
    for output in content:
        if output.tag != "Output" or not output.get("name"):
            raise SSPError(f"{where}: expected <Output name=...> elements, found <{output.tag}>")
        inputs = [item.get("name") for item in output]
        if any(item.tag != "Input" for item in output) or not all(inputs):
            raise SSPError(f"{where}: output {output.get('name')!r}: expected <Input name=...> elements")
        system.set_dependencies(VariableRef(instance, output.get("name")),
                                [VariableRef(instance, n) for n in inputs])


def _resolve(source: str, base: Path, path: Path, within: Path | None) -> Path:
    parsed = urlparse(source)
    if parsed.scheme == "file":
        resolved = Path(unquote(parsed.path))
    elif parsed.scheme and len(parsed.scheme) > 1:  # one letter: a Windows drive
        raise SSPError(f"{path}: source {source!r}: only relative paths and file: URIs are supported")
    else:
        resolved = base / unquote(source)
    if within is not None and not resolved.resolve().is_relative_to(within):
        raise SSPError(f"{path}: source {source!r} points outside the archive ({resolved.resolve()}): "
                       f"an .ssp must carry the files it uses")
    return resolved


def _read_connection(system: System, element: ET.Element, path: Path) -> None:
    start, end = element.get("startElement"), element.get("endElement")
    if not start or not end:
        raise SSPError(
            f"{path}: connection {element.get('startConnector')} -> {element.get('endConnector')} "
            "involves a system connector, which is not supported"
        )
    unsupported = [c.tag.split("}")[-1] for c in element]
    unsupported = [t for t in unsupported if t not in ("ConnectionGeometry", "Annotations")]
    if unsupported:
        raise SSPError(
            f"{path}: connection {start}.{element.get('startConnector')} -> {end}.{element.get('endConnector')}: "
            f"{', '.join(unsupported)} not supported"
        )
    system.connect(VariableRef(start, element.get("startConnector")), VariableRef(end, element.get("endConnector")))


def _read_binding(binding: ET.Element, base: Path, path: Path,
                  within: Path | None) -> list[tuple[str, str, str]]:
    """``(name, value text, type)`` of each parameter of a binding, prefix applied."""
    kind = binding.get("type", PARAMETER_SET_TYPE)
    if kind != PARAMETER_SET_TYPE:
        raise SSPError(f"{path}: parameter binding type {kind!r} is not supported")
    if binding.find("ssd:ParameterMapping", NS) is not None:
        raise SSPError(f"{path}: parameter mappings are not supported")
    source = binding.get("source")
    if source:
        if binding.get("sourceBase", "SSD") != "SSD":
            raise SSPError(f"{path}: parameter source {source!r} relative to the component is not supported")
        ssv = _resolve(source, base, path, within)
        try:
            parameter_set = ET.parse(ssv).getroot()
        except (OSError, ET.ParseError) as exc:
            raise SSPError(f"{path}: cannot read parameter source {ssv}: {exc}") from exc
    else:
        parameter_set = binding.find("ssd:ParameterValues/ssv:ParameterSet", NS)
        if parameter_set is None:
            return []
    prefix = binding.get("prefix", "")
    parameters = []
    for parameter in parameter_set.findall("ssv:Parameters/ssv:Parameter", NS):
        values = list(parameter)
        value = next((v for v in values if v.tag.split("}")[-1] != "Annotations"), None)
        if value is None:
            raise SSPError(f"{path}: parameter {parameter.get('name')!r} has no value")
        vkind = value.tag.split("}")[-1]
        if vkind == "Binary":
            raise SSPError(f"{path}: parameter {parameter.get('name')!r}: Binary values are not supported")
        parameters.append((prefix + parameter.get("name"), value.get("value"), vkind))
    return parameters


def _apply(system: System, ref: VariableRef, text: str, kind: str, path: Path) -> None:
    variable = system.find_variable(ref)
    if variable is None:
        logger.warning("%s: parameter %s matches no variable; ignored (SSP 1.0)", path, ref)
        return
    if kind != variable.type:
        raise SSPError(f"{path}: parameter {ref} is given as {kind} but the variable is {variable.type}")
    try:
        value = parse_text(kind, text)
    except (TypeError, ValueError) as exc:
        raise SSPError(f"{path}: parameter {ref}: bad {kind} value {text!r}: {exc}") from None
    system.set_start(ref, value)


def read_ssp(path: str | os.PathLike) -> System:
    """Load a system from an .ssp archive (``SystemStructure.ssd`` + ``resources/*.fmu``).

    The archive is extracted to a temporary directory removed when the System is garbage
    collected.
    """
    path = Path(path)
    try:
        archive = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as exc:
        raise SSPError(f"cannot open {path}: {exc}") from exc
    directory = tempfile.mkdtemp(prefix="ssp_")
    try:
        with archive:
            if SSD_NAME not in archive.namelist():
                raise SSPError(f"{path} has no {SSD_NAME}")
            archive.extractall(directory)
        system = read_ssd(Path(directory) / SSD_NAME, within=directory)
    except BaseException:
        shutil.rmtree(directory, ignore_errors=True)
        raise
    weakref.finalize(system, shutil.rmtree, directory, True)  # the folder lives as long as the system
    return system


# ---------------------------------------------------------------------------- writing
def build_ssd(system: System, sources: dict[str, str],
              default_experiment: tuple[float, float] | None = None) -> ET.ElementTree:
    """The SSD document of ``system``; ``sources`` maps each instance to its component source,
    ``default_experiment`` is an optional (start time, stop time)."""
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
                    ET.SubElement(connector, f"{{{SSC}}}{variable.type}")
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
                ET.SubElement(parameter, f"{{{SSV}}}{kind}", {"value": text})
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
    Every input and output becomes a connector (an Enumeration's type defined in the SSD's
    ``ssd:Enumerations``); the start values become one inline ParameterBinding per component
    (Reals in shortest round-trip form, so reading the file back gives the same values;
    Enumerations by item name); the feedthrough statements become the component's
    ``org.dualarm-fsmc.dependencies`` annotation.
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
              default_experiment: tuple[float, float] | None = None) -> Path:
    """Write ``system`` as an .ssp archive: ``SystemStructure.ssd`` and ``resources/<fmu>``.

    Instances of the same FMU file share one resource; different files with the same name are
    renamed (``name_2.fmu``...). ``default_experiment`` is an optional (start time, stop time) for
    the SSD. The archive is reproducible (sorted entries, fixed dates; the FMUs stored as they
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
    build_ssd(system, sources, default_experiment).write(buffer, encoding="UTF-8", xml_declaration=True)
    files = {SSD_NAME: buffer.getvalue() + b"\n", **{arcname: fmu.read_bytes() for fmu, arcname in resources.items()}}
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial")
    with zipfile.ZipFile(partial, "w") as archive:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED if name == SSD_NAME else zipfile.ZIP_STORED
            info.create_system = 3  # Unix
            info.external_attr = 0o100644 << 16
            archive.writestr(info, files[name])
    os.replace(partial, path)
    return path
