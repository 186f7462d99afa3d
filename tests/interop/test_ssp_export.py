"""``dualarm export-ssp``: a valid SSP 1.0 package that our master runs exactly like the Python-built loop,
of the pythonfmu FMUs and (``--runtime c``) of the standalone ones."""
from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from fmpy import read_model_description

from external import import_or_skip
from fmus.packaging.names import RUNTIMES, fmu_file_name
from interop_support import COMPARED, H, STOP, master_result
from orchestration.dualarm.cli import main
from orchestration.dualarm.closed_loop import CONNECTIONS, INSTANCES
from orchestration.dualarm.export import PARAMETER_SET, STEP_SIZE, export_ssp
from orchestration.master import read_ssp, simulate
from orchestration.master.ssp import NS, OMS, OMS_ANNOTATION

pytestmark = [pytest.mark.interop, pytest.mark.slow]

SCHEMA = Path(__import__("fmpy").__file__).parent / "ssp" / "schema"


def _ssd(ssp: Path) -> bytes:
    with zipfile.ZipFile(ssp) as archive:
        return archive.read("SystemStructure.ssd")


def _bindings(root: ET.Element) -> dict[str, dict[str, tuple[str, str]]]:
    """component -> {parameter: (type, value text)}, with the parameter set names checked."""
    values = {}
    for component in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        sets = component.findall("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/"
                                 "ssv:ParameterSet", NS)
        assert [s.get("name") for s in sets] == [PARAMETER_SET]
        values[component.get("name")] = {
            p.get("name"): (p[0].tag.split("}")[1], p[0].get("value"))
            for p in sets[0].iterfind("ssv:Parameters/ssv:Parameter", NS)}
    return values


def test_the_ssd_validates_against_fmpys_ssp_1_0_schema(exported_ssp):
    lxml = import_or_skip("lxml.etree", "the SSD is validated against the SSP 1.0 schema")
    schema = lxml.XMLSchema(file=str(SCHEMA / "SystemStructureDescription.xsd"))
    document = lxml.fromstring(_ssd(exported_ssp))
    assert schema.validate(document), schema.error_log
    assert document.get("version") == "1.0"
    from fmpy.ssp.ssd import read_ssd
    read_ssd(str(exported_ssp), validate=True)  # FMPy's own reader validates as well


