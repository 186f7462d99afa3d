"""Read systems from SSP 1.0 System Structure Descriptions (.ssd, .ssp); the format both ways.

Writing is :mod:`.ssp_writer`'s; the subset below is what both read and write.

Supported subset (what a flat system of FMUs needs):

* ``ssd:System`` with ``ssd:Elements/ssd:Component`` of type
  ``application/x-fmu-sharedlibrary``, ``source`` relative to the .ssd (e.g.
  ``resources/plant.fmu``) or a ``file:`` URI; the FMUs are FMI 2.0 or FMI 3.0 co-simulation
  FMUs, mixed at will (the component's type is the same for both);
* ``ssd:Connectors`` of components, checked against the FMU (name and kind);
* ``ssd:Connections`` between components (``startElement``/``startConnector`` ->
  ``endElement``/``endConnector``), checked like :meth:`System.connect`;
* ``ssd:ParameterBindings`` (on components, and on the system with ``instance.variable``
  names) with inline ``ssd:ParameterValues/ssv:ParameterSet`` or a ``source`` .ssv file, and
  ``prefix``; they become start values. As the standard says, names matching no variable are
  ignored (with a warning); later bindings override earlier ones, system bindings override
  component bindings.
* Types: SSP 1.0 knows Real, Integer, Boolean, String, Enumeration and Binary; a connector of an
  FMI 3.0 Float64 or Float32 is typed ``ssc:Real``, one of an Int8 ... UInt64 ``ssc:Integer``
  (:func:`~.values.ssp_type`), and so are their parameter values (``ssv:Real``, ``ssv:Integer``),
  read back at the FMU variable's own type and checked against its range. An FMI 3.0 Binary
  parameter value is ``<ssv:Binary value="0aff"/>`` (inline hexadecimal).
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
is extracted (within the limits of :mod:`.archives`) to a temporary directory that lives as long
as the returned System, and a source that points outside it (``../x.fmu``, an absolute ``file:``
URI) is refused. The XML files are parsed with entities refused (:func:`.archives.parse_xml`). Archives written
here are reproducible (sorted entries, fixed dates): the same system gives the same bytes.
"""

from __future__ import annotations

import logging
import os
import shutil
import weakref
from pathlib import Path
from urllib.parse import unquote, urlparse
from xml.etree import ElementTree as ET

from .archives import extract, owned_folder, read_xml_file
from .errors import SSPError
from .refs import VariableRef
from .system import System
from .values import parse_text, ssp_type

__all__ = ["read_ssd", "read_ssp", "PARAMETER_SET", "SSD_NAME",
           "NS", "SSD", "SSC", "SSV", "DEPENDENCIES_ANNOTATION", "OMS_ANNOTATION", "OMS"]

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
#: OpenModelica's annotation of a system (read by OMSimulator's command line, ignored by other
#: tools): its master and step size. The namespace of its elements.
OMS_ANNOTATION, OMS = "org.openmodelica", "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"

for _prefix, _uri in {**NS, "oms": OMS}.items():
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
    root = read_xml_file(path)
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
        parameter_set = read_xml_file(ssv)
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
        if vkind == "Binary" and value.get("value") is None:
            raise SSPError(f"{path}: parameter {parameter.get('name')!r}: only inline Binary values (value=) "
                           "are supported")
        parameters.append((prefix + parameter.get("name"), value.get("value"), vkind))
    return parameters


def _apply(system: System, ref: VariableRef, text: str, kind: str, path: Path) -> None:
    variable = system.find_variable(ref)
    if variable is None:
        logger.warning("%s: parameter %s matches no variable; ignored (SSP 1.0)", path, ref)
        return
    if kind != ssp_type(variable.type):
        raise SSPError(f"{path}: parameter {ref} is given as {kind} but the variable is {variable.type}")
    try:
        value = parse_text(variable.type, text)
    except (TypeError, ValueError) as exc:
        raise SSPError(f"{path}: parameter {ref}: bad {kind} value {text!r}: {exc}") from None
    system.set_start(ref, value)


def read_ssp(path: str | os.PathLike) -> System:
    """Load a system from an .ssp archive (``SystemStructure.ssd`` + ``resources/*.fmu``).

    The archive is extracted to a temporary directory removed when the System is garbage
    collected.
    """
    path = Path(path)
    directory = owned_folder("ssp_")   # removed by the next run if this process dies
    try:
        extract(path, directory)   # within the limits (ArchiveError)
        if not (Path(directory) / SSD_NAME).is_file():
            raise SSPError(f"{path} has no {SSD_NAME}")
        system = read_ssd(Path(directory) / SSD_NAME, within=directory)
    except BaseException:
        shutil.rmtree(directory, ignore_errors=True)
        raise
    weakref.finalize(system, shutil.rmtree, directory, True)  # the folder lives as long as the system
    return system
