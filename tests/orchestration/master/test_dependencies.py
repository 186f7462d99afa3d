"""Declared direct feedthrough: the user's statements in place of an FMU's ModelStructure.

``integrator_default_xml`` is the tiny integrator with pythonfmu's modelDescription: its output
``x`` has no ``dependencies`` attribute, which FMI 2.0 reads as "x depends on every input",
although it depends on none. ``integrator`` is the same slave declaring ``dependencies=""``.
"""

import os
import zipfile
from xml.etree import ElementTree as ET

import fmpy
import numpy as np
import pytest

from external import import_or_skip
from orchestration.master import (AlgebraicLoopError, DependencyError, Execution, GaussSeidel, SSPError, System,
                                  SystemDescriptionError, VariableRef, read_ssd, read_ssp, simulate, write_ssd,
                                  write_ssp)
from orchestration.master.loops import Loop
from orchestration.master.network import Network
from orchestration.master.ssp import DEPENDENCIES_ANNOTATION, NS
from tiny_fmus import build_tiny_fmus

H = 0.05
STOP = 1.0


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return build_tiny_fmus(tmp_path_factory.mktemp("tiny_fmus_dependencies"))


def loop(fmus, integrator: str, **options) -> System:
    """g (k = -0.8) -> int -> g: x' = -0.8 x, from x0 = 1, plus a probe reading g.y."""
    system = System("loop")
    system.add_instance("g", fmus["gain"])
    system.add_instance("int", fmus[integrator], **options)
    system.add_instance("probe", fmus["gain"])
    system.set_start("g.k", -0.8)
    system.set_start("int.x0", 1.0)
    system.connect("g.y", "int.u")
    system.connect("int.x", "g.u")
    system.connect("g.y", "probe.u")
    return system


def no_loops():
    """Gauss-Seidel that refuses algebraic loops instead of iterating them."""
    return GaussSeidel(loops=False)


@pytest.fixture(scope="module")
def reference(fmus):
    """The loop with the integrator that declares dependencies="" (Gauss-Seidel)."""
    return simulate(loop(fmus, "integrator"), STOP, step=H, algorithm=no_loops(), progress=False)


def test_the_default_modelstructure_closes_an_algebraic_loop(fmus):
    with pytest.raises(AlgebraicLoopError, match="cannot be ordered") as info:
        Execution(loop(fmus, "integrator_default_xml"), step=H, algorithm=no_loops())
    cycle = info.value.cycle
    assert cycle[0] == cycle[-1] and set(map(str, cycle)) == {"g.y", "int.u", "int.x", "g.u"}
    assert "set_dependencies" in str(info.value)
    # the default Gauss-Seidel iterates it at every communication point instead: needless work
    algorithm = GaussSeidel()
    Execution(loop(fmus, "integrator_default_xml"), step=H, algorithm=algorithm).close()
    assert any(isinstance(t, Loop) for t in algorithm.communication_transfers())
    system = loop(fmus, "integrator_default_xml", feedthrough=False)
    Execution(system, step=H, algorithm=algorithm).close()
    assert not any(isinstance(t, Loop) for t in algorithm.communication_transfers())


@pytest.mark.parametrize("declare", [
    lambda fmus: loop(fmus, "integrator_default_xml", feedthrough=False),
    lambda fmus: _then(loop(fmus, "integrator_default_xml"), lambda s: s.set_feedthrough("int", False)),
    lambda fmus: _then(loop(fmus, "integrator_default_xml"), lambda s: s.set_dependencies("int.x", [])),
], ids=["add_instance(feedthrough=False)", "set_feedthrough", "set_dependencies([])"])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_declared_no_feedthrough_gives_exactly_the_declaring_fmus_result(fmus, reference, declare, algorithm):
    system = declare(fmus)
    assert system.dependencies("int.x") == frozenset()
    if algorithm == "gauss-seidel":
        expected, algorithm = reference, no_loops()
    else:
        expected = simulate(loop(fmus, "integrator"), STOP, step=H, algorithm=algorithm, progress=False)
    result = simulate(system, STOP, step=H, algorithm=algorithm, progress=False)
    assert result.dtype == expected.dtype
    assert np.array_equal(result, expected)
    if isinstance(algorithm, GaussSeidel):  # and it is the loop, without delay: x_{k+1} = (1 - 0.8 h) x_k
        np.testing.assert_allclose(result["int.x"], (1 - 0.8 * H) ** np.arange(len(result)), rtol=1e-12)


