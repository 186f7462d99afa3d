"""The FmuTable of a standalone FMU (fmus/c/standalone/model.h): its C, generated from the adapter class.

One table, two runtimes: the C table binds the FMI layer to the model from the very data the
modelDescription is written from and the Python runtime checks with: the adapter's
:class:`~fmus.runtime.table.VariableTable` (names, types, causality, variability, starts,
bounds, feedthrough), its ``c_model`` declaration (the functions' prefix, the model's inputs and
values, whether it has a state), ``outputs_after_step``, ``time_tolerance``, its log categories,
the parameter rules of its ``parameter_class`` and the token of this build's modelDescription.

:func:`table_of` gathers them into a :class:`Table` (plain data, checked), :func:`render` writes
its C. The rules are the library's own data: the module that defines the class of the
``parameter_class.RULES`` (``plant.validate``) gives ``checks(parameter_class)``, one check per
variable in the order the library makes them (a vector's rule element by element, an
``increasing`` one on the whole vector), each with its kind (``check.rule.kind``), its variable's
name, the element's index, its bound's name (``at_most``) and its message template. The build
side imports no library: the module is the one already loaded with the adapter.
"""
from __future__ import annotations

import string
import sys
from dataclasses import dataclass
from typing import Sequence

from fmus.runtime.variables import (BOOLEAN, CONTINUOUS, DISCRETE, FIXED, INPUT, INTEGER, OUTPUT, PARAMETER, REAL,
                                    TUNABLE)

__all__ = ["RULE_KINDS", "TEMPLATE_FIELDS", "TableVariable", "TableRule", "Table", "table_of", "rules_of", "render",
           "table_file_name"]

#: The kinds of rule the C checker knows (model.h's FMUS_RULE_...), in its enum's order.
RULE_KINDS = ("finite", "positive", "non_negative", "non_negative_integer", "at_most", "increasing")
#: The fields a rule's message template may use.
TEMPLATE_FIELDS = frozenset({"name", "value", "i", "other", "other_value", "values"})
#: The exception a rule that fails raises in the library (its dataclass's __post_init__).
RULE_EXCEPTION = "ValueError"

_TYPES = {REAL: "FMUS_REAL", INTEGER: "FMUS_INTEGER", BOOLEAN: "FMUS_BOOLEAN"}
_CAUSALITIES = {PARAMETER: "FMUS_PARAMETER", INPUT: "FMUS_INPUT", OUTPUT: "FMUS_OUTPUT"}
_VARIABILITIES = {FIXED: "FMUS_FIXED", TUNABLE: "FMUS_TUNABLE", DISCRETE: "FMUS_DISCRETE",
                  CONTINUOUS: "FMUS_CONTINUOUS"}
NO_OUTPUT = 0xFFFFFFFF


@dataclass(frozen=True)
class TableVariable:
    """One FmuVariable: the table's variable as the C layer sees it."""

    name: str
    type: str
    causality: str
    variability: str
    feedthrough: bool
    start: float
    min: float | None
    max: float | None


@dataclass(frozen=True)
class TableRule:
    """One FmuRule: a rule on one element (or, ``increasing``, on a vector of ``count``)."""

    kind: str
    vr: int
    count: int
    other: int
    index: int
    name: str
    other_name: str | None
    message: str


@dataclass(frozen=True)
class Table:
    """Everything the FMI layer knows of one FMU (model.h's FmuTable), as plain data."""

    model_identifier: str
    token: str
    variables: tuple[TableVariable, ...]
    n_parameters: int
    rules: tuple[TableRule, ...]
    in_vr: tuple[int, ...]
    out_vr: tuple[int, ...]
    has_state: bool
    outputs_after_step: bool
    time_tolerance: float
    log_categories: tuple[str, ...]
    prefix: str


def _checked_template(message, who: str) -> str:
    if not isinstance(message, str):
        raise ValueError(f"{who}: a rule's message must be a str.format template, not {message!r}")
    try:
        parsed = list(string.Formatter().parse(message))
    except ValueError as e:
        raise ValueError(f"{who}: the rule message {message!r} is no format template: {e}") from None
    for _, field, spec, conversion in parsed:
        if field is None:
            continue
        if field not in TEMPLATE_FIELDS or spec or conversion:
            used = f"{{{field}}}{'!' + conversion if conversion else ''}{':' + spec if spec else ''}"
            raise ValueError(f"{who}: the rule message {message!r} uses {used}: the C checker knows only "
                             f"{', '.join('{' + f + '}' for f in sorted(TEMPLATE_FIELDS))}, without conversions "
                             f"or format specifications")
    return message


