"""Systems loaded from SSP (.ssd, .ssp) run exactly like the same system built in Python."""

import logging
import os
import zipfile
from xml.etree import ElementTree as ET

import fmpy
import numpy as np
import pytest

from orchestration.master import (CausalityError, SSPError, System, SystemDescriptionError, VariableRef, read_ssd,
                                  read_ssp, simulate, write_ssd, write_ssp)
from external import import_or_skip
from orchestration.master.ssp import NS, OMS, OMS_ANNOTATION
from tiny_fmus import build_tiny_fmus

H = 0.05


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return build_tiny_fmus(tmp_path_factory.mktemp("tiny_fmus_ssp"))


def python_system(fmus):
    system = System("loop")
    system.add_instance("src", fmus["source"])
    system.add_instance("ctrl", fmus["gain"])
    system.add_instance("plant", fmus["integrator"])
    system.add_instance("probe", fmus["gain"])  # a second instance of the same FMU
    system.set_start("src.offset", 0.1)
    system.set_start("src.flag_time", 0.3)
    system.set_start("ctrl.k", -1.7)
    system.set_start("plant.x0", 1.0 / 3.0)  # needs all 17 digits to round-trip
    system.set_start("probe.sign", -2)
    system.connect("plant.x", "ctrl.u")
    system.connect("src.flag", "ctrl.enable")
    system.connect("ctrl.y", "plant.u")
    system.connect("src.y", "probe.u")
    return system


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_ssd_and_ssp_reproduce_the_python_built_result_exactly(fmus, tmp_path, algorithm):
    system = python_system(fmus)
    write_ssd(system, tmp_path / "ssd" / "SystemStructure.ssd")
    write_ssp(system, tmp_path / "loop.ssp")
    expected = simulate(system, 1.0, step=H, algorithm=algorithm, progress=False)
    for loaded in (read_ssd(tmp_path / "ssd" / "SystemStructure.ssd"), read_ssp(tmp_path / "loop.ssp")):
        assert loaded.instances == system.instances
        assert loaded.connections == system.connections
        assert loaded.start_values == system.start_values
        result = simulate(loaded, 1.0, step=H, algorithm=algorithm, progress=False)
        assert result.dtype == expected.dtype
        assert np.array_equal(result, expected)


def test_the_written_ssd_is_valid_against_the_ssp_schema(fmus, tmp_path):
    lxml = import_or_skip("lxml.etree", "the SSD is validated against the SSP 1.0 schema")
    schema_dir = os.path.join(os.path.dirname(fmpy.__file__), "ssp", "schema")
    schema = lxml.XMLSchema(file=os.path.join(schema_dir, "SystemStructureDescription.xsd"))
    write_ssd(python_system(fmus), tmp_path / "x.ssd")
    document = lxml.parse(str(tmp_path / "x.ssd"))
    assert schema.validate(document), schema.error_log


def test_the_ssp_holds_the_ssd_and_one_resource_per_fmu_file(fmus, tmp_path):
    write_ssp(python_system(fmus), tmp_path / "loop.ssp")
    with zipfile.ZipFile(tmp_path / "loop.ssp") as archive:
        names = sorted(archive.namelist())
        ssd = archive.read("SystemStructure.ssd").decode()
    assert names == [
        "SystemStructure.ssd",
        "resources/TinyGain.fmu",
        "resources/TinyIntegrator.fmu",
        "resources/TinySource.fmu",
    ]
    assert 'source="resources/TinyGain.fmu"' in ssd


