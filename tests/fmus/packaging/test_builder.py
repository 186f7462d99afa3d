"""fmus.packaging and the modelDescription.xml of the adapter base: validity, facts, reproducibility,
what is embedded, self-containment (an FMU runs in a fresh virtual environment without this project)."""
from __future__ import annotations

import importlib.util
import json
import math
import os
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

import numpy as np

from fmi_harness import DEMOS, HERE, demo_fmu, model_description, run_in_fresh_venv, variables_by_name
from fmus.packaging import loader
from fmus.packaging.builder import build_fmu
from fmus.packaging.shim import compile_shim

ROOT = HERE.parents[1]


def _index(root: ET.Element) -> dict[str, str]:
    return {v.get("name"): str(i + 1) for i, v in enumerate(root.iter("ScalarVariable"))}


@pytest.mark.parametrize("name, shim", [("lag", True), ("counter", True), ("lag", False)])
def test_fmpy_validate_finds_no_problem(name, shim):
    assert validate_fmu(str(demo_fmu(name, status_shim=shim))) == []


def test_fmpy_validate_command_line_passes():
    result = subprocess.run([sys.executable, "-m", "fmpy.cli", "validate", str(demo_fmu())],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "No problems found" in result.stdout


def test_every_variable_has_a_description_and_every_real_a_defined_si_unit():
    root = model_description(demo_fmu())
    units = {u.get("name"): u.find("BaseUnit").attrib for u in root.iter("Unit")}
    assert units == {"1": {}, "1/s": {"s": "-1"}, "m": {"m": "1"}}
    for v in root.iter("ScalarVariable"):
        assert v.get("description")
        real = v.find("Real")
        if real is not None:
            assert real.get("unit") in units


def test_causality_variability_initial_and_start_values():
    variables = variables_by_name(model_description(demo_fmu()))
    k, gain, u, enable, x = (variables[n] for n in ("k", "gain[1]", "u", "enable", "x"))
    assert (k.get("causality"), k.get("variability"), k.get("initial")) == ("parameter", "fixed", "exact")
    assert gain.get("variability") == "tunable"
    assert (u.get("variability"), u.get("initial")) == ("continuous", None)
    assert u.find("Real").get("start") == "0.0"
    assert (enable.get("variability"), enable.find("Boolean").get("start")) == ("discrete", "true")
    assert (x.get("initial"), x.find("Real").get("start")) == ("calculated", None)
    assert variables["seed"].find("Integer").attrib == {"min": "0", "max": "1000", "start": "1"}
    assert variables["u_max"].find("Real").get("start") == "1000000.0"


def test_model_structure_states_the_true_dependencies():
    root = model_description(demo_fmu())
    index = _index(root)
    outputs = {u.get("index"): u.get("dependencies") for u in root.find("ModelStructure/Outputs")}
    assert outputs == {index["x"]: "", index["y[1]"]: index["u"], index["y[2]"]: index["u"],
                       index["enabled"]: index["enable"], index["steps"]: "",
                       index["library_version"]: ""}
    initial = {u.get("index"): u.get("dependencies").split()
               for u in root.find("ModelStructure/InitialUnknowns")}
    assert set(initial) == set(outputs)  # every output is calculated
    parameters = [index[n] for n in ("k", "x_start", "noise_std", "u_max", "seed", "gain[1]", "gain[2]")]
    assert initial[index["x"]] == parameters
    assert initial[index["y[1]"]] == parameters + [index["u"]]


def test_capability_flags_default_experiment_and_header():
    root = model_description(demo_fmu())
    cs = root.find("CoSimulation").attrib
    assert cs["modelIdentifier"] == "DemoLag"
    assert cs["canGetAndSetFMUstate"] == "true"
    assert cs["canHandleVariableCommunicationStepSize"] == "true"
    assert cs["canSerializeFMUstate"] == "false"
    assert cs["canBeInstantiatedOnlyOncePerProcess"] == "false"
    experiment = root.find("DefaultExperiment").attrib
    assert experiment == {"startTime": "0.0", "stopTime": "6.0", "stepSize": "0.001"}
    assert "generationDateAndTime" not in root.attrib
    assert root.get("variableNamingConvention") == "structured"
    assert root.get("description") == "Demo FMU of the adapter tests: a first-order lag with a feedthrough"


def test_the_guid_is_a_hash_of_the_description():
    first = model_description(demo_fmu()).get("guid")
    assert first == model_description(demo_fmu(status_shim=False)).get("guid")  # same interface
    assert first != model_description(demo_fmu("counter")).get("guid")


def test_the_fmu_is_self_contained_and_follows_pythonfmu_conventions():
    with zipfile.ZipFile(demo_fmu()) as archive:
        names = set(archive.namelist())
        loader_name = archive.read("resources/slavemodule.txt").decode()
        loader_source = archive.read(f"resources/{loader_name}.py")
        config = json.loads(archive.read("resources/loader.json"))
        requirements = archive.read("resources/requirements.txt").decode()
        infos = archive.infolist()
    assert requirements == f"numpy=={np.__version__}\n"   # demolib imports numpy: found, pinned
    assert loader_name.startswith("_fmu_DemoLag_")
    assert loader_source == Path(loader.__file__).read_bytes()  # the loader is a real module, verbatim
    assert config == {"module": "demo_slave", "class": "DemoLag",
                      "owned": ["demo_slave", "demolib", "fmus", "pythonfmu"]}
    for expected in ["resources/fmus/runtime/slave.py", "resources/fmus/runtime/variables.py",
                     "resources/demolib/lag.py", "resources/demo_slave.py", "resources/pythonfmu/fmi2slave.py",
                     "binaries/linux64/DemoLag.so", "binaries/linux64/libpythonfmu-export.so",
                     "binaries/win64/DemoLag.dll"]:
        assert expected in names
    sources = {n for n in names if n.startswith("resources/") and n.endswith(".py")}
    cached = {n for n in names if "__pycache__" in n}
    tag = sys.implementation.cache_tag   # the build's bytecode, one file per module, nothing else
    assert cached == {f"{n.rpartition('/')[0]}/__pycache__/{n.rpartition('/')[2][:-3]}.{tag}.pyc" for n in sources}
    assert [i.filename for i in infos] == sorted(i.filename for i in infos)
    assert {i.date_time for i in infos} == {(1980, 1, 1, 0, 0, 0)}


def test_only_the_modules_the_slave_imports_are_embedded():
    """No build tool, no module of the packages the slave does not import."""
    with zipfile.ZipFile(demo_fmu()) as archive:
        embedded = {n for n in archive.namelist() if n.startswith("resources/") and n.endswith(".py")}
    project = {n for n in embedded if n.split("/")[1] in ("fmus", "demolib", "demo_slave.py")}
    assert project == {"resources/demo_slave.py", "resources/demolib/__init__.py", "resources/demolib/lag.py",
                       *(f"resources/fmus/{m}.py" for m in ("__init__", "runtime/__init__", "runtime/access", "runtime/c_model",
                                                           "runtime/clock", "runtime/model_description",
                                                           "runtime/parameters", "runtime/phases", "runtime/slave",
                                                           "runtime/snapshot", "runtime/status", "runtime/store",
                                                           "runtime/table", "runtime/variables", "runtime/versions"))}
    assert "resources/pythonfmu/fmi2slave.py" in embedded and "resources/pythonfmu/deploy.py" not in embedded


def test_extra_requirements_follow_the_ones_found(tmp_path):
    module, package = DEMOS["lag"]
    built = build_fmu(module, tmp_path, packages=[package], requirements=["scipy>=1.11", " "])
    with zipfile.ZipFile(built) as archive:
        assert archive.read("resources/requirements.txt").decode() == f"numpy=={np.__version__}\nscipy>=1.11\n"


def test_two_builds_are_byte_identical(tmp_path, monkeypatch):
    """In this process (shim compiled anew) and in another one with another hash seed."""
    monkeypatch.setenv("FMUS_BUILD_CACHE", "off")   # compiled both times, not taken from the kept libraries
    module, package = DEMOS["lag"]
    compile_shim.cache_clear()
    first = build_fmu(module, tmp_path / "a", packages=[package])
    script = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); from fmus.packaging.builder import build_fmu; "
              f"build_fmu({str(module)!r}, {str(tmp_path / 'b')!r}, packages=[{str(package)!r}])")
    subprocess.run([sys.executable, "-c", script], check=True, timeout=120, cwd=tmp_path,
                   env={**os.environ, "PYTHONHASHSEED": "12345"})
    second = tmp_path / "b" / first.name
    assert first.read_bytes() == second.read_bytes()
    assert first.read_bytes() == demo_fmu().read_bytes()


