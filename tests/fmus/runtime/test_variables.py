"""The variable table (fmus.runtime.variables, .table) and the class-level checks of the adapter base."""
from __future__ import annotations

import math

import pytest

from fmus.runtime import AdapterSlave
from fmus.runtime.table import check_table, flatten
from fmus.runtime.variables import (BOOLEAN, INPUT, INTEGER, OUTPUT, PARAMETER, REAL, TUNABLE, Variable,
                                    base_unit, vector)


@pytest.mark.parametrize("unit, exponents", [
    ("1", {}),
    ("rad", {"rad": 1}),
    ("rad/s", {"s": -1, "rad": 1}),
    ("N.m", {"kg": 1, "m": 2, "s": -2}),
    ("N", {"kg": 1, "m": 1, "s": -2}),
    ("kg.m2", {"kg": 1, "m": 2}),
    ("N.m.s/rad", {"kg": 1, "m": 2, "s": -1, "rad": -1}),
    ("m/s2", {"m": 1, "s": -2}),
    ("1/s", {"s": -1}),
    ("s-1", {"s": -1}),
])
def test_base_units(unit, exponents):
    assert base_unit(unit) == exponents


@pytest.mark.parametrize("unit", ["", " m", "m//s", "m/s/s", "furlong", "m..s", "2m", None])
def test_bad_units_are_rejected(unit):
    with pytest.raises(ValueError):
        base_unit(unit)


def test_defaults_follow_causality_and_type():
    p = Variable("mu", REAL, PARAMETER, unit="1", start=0.3, description="friction")
    assert (p.variability, p.initial) == ("fixed", "exact")
    u = Variable("u", REAL, INPUT, unit="N.m", start=0, description="torque")
    assert (u.variability, u.initial, u.start) == ("continuous", None, 0.0)
    assert isinstance(u.start, float)
    grip = Variable("grip", BOOLEAN, INPUT, start=False, description="held")
    assert grip.variability == "discrete"
    y = Variable("y", REAL, OUTPUT, unit="m", depends_on=[], description="out")
    assert (y.variability, y.initial, y.depends_on) == ("continuous", "calculated", ())


