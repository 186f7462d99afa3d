"""fmus.packaging.c_table: the FmuTable generated from an adapter class, as data and as C.

The test lag's adapters (tests/fmus/standalone/lag_fmu.py) are the tables' source; a table's C
is compiled with the standalone runtime's strict flags, and the declarations that do not fit a
table are refused with a message naming the class and what is wrong.
"""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from fmus.packaging import native
from fmus.packaging.c_table import render, rules_of, table_of
from fmus.runtime import INPUT, OUTPUT, PARAMETER, REAL, AdapterSlave, CModel, Variable

STANDALONE_TESTS = Path(__file__).resolve().parents[1] / "standalone"
sys.path.insert(0, str(STANDALONE_TESTS))
import lag_fmu  # noqa: E402  (the test lag's adapters, beside the standalone runtime's tests)
from lagmodel import Check, Rule  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
TOKEN = "{00000000-1111-2222-3333-444444444444}"


def test_the_table_of_an_adapter_binds_its_variables_model_and_rules():
    table = table_of(lag_fmu.TinyLag, TOKEN)
    cls = lag_fmu.TinyLag
    assert table.token == TOKEN and table.model_identifier == "TinyLag" and table.prefix == "lag"
    assert [v.name for v in table.variables] == [v.name for v in cls.table.variables]
    assert table.n_parameters == 15 and table.in_vr == (15, 16, 17) and table.out_vr == (18, 19, 20, 21)
    assert table.has_state and table.outputs_after_step and table.time_tolerance == 1e-9
    assert [v.name for v in table.variables if v.feedthrough] == ["u", "enable"]
    assert table.variables[cls.ref("u_bias")].min == -10.0 and table.variables[cls.ref("seed")].max == 1000.0
    assert table.log_categories == tuple(cls.log_categories)
    kinds = [(r.kind, r.name, r.vr, r.count, r.other, r.index, r.other_name) for r in table.rules]
    assert kinds[0] == ("positive", "k", 0, 1, 0, 0, None)
    assert ("at_most", "offset[2]", 5, 1, 7, 2, "limit[2]") in kinds
    assert ("increasing", "breakpoints", 9, 3, 0, 0, None) in kinds
    assert [k[1] for k in kinds] == ["k", "x_start", "gain[1]", "gain[2]", "offset[1]", "offset[2]", "limit[1]",
                                     "limit[2]", "x_max", "breakpoints", "delay"]   # the library's order
    assert all(r.message.startswith("ValueError: ") for r in table.rules)
    assert not table_of(lag_fmu.TinySource, TOKEN).has_state


def test_the_c_of_a_table_holds_every_double_exactly_and_compiles_cleanly(tmp_path):
    source = render(table_of(lag_fmu.TinyHeld, TOKEN))
    starts = [float.fromhex(h) for h in re.findall(r"(-?0x[0-9a-f.]+p[+-]\d+) /\*", source)]
    table = lag_fmu.TinyHeld.table
    expected = [x for v, start in zip(table.variables, table.start_values)
                for x in (float(start), float(v.min or 0.0), float(v.max or 0.0))]
    assert starts[:len(expected)] == expected
    assert "lag_advance," in source and "lag_advance" not in render(table_of(lag_fmu.TinySource, TOKEN))
    (tmp_path / "table.c").write_text(source)
    result = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-c", "-o",
                             str(tmp_path / "table.o"), f"-I{ROOT}", str(tmp_path / "table.c")],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


class Parameters:
    """A parameter dataclass stand-in: its RULES, whose module (this one) gives checks()."""

    RULES = (Rule("positive", "gain"),)


def checks(cls):
    return tuple(Check(rule, rule.field, 0, rule.other, TEMPLATE) for rule in cls.RULES)


TEMPLATE = 'gain must be "positive"?? got {value} \\ {{braces}} for \u00b5'


def _adapter(name, variables, parameter_class=None, c_model=CModel("lagmodel/native.c", "lag", outputs=("y",))):
    def hook(self, *args):
        pass
    return type(name, (AdapterSlave,), {
        "variables": variables, "c_model": c_model, "parameter_class": parameter_class, "__module__": __name__,
        **{h: hook for h in ("setup_model", "compute_outputs", "advance", "get_model_state", "set_model_state")}})


GAIN = Variable("gain", REAL, PARAMETER, unit="1", start=2.0, description="a gain")
U = Variable("u", REAL, INPUT, unit="1", start=0.0, description="an input")
Y = Variable("y", REAL, OUTPUT, unit="1", depends_on=(), description="an output")


def test_a_rule_message_with_quotes_trigraphs_backslashes_and_non_ascii_is_a_c_string_of_it(tmp_path):
    Rule.__module__ = __name__     # the rules' module is this one, whose checks() is above
    try:
        table = table_of(_adapter("Quoted", (GAIN, U, Y), Parameters), TOKEN)
    finally:
        Rule.__module__ = "lagmodel"
    source = render(table)
    (tmp_path / "table.c").write_text(source + '\n#include <string.h>\nint same(void) { return !strcmp('
                                      'fmus_table.rules[0].message, "ValueError: " "' +
                                      TEMPLATE.replace("\\", "\\\\").replace('"', '\\"').replace("?", "\\?")
                                      .replace("\u00b5", "\\302\\265") + '"); }\n')
    result = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-c", "-o",
                             str(tmp_path / "table.o"), f"-I{ROOT}", str(tmp_path / "table.c")],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "\\302\\265" in source and "\\?\\?" in source


@pytest.mark.parametrize("declaration,message", [
    (dict(c_model=None), "declares no c_model: a standalone FMU needs the model in C"),
    (dict(variables=(U, GAIN, Y)), "the parameters must come first in the table"),
])
def test_a_declaration_that_does_not_fit_a_table_is_refused(declaration, message):
    arguments = dict(variables=(GAIN, U, Y), c_model=CModel("lagmodel/native.c", "lag", outputs=("y",)))
    arguments.update(declaration)
    cls = _adapter("Unfit", arguments["variables"], c_model=arguments["c_model"])
    with pytest.raises(ValueError, match=message) as info:
        table_of(cls, TOKEN)
    assert "Unfit" in str(info.value)


@pytest.mark.parametrize("template,message", [
    ("{name!r} is bad", "without conversions or format specifications"),
    ("{value:.3f} is bad", "without conversions or format specifications"),
    ("{whatever} is bad", "the C checker knows only"),
])
def test_a_rule_template_the_c_checker_cannot_fill_is_refused(template, message, monkeypatch):
    monkeypatch.setattr(sys.modules[__name__], "TEMPLATE", template)
    monkeypatch.setattr(Rule, "__module__", __name__)
    with pytest.raises(ValueError, match=message):
        rules_of(_adapter("Templated", (GAIN, U, Y), Parameters))


def test_a_rule_of_a_kind_the_c_checker_does_not_know_is_refused(monkeypatch):
    monkeypatch.setattr(Rule, "__module__", __name__)
    monkeypatch.setattr(Parameters, "RULES", (Rule("prime", "gain"),))
    with pytest.raises(ValueError, match="the rule kind 'prime' \\(on gain\\) is none the C checker knows"):
        rules_of(_adapter("Prime", (GAIN, U, Y), Parameters))


def test_rules_whose_library_gives_no_checks_are_refused(monkeypatch):
    monkeypatch.setattr(Rule, "__module__", "fmus")        # a module without checks()
    with pytest.raises(ValueError, match="has no checks\\(\\), which the C table is made from"):
        rules_of(_adapter("Unchecked", (GAIN, U, Y), Parameters))