def test_building_from_the_class_gives_the_same_fmu(tmp_path, monkeypatch):
    module, package = DEMOS["lag"]
    monkeypatch.syspath_prepend(str(package.parent))
    monkeypatch.syspath_prepend(str(HERE))
    import demo_slave  # noqa: E402  (needs demolib on the path, as any import of the slave would)

    built = build_fmu(demo_slave.DemoLag, tmp_path, packages=[package])
    assert built.read_bytes() == demo_fmu().read_bytes()
    # gone for good (monkeypatch.delitem would put them back at teardown, for later tests to see)
    for name in [n for n in sys.modules if n.partition(".")[0] in ("demo_slave", "demolib")]:
        del sys.modules[name]


def test_a_slave_module_inside_an_embedded_package_is_imported_by_its_dotted_name(tmp_path):
    package = tmp_path / "lagfmus"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "lag_fmu.py").write_text((HERE / "demo_slave.py").read_text())
    built = build_fmu(package / "lag_fmu.py", tmp_path / "out", packages=[package, DEMOS["lag"][1]])
    with zipfile.ZipFile(built) as archive:
        names = archive.namelist()
        config = json.loads(archive.read("resources/loader.json"))
    assert "resources/lagfmus/lag_fmu.py" in names and "resources/lag_fmu.py" not in names
    assert (config["module"], config["class"]) == ("lagfmus.lag_fmu", "DemoLag")
    assert validate_fmu(str(built)) == []
    result = simulate_fmu(str(built), stop_time=0.01, step_size=1e-3, start_values={"u": 1.0})
    assert result["steps"][-1] == 10