def _then(system, change):
    change(system)
    return system


def test_the_network_takes_the_statements_for_steps_and_initialization(fmus):
    system = loop(fmus, "integrator_default_xml")
    x, y = VariableRef("int", "x"), VariableRef("g", "y")
    network = Network.from_system(system)
    assert network.feedthrough[x] == network.initial_feedthrough[x] == {"u"}  # no attribute: all inputs
    system.set_feedthrough("int", False)
    network = Network.from_system(system)
    assert network.feedthrough[x] == network.initial_feedthrough[x] == frozenset()
    assert network.feedthrough[y] == {"u"}  # g's ModelStructure, untouched
    system.set_feedthrough("int", True)  # back to the ModelStructure
    assert system.dependencies(x) is None and system.without_feedthrough == ()
    assert Network.from_system(system).feedthrough[x] == {"u"}


def test_a_statement_may_add_a_dependency_the_fmu_does_not_declare(fmus):
    system = loop(fmus, "integrator")
    system.set_dependencies("int.x", ["int.u"])
    with pytest.raises(AlgebraicLoopError):
        Execution(system, step=H, algorithm=no_loops())
    system.set_dependencies("g.y", [])  # now the gain is believed to have no feedthrough
    Execution(system, step=H, algorithm=no_loops()).close()


def test_a_per_output_statement_refines_no_feedthrough(fmus):
    system = System()
    system.add_instance("g", fmus["gain"], feedthrough=False)
    assert system.without_feedthrough == ("g",)
    assert system.dependencies("g.y") == system.dependencies("g.tag_out") == frozenset()
    system.set_dependencies("g.y", ["g.u", VariableRef("g", "enable")])
    assert system.without_feedthrough == ()
    assert system.dependencies("g.y") == {"u", "enable"}
    assert system.dependencies("g.tag_out") == frozenset()  # the other output keeps none
    system.set_feedthrough("g", False)  # replaces the per-output statements
    assert system.declared_dependencies == {} and system.dependencies("g.y") == frozenset()


@pytest.mark.parametrize("output, inputs, error, words", [
    ("g.u", [], DependencyError, "g.u: it is an input, not an output"),
    ("g.k", [], DependencyError, "it is a parameter, not an output"),
    ("g.y", ["g.k"], DependencyError, "g.y cannot depend on g.k: it is a parameter, not an input"),
    ("g.y", ["g.tag_out"], DependencyError, "it is an output, not an input"),
    ("g.y", ["int.u"], DependencyError, "only on inputs of its own instance 'g'"),
    ("g.y", "g.u", DependencyError, "a list of inputs, not the single 'g.u'"),
    ("g.nosuch", [], SystemDescriptionError, "instance 'g' has no variable 'nosuch'"),
    ("g.y", ["g.nosuch"], SystemDescriptionError, "has no variable 'nosuch'"),
    ("nosuch.y", [], SystemDescriptionError, "no instance named 'nosuch'"),
    ("y", [], SystemDescriptionError, "'y' is not of the form 'instance.variable'"),
    ("g.y", ["u"], SystemDescriptionError, "'u' is not of the form 'instance.variable'"),
])
def test_bad_dependency_statements_are_rejected(fmus, output, inputs, error, words):
    system = loop(fmus, "integrator")
    with pytest.raises(error, match=words) as info:
        system.set_dependencies(output, inputs)
    assert type(info.value) is not ValueError
    assert system.declared_dependencies == {}


def test_set_feedthrough_names_an_instance(fmus):
    system = loop(fmus, "integrator")
    with pytest.raises(SystemDescriptionError, match="no instance named 'nosuch'"):
        system.set_feedthrough("nosuch", False)
    with pytest.raises(TypeError, match="True or False"):
        system.set_feedthrough("int", "no")


def _component_annotation(ssd_text: str, instance: str) -> ET.Element:
    root = ET.fromstring(ssd_text)
    component = root.find(f"ssd:System/ssd:Elements/ssd:Component[@name='{instance}']", NS)
    assert list(component)[-1].tag == f"{{{NS['ssd']}}}Annotations"  # the schema's place: last child
    (annotation,) = component.findall("ssd:Annotations/ssc:Annotation", NS)
    assert annotation.get("type") == DEPENDENCIES_ANNOTATION == "org.dualarm-fsmc.dependencies"
    return annotation