def _library_checks(parameter_class) -> tuple:
    """``checks(parameter_class)`` of the module that defines the class of its rules."""
    rules = getattr(parameter_class, "RULES", ()) or ()
    if not rules:
        return ()
    module = sys.modules.get(type(rules[0]).__module__)
    checks = getattr(module, "checks", None)
    if checks is None:
        raise ValueError(f"{parameter_class.__name__}: the module of its rules "
                         f"({type(rules[0]).__module__}) has no checks(), which the C table is made from")
    return tuple(checks(parameter_class))


def rules_of(cls) -> tuple[TableRule, ...]:
    """The checks of ``cls.parameter_class``'s rules on ``cls``'s table (none without a parameter
    class or rules)."""
    who, table = cls.__name__, cls.table
    parameter_class = getattr(cls, "parameter_class", None)
    out = []

    def ref(name: str) -> int:
        try:
            vr = table.ref(name)
        except KeyError:
            raise ValueError(f"{who}: a parameter rule checks {name!r}, which is no variable of the table") from None
        if table[vr].causality != PARAMETER:
            raise ValueError(f"{who}: a parameter rule checks {name}, which is no parameter")
        return vr

    for check in _library_checks(parameter_class) if parameter_class is not None else ():
        kind = check.rule.kind
        if kind not in RULE_KINDS:
            raise ValueError(f"{who}: the rule kind {kind!r} (on {check.name}) is none the C checker knows "
                             f"({', '.join(RULE_KINDS)})")
        message = f"{RULE_EXCEPTION}: {_checked_template(check.template, who)}"
        if kind == "increasing":
            try:
                vrs = table.refs(check.name)
            except KeyError:
                raise ValueError(f"{who}: the increasing rule checks {check.name!r}, which is no vector of the "
                                 f"table") from None
            if list(vrs) != list(range(vrs[0], vrs[0] + len(vrs))):
                raise ValueError(f"{who}: the increasing rule's {check.name} is not a run of value references")
            out.append(TableRule(kind, ref(table[vrs[0]].name), len(vrs), 0, 0, check.name, None, message))
            continue
        if (kind == "at_most") != (check.other is not None):
            raise ValueError(f"{who}: the rule {kind} on {check.name} "
                             f"{'needs' if kind == 'at_most' else 'takes no'} bound")
        out.append(TableRule(kind, ref(check.name), 1, ref(check.other) if check.other else 0, int(check.index),
                             check.name, check.other, message))
    return tuple(out)


def table_of(cls, token: str) -> Table:
    """The table of the adapter class ``cls`` for a build whose modelDescription has ``token``.

    Raises
    ------
    ValueError
        If ``cls`` declares no C model, its parameters do not come first, or a rule does not fit.
    """
    who = cls.__name__
    declared, table = cls.c_model, cls.table
    if declared is None:
        raise ValueError(f"{who} declares no c_model: a standalone FMU needs the model in C")
    n_parameters = next((vr for vr, v in enumerate(table) if v.causality != PARAMETER), len(table))
    late = [v.name for v in table.variables[n_parameters:] if v.causality == PARAMETER]
    if late:
        raise ValueError(f"{who}: the parameters must come first in the table (the model takes them in that "
                         f"order), but {', '.join(late)} follow other variables")
    variables = tuple(TableVariable(
        v.name, v.type, v.causality, v.variability, vr in table.feedthrough,
        float(start), None if v.min is None else float(v.min), None if v.max is None else float(v.max))
        for vr, (v, start) in enumerate(zip(table.variables, table.start_values)))
    return Table(model_identifier=cls.model_identifier, token=token, variables=variables, n_parameters=n_parameters,
                 rules=rules_of(cls), in_vr=tuple(table.ref(name) for name in declared.inputs),
                 out_vr=tuple(NO_OUTPUT if name is None else table.ref(name) for name in declared.outputs),
                 has_state=bool(declared.has_state), outputs_after_step=bool(cls.outputs_after_step),
                 time_tolerance=float(cls.time_tolerance), log_categories=tuple(cls.log_categories or ()),
                 prefix=declared.prefix)