def test_the_builder_rejects_what_it_cannot_embed(tmp_path):
    module, package = DEMOS["lag"]
    with pytest.raises(ValueError, match="not a package folder"):
        build_fmu(module, tmp_path, packages=[HERE])
    with pytest.raises(ValueError, match="must be a Python source file"):
        build_fmu(HERE / "missing.py", tmp_path, packages=[package])
    fmus = tmp_path / "lagfmus"
    fmus.mkdir()
    (fmus / "__init__.py").write_text("")
    (fmus / "lag_fmu.py").write_text((HERE / "demo_slave.py").read_text())
    (fmus / "reexport.py").write_text("from lagfmus.lag_fmu import DemoLag\n")  # no FMU class of its own
    with pytest.raises(ValueError, match="expected exactly one FMU class"):
        build_fmu(fmus / "reexport.py", tmp_path, packages=[fmus, package])


def test_a_slave_that_imports_project_code_not_embedded_is_rejected(tmp_path, monkeypatch):
    (tmp_path / "extralib").mkdir()
    (tmp_path / "extralib" / "__init__.py").write_text("K = 2.0\n")
    slave = tmp_path / "needs_extralib.py"
    source = (HERE / "demo_slave.py").read_text()
    slave.write_text(source.replace("import demolib\n", "import demolib\nimport extralib\n"))
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ValueError, match=r"imports extralib from .*neither embedded nor installed"):
        build_fmu(slave, tmp_path / "out", packages=[DEMOS["lag"][1]])
    built = build_fmu(slave, tmp_path / "out", packages=[DEMOS["lag"][1], tmp_path / "extralib"])
    assert validate_fmu(str(built)) == []
    monkeypatch.delitem(sys.modules, "extralib", raising=False)


# ----------------------------------------------------------------------------- fresh venv

_FRESH_SCRIPT = textwrap.dedent("""
    import json, sys
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu
    result = simulate_fmu(sys.argv[1], stop_time=0.2, step_size=1e-3, start_values={"u": 1.0})
    print(json.dumps({"x": float(result["x"][-1]), "y1": float(result["y[1]"][-1]),
                      "steps": int(result["steps"][-1]), "problems": validate_fmu(sys.argv[1])}))
""")


@pytest.mark.slow
def test_an_fmu_runs_in_a_fresh_environment_with_only_fmpy_and_its_requirements(tmp_path, request):
    cache = Path(request.config.cache.mkdir("fmus_fresh_venv"))
    output = run_in_fresh_venv(demo_fmu(), _FRESH_SCRIPT, cache, tmp_path)
    values = json.loads(output.strip().splitlines()[-1])
    assert values["problems"] == []
    assert values["steps"] == 200 and values["y1"] == 1.0
    assert values["x"] == pytest.approx(1.0 - 0.5 * math.exp(-0.4), rel=1e-12)


def test_the_embedded_bytecode_is_what_the_fmu_imports():
    """Unchecked hash-based .pyc files (PEP 552) of exactly the embedded sources: loading the FMU
    compiles nothing, and the bytecode is that of the source beside it."""
    with zipfile.ZipFile(demo_fmu()) as archive:
        source = archive.read("resources/demolib/lag.py")
        pyc = archive.read(f"resources/demolib/__pycache__/lag.{sys.implementation.cache_tag}.pyc")
    flags = int.from_bytes(pyc[4:8], "little")
    assert pyc[:4] == importlib.util.MAGIC_NUMBER and flags == 0b01   # hash-based, not checked
    assert pyc[8:16] == importlib.util.source_hash(source)