def test_no_feedthrough_round_trips_through_ssp_with_the_same_result(fmus, reference, tmp_path):
    system = loop(fmus, "integrator_default_xml", feedthrough=False)
    write_ssp(system, tmp_path / "loop.ssp")
    write_ssd(system, tmp_path / "ssd" / "SystemStructure.ssd")
    with zipfile.ZipFile(tmp_path / "loop.ssp") as archive:
        annotation = _component_annotation(archive.read("SystemStructure.ssd").decode(), "int")
    assert [(e.tag, e.attrib) for e in annotation] == [("Dependencies", {"feedthrough": "false"})]
    for loaded in (read_ssp(tmp_path / "loop.ssp"), read_ssd(tmp_path / "ssd" / "SystemStructure.ssd")):
        assert loaded.without_feedthrough == ("int",) and loaded.declared_dependencies == {}
        assert np.array_equal(simulate(loaded, STOP, step=H, algorithm=no_loops(), progress=False), reference)


def test_per_output_statements_round_trip_through_ssp(fmus, reference, tmp_path):
    system = loop(fmus, "integrator_default_xml")
    system.set_dependencies("int.x", [])
    system.set_dependencies("probe.y", ["probe.enable", "probe.u"])
    write_ssp(system, tmp_path / "loop.ssp")
    with zipfile.ZipFile(tmp_path / "loop.ssp") as archive:
        annotation = _component_annotation(archive.read("SystemStructure.ssd").decode(), "probe")
    (content,) = annotation
    assert [(o.get("name"), [i.get("name") for i in o]) for o in content] == [("y", ["u", "enable"])]  # FMU order
    loaded = read_ssp(tmp_path / "loop.ssp")
    assert loaded.declared_dependencies == system.declared_dependencies
    assert loaded.without_feedthrough == () and loaded.dependencies("g.y") is None
    assert np.array_equal(simulate(loaded, STOP, step=H, algorithm=no_loops(), progress=False), reference)


def test_the_ssd_with_annotations_is_valid_against_the_ssp_schema(fmus, tmp_path):
    lxml = import_or_skip("lxml.etree", "the SSD is validated against the SSP 1.0 schema")
    schema_dir = os.path.join(os.path.dirname(fmpy.__file__), "ssp", "schema")
    schema = lxml.XMLSchema(file=os.path.join(schema_dir, "SystemStructureDescription.xsd"))
    system = loop(fmus, "integrator_default_xml", feedthrough=False)
    system.set_dependencies("probe.y", ["probe.u"])
    write_ssd(system, tmp_path / "x.ssd")
    assert schema.validate(lxml.parse(str(tmp_path / "x.ssd"))), schema.error_log


def test_a_hand_written_annotation_is_read_and_a_bad_one_rejected(fmus, tmp_path):
    source = os.path.relpath(fmus["integrator_default_xml"], tmp_path)

    def ssd(content: str, annotation_type: str = DEPENDENCIES_ANNOTATION):
        path = tmp_path / "hand.ssd"
        path.write_text(f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="hand"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon">
  <ssd:System name="hand"><ssd:Elements>
    <ssd:Component name="int" source="{source}">
      <ssd:Annotations>
        <ssc:Annotation type="com.example.other"><Whatever/></ssc:Annotation>
        <ssc:Annotation type="{annotation_type}">{content}</ssc:Annotation>
      </ssd:Annotations>
    </ssd:Component>
  </ssd:Elements></ssd:System>
</ssd:SystemStructureDescription>""")
        return path

    assert read_ssd(ssd('<Dependencies><Output name="x"/></Dependencies>')).dependencies("int.x") == frozenset()
    assert read_ssd(ssd('<Dependencies feedthrough="0"/>')).without_feedthrough == ("int",)
    assert read_ssd(ssd('<Dependencies feedthrough="false"/>', "com.example.other")).dependencies("int.x") is None
    for content, error, words in (
        ("", SSPError, "has no <Dependencies> element"),
        ('<Dependencies feedthrough="no"/>', SSPError, "feedthrough='no' is not true or false"),
        ('<Dependencies><Input name="u"/></Dependencies>', SSPError, "expected <Output name=...>"),
        ('<Dependencies><Output name="x"><Output name="u"/></Output></Dependencies>', SSPError,
         "expected <Input name=...>"),
        ('<Dependencies><Output name="u"/></Dependencies>', DependencyError, "not an output"),
    ):
        with pytest.raises(error, match=words):
            read_ssd(ssd(content))