SSD_HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="hand"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssd:System name="hand">
"""
SSD_TAIL = """  </ssd:System>
</ssd:SystemStructureDescription>
"""


def write(path, text):
    path.write_text(text)
    return path


def hand_written(tmp_path, fmus, elements, connections="", system_bindings=""):
    """An .ssd beside copies of the FMUs in resources/ (as inside an .ssp)."""
    resources = tmp_path / "resources"
    resources.mkdir(exist_ok=True)
    for path in fmus.values():
        (resources / path.name).write_bytes(path.read_bytes())
    body = f"    <ssd:Elements>{elements}</ssd:Elements>\n"
    if connections:
        body += f"    <ssd:Connections>{connections}</ssd:Connections>\n"
    body += system_bindings
    return write(tmp_path / "SystemStructure.ssd", SSD_HEAD + body + SSD_TAIL)


def test_a_hand_written_ssd_with_connectors_bindings_and_prefix(fmus, tmp_path, caplog):
    write(
        tmp_path / "gain.ssv",
        """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet version="1.0" name="gains" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssv:Parameters><ssv:Parameter name="k"><ssv:Real value="4.5"/></ssv:Parameter></ssv:Parameters>
</ssv:ParameterSet>""",
    )
    elements = """
      <ssd:Component name="src" source="resources/TinySource.fmu">
        <ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
            <ssv:Parameter name="slope"><ssv:Real value="2.5"/></ssv:Parameter>
            <ssv:Parameter name="fail_mode"><ssv:Integer value="1"/></ssv:Parameter>
            <ssv:Parameter name="not_a_variable"><ssv:Real value="1"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="g" type="application/x-fmu-sharedlibrary" source="resources/TinyGain.fmu">
        <ssd:ParameterBindings><ssd:ParameterBinding source="gain.ssv"/></ssd:ParameterBindings>
      </ssd:Component>"""
    connections = '<ssd:Connection startElement="src" startConnector="y" endElement="g" endConnector="u"/>'
    system_bindings = """    <ssd:ParameterBindings><ssd:ParameterBinding prefix="g."><ssd:ParameterValues>
      <ssv:ParameterSet version="1.0" name="sys"><ssv:Parameters>
        <ssv:Parameter name="enable"><ssv:Boolean value="false"/></ssv:Parameter>
      </ssv:Parameters></ssv:ParameterSet>
    </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