def test_the_package_holds_the_fmus_connectors_connections_and_every_default(runtime_ssp, fmu_dir):
    runtime, exported_ssp = runtime_ssp
    files = {model: fmu_file_name(model, 2, runtime) for model in INSTANCES.values()}
    with zipfile.ZipFile(exported_ssp) as archive:
        names = archive.namelist()
        for model, file in files.items():  # the FMUs as built, byte for byte
            assert archive.read(f"resources/{file}") == (fmu_dir / file).read_bytes()
    assert names == ["SystemStructure.ssd", *sorted(f"resources/{f}" for f in files.values())]
    root = ET.fromstring(_ssd(exported_ssp))
    # the literal prefixes ssd:/ssc:/ssv: that ecos's parser looks for
    assert _ssd(exported_ssp).count(b"<ssd:Component ") == 3 and b"<ssc:Real />" in _ssd(exported_ssp)
    components = {c.get("name"): c for c in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS)}
    assert {n: c.get("source") for n, c in components.items()} == {
        n: f"resources/{files[m]}" for n, m in INSTANCES.items()}
    connections = [(f"{c.get('startElement')}.{c.get('startConnector')}",
                    f"{c.get('endElement')}.{c.get('endConnector')}")
                   for c in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", NS)]
    assert sorted(connections) == sorted(CONNECTIONS) and len(connections) == 21
    # every input connector is connected (FMPy's runner miswires unconnected ones, test_fmpy_ssp.py)
    connected = {target for _, target in connections}
    for name, component in components.items():
        for connector in component.iterfind("ssd:Connectors/ssd:Connector[@kind='input']", NS):
            assert f"{name}.{connector.get('name')}" in connected
    bindings = _bindings(root)
    for name, model in INSTANCES.items():
        md = read_model_description(str(fmu_dir / files[model]))
        connectors = {c.get("name"): c.get("kind")
                      for c in components[name].iterfind("ssd:Connectors/ssd:Connector", NS)}
        assert connectors == {v.name: v.causality for v in md.modelVariables
                              if v.causality in ("input", "output")}
        parameters = [v for v in md.modelVariables if v.causality == "parameter"]
        assert list(bindings[name]) == [v.name for v in parameters]
        for v in parameters:
            kind, text = bindings[name][v.name]
            assert kind == v.type
            expected = {"Real": lambda s: float(s), "Integer": int, "Boolean": lambda s: s}[v.type]
            assert expected(text) == expected(v.start), v.name
    assert bindings["controller"]["fuzzy"] == ("Boolean", "true")
    experiment = root.find("ssd:DefaultExperiment", NS).attrib
    assert experiment == {"startTime": "0.0", "stopTime": "6.0"}


def test_the_system_carries_openmodelicas_step_size_annotation(exported_ssp):
    """OMSimulator's command line needs it (docs/other-tools.md, *OpenModelica*); ecos, FMPy and
    libcosim run this very SSD (their tests), so they ignore it; the SSD still validates (above)."""
    system = ET.fromstring(_ssd(exported_ssp)).find("ssd:System", NS)
    annotations = system.findall("ssd:Annotations/ssc:Annotation", NS)
    assert [a.get("type") for a in annotations] == [OMS_ANNOTATION] == ["org.openmodelica"]
    master = annotations[0].find(f"{{{OMS}}}Annotations/{{{OMS}}}SimulationInformation/{{{OMS}}}FixedStepMaster")
    assert master.attrib == {"description": "oms-ma", "stepSize": "0.001"} and STEP_SIZE == 0.001
    assert list(system)[-1].tag == f"{{{NS['ssd']}}}Annotations"  # the last child of ssd:System


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_the_fmi3_fmus_write_fmi3s_initial_unknown_element(fmu_dir, fmi3_fmus, runtime, request):
    """``InitialUnknown``, as FMI 3.0 names it; OMSimulator was reported to look for FMI 2.0's
    ``InitialUnknowns`` in an FMI 3.0 FMU (docs/other-tools.md)."""
    if runtime == "c":
        request.getfixturevalue("standalone_fmus")
    for model in INSTANCES.values():
        with zipfile.ZipFile(fmu_dir / fmu_file_name(model, 3, runtime)) as archive:
            structure = ET.fromstring(archive.read("modelDescription.xml")).find("ModelStructure")
        tags = {child.tag for child in structure}
        assert "InitialUnknown" in tags and "InitialUnknowns" not in tags, (model, tags)


def test_the_export_is_reproducible(exported_ssp, fmu_dir, tmp_path):
    again = export_ssp(tmp_path / "again.ssp", fmu_dir)
    assert again.read_bytes() == exported_ssp.read_bytes()


def test_our_master_reproduces_its_own_result_from_the_ssp_exactly(runtime_ssp, fmu_dir):
    runtime, exported_ssp = runtime_ssp
    expected = master_result(fmu_dir, "gauss-seidel", runtime=runtime)
    loaded = read_ssp(exported_ssp)
    assert loaded.instances == tuple(INSTANCES)
    result = simulate(loaded, STOP, step=H, variables=COMPARED, progress=False)
    assert len(result) == round(STOP / H) + 1
    assert result.dtype == expected.dtype
    assert np.array_equal(result, expected)  # bit for bit


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_the_command_line_writes_the_package_with_the_chosen_values(fmu_dir, tmp_path, capsys, runtime, request):
    if runtime == "c":
        request.getfixturevalue("standalone_fmus")
    out = tmp_path / "smc.ssp"
    assert main(["export-ssp", "--out", str(out), "--fmus", str(fmu_dir), "--controller", "smc", "--runtime", runtime,
                 "--set", "plant.noise_std=0", "--set", "plant.m[2]=2"]) == 0
    assert str(out) in capsys.readouterr().out
    bindings = _bindings(ET.fromstring(_ssd(out)))
    assert bindings["controller"]["fuzzy"] == ("Boolean", "false")
    assert bindings["plant"]["noise_std"] == ("Real", "0.0")
    assert bindings["plant"]["m[2]"] == ("Real", "2.0")
    assert bindings["plant"]["m[1]"] == ("Real", "1.5")  # the other values stay the defaults
    loaded = read_ssp(out)
    assert {c.fmu_path.name for c in loaded.components()} == {fmu_file_name(m, 2, runtime) for m in INSTANCES.values()}
    assert loaded.start_values[next(r for r in loaded.start_values if str(r) == "plant.m[2]")] == 2.0


def test_the_command_line_rejects_an_unknown_variable(fmu_dir, tmp_path, capsys):
    assert main(["export-ssp", "--out", str(tmp_path / "x.ssp"), "--fmus", str(fmu_dir),
                 "--set", "plant.nonsense=1"]) == 2
    assert "nonsense" in capsys.readouterr().err
    assert not (tmp_path / "x.ssp").exists()