@pytest.mark.parametrize("kwargs, message", [
    (dict(name="a", type=REAL, causality=PARAMETER, start=1.0, description="d"), "needs a unit"),
    (dict(name="a", type=INTEGER, causality=PARAMETER, start=1, unit="1", description="d"), "no unit"),
    (dict(name="a", type=REAL, causality=PARAMETER, unit="m", description="d"), "start value is required"),
    (dict(name="a", type=REAL, causality=INPUT, unit="m", description="d"), "start value is required"),
    (dict(name="a", type=REAL, causality=OUTPUT, unit="m", description="d"), "must declare depends_on"),
    (dict(name="a", type=REAL, causality=OUTPUT, unit="m", depends_on=(), start=1.0, description="d"),
     "has no start value"),
    (dict(name="a", type=INTEGER, causality=INPUT, start=1, variability="continuous", description="d"),
     "cannot be continuous"),
    (dict(name="a", type=REAL, causality=PARAMETER, unit="m", start=1.0, variability="continuous",
          description="d"), "fixed or tunable"),
    (dict(name="a", type=REAL, causality=INPUT, unit="m", start=1.0, variability="tunable",
          description="d"), "continuous or discrete"),
    (dict(name="a", type=REAL, causality=INPUT, unit="m", start=1.0, initial="exact", description="d"),
     "not allowed"),
    (dict(name="a", type=REAL, causality=INPUT, unit="m", start=1.0, depends_on=(), description="d"),
     "only outputs"),
    (dict(name="theta[1", type=REAL, causality=INPUT, unit="m", start=1.0, description="d"),
     "structured name"),
    (dict(name="a", type=REAL, causality=PARAMETER, unit="m", start=math.nan, description="d"), "not finite"),
    (dict(name="a", type=REAL, causality=PARAMETER, unit="m", start=2.0, max=1.0, description="d"),
     "outside"),
    (dict(name="a", type=REAL, causality=PARAMETER, unit="m", start=2.0, description=" "), "description"),
    (dict(name="a", type="String", causality=PARAMETER, start="x", description="d"), "type must be"),
    (dict(name="a", type=INTEGER, causality=PARAMETER, start=2**40, description="d"), "fmi2Integer"),
    (dict(name="a", type=BOOLEAN, causality=PARAMETER, start=1, description="d"), "not a bool"),
])
def test_illegal_entries_are_rejected_when_made(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Variable(**kwargs)


def test_only_name_type_and_causality_are_positional():
    with pytest.raises(TypeError):
        Variable("a", REAL, PARAMETER, "description")


def test_vectors_use_structured_names_and_format_their_fields():
    theta = vector("theta", 4, REAL, OUTPUT, unit="rad", depends_on=("u[{i}]",),
                   description="angle of joint {i}")
    assert [v.name for v in theta] == ["theta[1]", "theta[2]", "theta[3]", "theta[4]"]
    assert theta[2].description == "angle of joint 3" and theta[2].depends_on == ("u[3]",)
    starts = vector("m", 2, REAL, PARAMETER, unit="kg", start=(1.0, 2.0), description="mass {i}")
    assert [v.start for v in starts] == [1.0, 2.0]
    coupled = vector("y", 2, REAL, OUTPUT, unit="1", description="y",
                     depends_on=lambda i: [f"u[{j}]" for j in range(1, i + 1)])
    assert coupled[1].depends_on == ("u[1]", "u[2]")
    with pytest.raises(ValueError, match="3 start values for 2"):
        vector("m", 2, REAL, PARAMETER, unit="kg", start=(1.0, 2.0, 3.0), description="mass")


def test_tables_are_checked_as_a_whole():
    u = vector("u", 2, REAL, INPUT, unit="N.m", start=0.0, description="torque {i}")
    ok = flatten([u, Variable("y", REAL, OUTPUT, unit="N.m", depends_on=("u[1]",), description="y")])
    check_table(ok)
    with pytest.raises(ValueError, match="declared twice"):
        check_table(ok + ok[:1])
    with pytest.raises(ValueError, match="not an input"):
        check_table(flatten([u, Variable("y", REAL, OUTPUT, unit="1", depends_on=("v",), description="y")]))
    with pytest.raises(ValueError, match="are not 1..2"):
        check_table((u[0], Variable("u[3]", REAL, INPUT, unit="N.m", start=0.0, description="u3")))
    with pytest.raises(TypeError):
        flatten([u, "theta"])


def _hooks():
    return {name: (lambda self, *args: None) for name in
            ("setup_model", "compute_outputs", "advance", "get_model_state", "set_model_state")}


def test_a_concrete_fmu_must_implement_every_hook():
    hooks = _hooks()
    del hooks["advance"]
    with pytest.raises(TypeError, match="must implement the hooks advance"):
        type("Incomplete", (AdapterSlave,), {"variables": (), **hooks})


def test_a_tunable_parameter_requires_parameters_changed():
    table = (Variable("g", REAL, PARAMETER, unit="1", start=1.0, variability=TUNABLE, description="gain"),)
    with pytest.raises(TypeError, match=r"tunable parameters \(g\) but does not implement"):
        type("Untunable", (AdapterSlave,), {"variables": table, **_hooks()})
    tunable = type("Tunable", (AdapterSlave,), {"variables": table, **_hooks(),
                                                "parameters_changed": lambda self, names: None})
    assert tunable.model_identifier == "Tunable"


def test_value_references_are_table_positions():
    table = (*vector("u", 2, REAL, INPUT, unit="1", start=0.0, description="u"),
             Variable("y", REAL, OUTPUT, unit="1", depends_on=("u[2]",), description="y"))
    cls = type("Refs", (AdapterSlave,), {"variables": table, **_hooks()})
    assert cls.refs("u") == (0, 1) and cls.ref("y") == 2
    with pytest.raises(KeyError, match="no variable 'z'"):
        cls.ref("z")
    slave = cls(instance_name="direct")  # usable without FMI too
    assert list(slave.values) == [0.0, 0.0, 0.0] and slave.get_vector("u") == [0.0, 0.0]