def table_file_name(model_identifier: str) -> str:
    """The generated table's file in the FMU's sources/ (``DualArmPlant_table.c``)."""
    return f"{model_identifier}_table.c"


# ----------------------------------------------------------------------------- C


def _c_string(text: str | None) -> str:
    """A C string literal of ``text`` (UTF-8; escapes for quotes, backslashes, '?' (no trigraph)
    and every byte outside printable ASCII), or NULL."""
    if text is None:
        return "NULL"
    out = []
    for byte in text.encode("utf-8"):
        char = chr(byte)
        if char in '"\\?':
            out.append("\\" + char)
        elif 0x20 <= byte < 0x7F:
            out.append(char)
        else:
            out.append(f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def _c_double(x: float) -> str:
    """A C99 hexadecimal literal of ``x`` (exact), with its repr."""
    return f"{float(x).hex()} /* {float(x)!r} */"


def _array(kind: str, name: str, rows: Sequence[str]) -> list[str]:
    if not rows:
        return []
    return [f"static const {kind} {name}[] = {{", *(f"    {row}," for row in rows), "};", ""]


def render(table: Table, source: str = "the adapter's table") -> str:
    """The C of ``table``: the model functions' declarations and ``fmus_table``."""
    p = table.prefix
    variables = [f"{{{_c_string(v.name)}, {_TYPES[v.type]}, {_CAUSALITIES[v.causality]}, "
                 f"{_VARIABILITIES[v.variability]}, {int(v.feedthrough)}, {_c_double(v.start)}, "
                 f"{int(v.min is not None)}, {int(v.max is not None)}, {_c_double(v.min or 0.0)}, "
                 f"{_c_double(v.max or 0.0)}}}" for v in table.variables]
    rules = [f"{{FMUS_RULE_{r.kind.upper()}, {r.vr}, {r.count}, {r.other}, {r.index}, {_c_string(r.name)}, "
             f"{_c_string(r.other_name)}, {_c_string(r.message)}}}" for r in table.rules]
    lines = [
        f"/* The FmuTable of {table.model_identifier}, generated by fmus.packaging.c_table from {source}:",
        " * do not edit (see fmus/c/standalone/model.h). */",
        '#include "fmus/c/standalone/model.h"',
        "",
        f"size_t {p}_size(void);",
        f"int {p}_setup(void *model, const double *parameters, int keep_state);",
        f"int {p}_evaluate(void *model, double t, const double *in, double *out);",
        *([f"int {p}_advance(void *model, double t, double h, double end, const double *in, double *out);"]
          if table.has_state else []),
        f"void {p}_explain(const void *model, int code, double t, double h, const double *in, int *status, "
        f"char *text, size_t size);",
        "",
        *_array("FmuVariable", "variables", variables),
        *_array("FmuRule", "rules", rules),
        *_array("unsigned", "in_vr", [str(vr) for vr in table.in_vr]),
        *_array("unsigned", "out_vr", ["FMUS_NO_OUTPUT" if vr == NO_OUTPUT else str(vr) for vr in table.out_vr]),
        *_array("char *const", "log_categories", [_c_string(c) for c in table.log_categories]),
        "const FmuTable fmus_table = {",
        f"    {_c_string(table.model_identifier)},",
        f"    {_c_string(table.token)},",
        f"    {'variables' if variables else 'NULL'}, {len(variables)},",
        f"    {table.n_parameters},",
        f"    {'rules' if rules else 'NULL'}, {len(rules)},",
        f"    {'in_vr' if table.in_vr else 'NULL'}, {len(table.in_vr)},",
        f"    {'out_vr' if table.out_vr else 'NULL'}, {len(table.out_vr)},",
        f"    {int(table.has_state)},",
        f"    {int(table.outputs_after_step)},",
        f"    {_c_double(table.time_tolerance)},",
        f"    {'log_categories' if table.log_categories else 'NULL'}, {len(table.log_categories)},",
        f"    {p}_size,",
        f"    {p}_setup,",
        f"    {p}_evaluate,",
        f"    {p + '_advance' if table.has_state else 'NULL'},",
        f"    {p}_explain,",
        "};",
        "",
    ]
    return "\n".join(lines)
