"""The parameter rules as data (plant/validate.py): one rule list per parameter class, one message
per kind, and the expansion the standalone FMUs' tables are made from."""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

from controller.fuzzy import FuzzyParameters
from controller.sliding_mode import ControllerParameters
from controller.trajectory import TrajectoryParameters
from plant.parameters import PlantParameters
from plant.validate import KINDS, TEMPLATES, Rule, checks

CLASSES = (PlantParameters, ControllerParameters, FuzzyParameters, TrajectoryParameters)
MODEL_H = Path(__file__).resolve().parents[2] / "fmus" / "c" / "standalone" / "model.h"


def test_the_kinds_are_those_of_the_standalone_table_in_its_order():
    enum = re.search(r"enum \{\s*(FMUS_RULE_FINITE.*?)\};", MODEL_H.read_text(), re.S).group(1)
    names = [name.lower() for name in re.findall(r"FMUS_RULE_(\w+)", enum)]
    assert tuple(names) == KINDS and set(TEMPLATES) == set(KINDS)


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_every_real_field_is_checked_finite_before_its_bounds(cls):
    fields = {f.name: f.default for f in dataclasses.fields(cls)}
    reals = [name for name, default in fields.items() if not isinstance(default, (bool, int))]
    assert sorted(rule.field for rule in cls.RULES if rule.kind == "finite") == sorted(reals)
    parts = [cls.RULES]
    if cls is ControllerParameters:   # the law's rules, then the fuzzy unit's
        own = cls.RULES[:-len(FuzzyParameters.RULES)]
        assert cls.RULES[len(own):] == FuzzyParameters.RULES
        parts = [own, FuzzyParameters.RULES]
    for rules in parts:
        kinds = [rule.kind for rule in rules]
        assert kinds == sorted(kinds, key=lambda kind: kind != "finite")
    assert all(rule.field in fields and (rule.other is None or rule.other in fields) for rule in cls.RULES)


def test_the_plant_checks_expand_vectors_element_by_element():
    expanded = checks(PlantParameters)
    on_links = [c for c in expanded if c.kind == "at_most"]
    assert [(c.name, c.index, c.other) for c in on_links] == [(f"k[{i}]", i, f"L[{i}]") for i in range(1, 5)]
    assert [c.name for c in expanded[:5]] == ["m[1]", "m[2]", "m[3]", "m[4]", "I[1]"]
    seed = [c for c in expanded if c.rule.field == "noise_seed"]
    assert [(c.kind, c.name, c.index) for c in seed] == [("non_negative_integer", "noise_seed", 0)]
    increasing = [c for c in checks(ControllerParameters) if c.kind == "increasing"]
    assert [(c.name, c.index) for c in increasing] == [("lambda_centers", 0), ("Gamma_centers", 0)]


def _violation(cls, check):
    """Values of ``cls`` that break ``check`` only (the others keep their defaults)."""
    field, i = check.rule.field, check.index
    default = getattr(cls(), field)
    bad = {"finite": float("nan"), "positive": 0.0, "non_negative": -1.5, "non_negative_integer": -3}[check.kind] \
        if check.kind not in ("at_most", "increasing") else None
    if check.kind == "at_most":
        bound = getattr(cls(), check.rule.other)[i - 1]
        bad = bound + 0.25
    if check.kind == "increasing":
        return {field: tuple(reversed(default))}
    if i == 0:
        return {field: bad}
    return {field: tuple(bad if j == i - 1 else v for j, v in enumerate(default))}


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_each_check_refuses_with_its_template_filled_in(cls):
    """Every expanded check of every class: a value that breaks it alone is refused with the
    kind's template, filled in as the standalone table fills it."""
    defaults = cls()
    for check in checks(cls):
        values = _violation(cls, check)
        with pytest.raises(ValueError) as caught:
            cls(**values)
        field_value = values[check.rule.field]
        if check.kind == "increasing":
            expected = check.template.format(name=check.name, values=repr(tuple(map(float, field_value))))
        else:
            value = field_value[check.index - 1] if check.index else field_value
            value = value if check.kind == "non_negative_integer" else float(value)
            other_value = None
            if check.other is not None:
                other_value = getattr(defaults, check.rule.other)[check.index - 1]
            expected = check.template.format(name=check.name, value=repr(value), i=check.index,
                                             other=check.other, other_value=repr(other_value))
        assert str(caught.value) == expected, check


@pytest.mark.parametrize("cls, values, message", [
    (PlantParameters, {"mu": -1}, "mu must be positive, got -1.0"),
    (PlantParameters, {"noise_seed": 2.5}, "noise_seed must be a non-negative integer, got 2.5"),
    (PlantParameters, {"noise_seed": True}, "noise_seed must be a non-negative integer, got True"),
    (PlantParameters, {"k": (0.48, 1.3, 0.48, 0.48)},
     "k[2] = 1.3 m lies beyond the end of link 2 (L[2] = 1.2 m): a link's centre of mass is on the link, "
     "0 < k[2] <= L[2]"),
    (PlantParameters, {"mu": -1, "m": (1.5, float("inf"), 1.5, 1.5)}, "m[2] must be finite, got inf"),
    (PlantParameters, {"mu": "x"}, "mu must be a number, got 'x'"),
    (PlantParameters, {"g": True}, "g must be a number, got True"),
    (PlantParameters, {"b": (1.0, 2.0)}, "b must have 4 elements, got 2: (1.0, 2.0)"),
    (ControllerParameters, {"Gamma_centers": (100, 150, 150, 300, 400)},
     "Gamma_centers must be strictly increasing, got (100.0, 150.0, 150.0, 300.0, 400.0)"),
    (ControllerParameters, {"T_filter": 0, "SF_e": -1.0}, "T_filter must be positive, got 0.0"),
    (TrajectoryParameters, {"circle_r": -0.4}, "circle_r must be positive, got -0.4"),
    (TrajectoryParameters, {"t_grasp": -1}, "t_grasp must be non-negative, got -1.0"),
])
def test_the_first_broken_rule_is_the_one_reported(cls, values, message):
    with pytest.raises(ValueError) as caught:
        cls(**values)
    assert str(caught.value) == message


def test_coercion_gives_the_defaults_types():
    p = PlantParameters(m=[1, 2, 3, 4], noise_seed=7.0, mu=1)
    assert p.m == (1.0, 2.0, 3.0, 4.0) and isinstance(p.noise_seed, int) and p.noise_seed == 7
    assert isinstance(p.mu, float)
    assert ControllerParameters(fuzzy=0).fuzzy is False


def test_an_unknown_kind_is_refused():
    @dataclasses.dataclass(frozen=True)
    class Odd:
        x: float = 1.0
        RULES = (Rule("huge", "x"),)

    with pytest.raises(ValueError, match="unknown rule kind 'huge'"):
        checks(Odd)
