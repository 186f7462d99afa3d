"""The twins' layouts (plant/layout.py) and the generated C headers (scripts/layouts.py)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from plant.layout import Header, Layout, array, enum, parameter_layout, parameter_values
from plant.parameters import PlantParameters

ROOT = Path(__file__).resolve().parents[2]


def _script():
    spec = importlib.util.spec_from_file_location("layouts_script", ROOT / "scripts" / "layouts.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_committed_header_is_up_to_date():
    stale = [header.path for header in _script().headers() if not header.is_current()]
    assert stale == [], f"out of date: {stale}: run python scripts/layouts.py"


def test_the_script_checks_and_rewrites(tmp_path, monkeypatch, capsys):
    script = _script()
    import plant.layout as layout
    header = Header("plant/example_layout.h", "An example.", lambda: [enum("EX", Layout(("a", 2), ("b", 1)), "x")])
    monkeypatch.setattr(layout, "ROOT", tmp_path)
    (tmp_path / "plant").mkdir()
    monkeypatch.setattr(script, "headers", lambda: [header])
    assert script.main(["--check"]) == 1 and "plant/example_layout.h is out of date" in capsys.readouterr().err
    assert script.main([]) == 0 and header.is_current()
    assert script.main(["--check"]) == 0
    text = (tmp_path / "plant" / "example_layout.h").read_text()
    assert "EX_A = 0,   /* [2] */\n    EX_B = 2,\n    EX_SIZE = 3\n" in text and "#ifndef PLANT_EXAMPLE_LAYOUT_H" in text


def test_a_layout_from_flat_names_and_its_offsets():
    layout = Layout.of_names(["theta[1]", "theta[2]", "load_mass", "tip1_x", "F[1]", "F[2]", "F[3]"])
    assert layout.fields == (("theta", 2), ("load_mass", 1), ("tip1_x", 1), ("F", 3))
    assert (layout.offset("F"), layout.size, layout.count("theta")) == (4, 7, 2)
    assert layout.names() == ("theta[1]", "theta[2]", "load_mass", "tip1_x", "F[1]", "F[2]", "F[3]")
    with pytest.raises(ValueError, match="in order"):
        Layout.of_names(["a[2]"])
    with pytest.raises(ValueError, match="repeated"):
        Layout(("a", 1), ("a", 2))
    with pytest.raises(ValueError, match="same C name"):
        enum("X", Layout(("I", 1), ("i", 1)), "two names, one C name")


def test_the_parameters_flatten_as_the_fmus_parameter_variables():
    layout = parameter_layout(PlantParameters)
    values = parameter_values(PlantParameters(noise_seed=9))
    assert layout.size == len(values) == 41
    assert values[layout.offset("noise_seed")] == 9.0 and values[layout.offset("k") + 1] == 0.48
    assert layout.names()[:5] == ("m[1]", "m[2]", "m[3]", "m[4]", "I[1]")


def test_arrays_hold_exact_literals():
    text = array("double", "X", (0.1, -2.0), "two")
    assert "static const double X[2] = {0x1.999999999999ap-4, -0x1.0000000000000p+1};" in text