"""
    path = hand_written(tmp_path, fmus, elements, connections, system_bindings)
    with caplog.at_level(logging.WARNING, logger="orchestration"):
        system = read_ssd(path)
    assert system.name == "hand"
    assert system.start_values == {
        VariableRef("src", "slope"): 2.5,
        VariableRef("src", "fail_mode"): 1,
        VariableRef("g", "k"): 4.5,
        VariableRef("g", "enable"): False,
    }
    assert [str(c) for c in system.connections] == ["src.y -> g.u"]
    assert any("src.not_a_variable matches no variable" in r.getMessage() for r in caplog.records)


@pytest.mark.parametrize(
    "elements, connections, error, words",
    [
        (
            '<ssd:Component name="src" source="resources/TinySource.fmu"><ssd:Connectors>'
            '<ssd:Connector name="nosuch" kind="output"/></ssd:Connectors></ssd:Component>',
            "",
            SSPError,
            "connector src.nosuch matches no variable",
        ),
        (
            '<ssd:Component name="src" source="resources/TinySource.fmu"><ssd:Connectors>'
            '<ssd:Connector name="y" kind="input"/></ssd:Connectors></ssd:Component>',
            "",
            SSPError,
            "declared input but the FMU variable's causality is output",
        ),
        ('<ssd:System name="nested"/>', "", SSPError, "not supported"),
        ('<ssd:Component name="src" source="resources/Missing.fmu"/>', "", SystemDescriptionError, "Missing.fmu"),
        (
            '<ssd:Component name="src" source="resources/TinySource.fmu"><ssd:ParameterBindings>'
            '<ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p">'
            '<ssv:Parameters><ssv:Parameter name="slope"><ssv:Integer value="2"/></ssv:Parameter>'
            "</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>"
            "</ssd:ParameterBindings></ssd:Component>",
            "",
            SSPError,
            "given as Integer but the variable is Real",
        ),
        (
            '<ssd:Component name="a" source="resources/TinyGain.fmu"/>'
            '<ssd:Component name="b" source="resources/TinyGain.fmu"/>',
            '<ssd:Connection startElement="a" startConnector="u" endElement="b" endConnector="u"/>',
            CausalityError,
            "cannot connect a.u -> b.u",
        ),
        (
            '<ssd:Component name="a" source="resources/TinyGain.fmu"/>',
            '<ssd:Connection startConnector="in" endElement="a" endConnector="u"/>',
            SSPError,
            "system connector",
        ),
    ],
)
def test_unsupported_or_inconsistent_ssd_is_rejected(fmus, tmp_path, elements, connections, error, words):
    path = hand_written(tmp_path, fmus, elements, connections)
    with pytest.raises(error, match=words):
        read_ssd(path)


def test_a_broken_ssp_is_rejected(tmp_path):
    with pytest.raises(SSPError, match="cannot open"):
        read_ssp(write(tmp_path / "x.ssp", "not a zip"))
    with zipfile.ZipFile(tmp_path / "empty.ssp", "w") as archive:
        archive.writestr("other.txt", "")
    with pytest.raises(SSPError, match="has no SystemStructure.ssd"):
        read_ssp(tmp_path / "empty.ssp")


def test_an_ssp_is_reproducible_and_carries_its_default_experiment(fmus, tmp_path):
    system = python_system(fmus)
    first = write_ssp(system, tmp_path / "a.ssp", default_experiment=(0.0, 2.5))
    second = write_ssp(system, tmp_path / "b.ssp", default_experiment=(0.0, 2.5))
    assert first.read_bytes() == second.read_bytes()
    with zipfile.ZipFile(first) as archive:
        assert {i.date_time for i in archive.infolist()} == {(1980, 1, 1, 0, 0, 0)}
        ssd = archive.read("SystemStructure.ssd").decode()
    assert '<ssd:DefaultExperiment startTime="0.0" stopTime="2.5" />' in ssd
    assert "org.openmodelica" not in ssd   # no step size given: no OpenModelica annotation
    assert not (tmp_path / "a.ssp.partial").exists()


def test_a_step_size_goes_into_the_systems_openmodelica_annotation_and_the_ssp_still_reads(fmus, tmp_path):
    system = python_system(fmus)
    path = write_ssp(system, tmp_path / "a.ssp", default_experiment=(0.0, 2.5), step_size=0.002)
    with zipfile.ZipFile(path) as archive:
        root = ET.fromstring(archive.read("SystemStructure.ssd"))
    annotation = root.find("ssd:System/ssd:Annotations/ssc:Annotation", NS)
    assert annotation.get("type") == OMS_ANNOTATION and list(root.find("ssd:System", NS))[-1].tag.endswith("Annotations")
    master = annotation.find(f"{{{OMS}}}Annotations/{{{OMS}}}SimulationInformation/{{{OMS}}}FixedStepMaster")
    assert master.attrib == {"description": "oms-ma", "stepSize": "0.002"}
    assert read_ssp(path).start_values == system.start_values


def test_the_extracted_archive_lives_as_long_as_its_system(fmus, tmp_path):
    import gc

    write_ssp(python_system(fmus), tmp_path / "loop.ssp")
    system = read_ssp(tmp_path / "loop.ssp")
    folder = system.component("src").fmu_path.parent
    assert folder.is_dir()
    del system
    gc.collect()
    assert not folder.exists()


@pytest.fixture(scope="module")
def typed(fmus, tmp_path_factory):
    """TinyGain whose modelDescription declares sign an Enumeration (Sign) and k a bounded Real."""
    from tiny_fmus.typed import typed_gain

    return typed_gain(fmus["gain"], tmp_path_factory.mktemp("typed_gain_ssp"))


def enumeration_system(fmus, typed):
    system = System("typed")
    system.add_instance("src", fmus["source"])
    system.add_instance("g", typed)
    system.set_start("g.k", 2.0)
    system.set_start("g.sign", "negative")
    system.connect("src.y", "g.u")
    return system


def test_enumerations_are_written_as_ssp_expects_and_read_back(fmus, typed, tmp_path):
    from xml.etree import ElementTree as ET

    from orchestration.master.ssp import NS

    system = enumeration_system(fmus, typed)
    write_ssp(system, tmp_path / "typed.ssp")
    write_ssd(system, tmp_path / "ssd" / "SystemStructure.ssd")
    with zipfile.ZipFile(tmp_path / "typed.ssp") as archive:
        root = ET.fromstring(archive.read("SystemStructure.ssd"))
    g = root.find("ssd:System/ssd:Elements/ssd:Component[@name='g']", NS)
    (connector_type,) = g.find("ssd:Connectors/ssd:Connector[@name='sign']", NS)
    assert connector_type.tag == f"{{{NS['ssc']}}}Enumeration" and connector_type.attrib == {"name": "Sign"}
    assert [child.tag.split("}")[1] for child in root] == ["System", "Enumerations"]  # the schema's order
    (enumeration,) = root.findall("ssd:Enumerations/ssc:Enumeration", NS)
    assert enumeration.get("name") == "Sign"
    assert [(i.get("name"), i.get("value")) for i in enumeration.findall("ssc:Item", NS)] == [
        ("negative", "-1"), ("off", "0"), ("positive", "1")]
    (value,) = g.find(".//ssv:Parameter[@name='sign']", NS)
    assert value.tag == f"{{{NS['ssv']}}}Enumeration" and value.attrib == {"value": "negative"}  # the item's name

    expected = simulate(system, 0.5, step=0.1, progress=False)
    for loaded in (read_ssp(tmp_path / "typed.ssp"), read_ssd(tmp_path / "ssd" / "SystemStructure.ssd")):
        assert loaded.start_values == system.start_values == {VariableRef("g", "k"): 2.0, VariableRef("g", "sign"): -1}
        assert np.array_equal(simulate(loaded, 0.5, step=0.1, progress=False), expected)


def test_the_ssd_with_enumerations_is_valid_against_the_ssp_schema(fmus, typed, tmp_path):
    lxml = import_or_skip("lxml.etree", "the SSD is validated against the SSP 1.0 schema")
    schema_dir = os.path.join(os.path.dirname(fmpy.__file__), "ssp", "schema")
    schema = lxml.XMLSchema(file=os.path.join(schema_dir, "SystemStructureDescription.xsd"))
    write_ssd(enumeration_system(fmus, typed), tmp_path / "x.ssd")
    assert schema.validate(lxml.parse(str(tmp_path / "x.ssd"))), schema.error_log


@pytest.mark.parametrize("text, start", [("off", 0), ("positive", 1), ("-1", -1)])
def test_a_hand_written_enumeration_value_is_read_by_item_name_or_number(fmus, typed, tmp_path, text, start):
    fmus = {**fmus, "typed": typed}
    elements = f"""
      <ssd:Component name="g" source="resources/TinyGainTyped.fmu"><ssd:ParameterBindings>
        <ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
          <ssv:Parameter name="sign"><ssv:Enumeration value="{text}"/></ssv:Parameter>
        </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>
      </ssd:ParameterBindings></ssd:Component>"""
    assert read_ssd(hand_written(tmp_path, fmus, elements)).start_values == {VariableRef("g", "sign"): start}


@pytest.mark.parametrize("name, kind, text, words", [
    ("sign", "Enumeration", "sideways", r"'sideways' is no item of the enumeration Sign \(items: negative=-1, off=0"),
    ("sign", "Enumeration", "2", "2 is the value of no item of the enumeration Sign"),
    ("k", "Real", "7.5", r"cannot set g\.k \(Real\) to 7\.5: 7\.5 is outside the allowed range \[-10\.0, 5\.0\]"),
])
def test_a_bad_value_in_an_ssd_is_rejected_like_set_start(fmus, typed, tmp_path, name, kind, text, words):
    from orchestration.master import StartValueError

    fmus = {**fmus, "typed": typed}
    elements = f"""
      <ssd:Component name="g" source="resources/TinyGainTyped.fmu"><ssd:ParameterBindings>
        <ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
          <ssv:Parameter name="{name}"><ssv:{kind} value="{text}"/></ssv:Parameter>
        </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>
      </ssd:ParameterBindings></ssd:Component>"""
    with pytest.raises(StartValueError, match=words):
        read_ssd(hand_written(tmp_path, fmus, elements))
