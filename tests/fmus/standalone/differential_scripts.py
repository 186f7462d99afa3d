"""The call sequences of the differential host (differential.py): what a host may do to an FMU,
careless calls included. Each is a function of a :class:`~differential.Driver`; it returns False
where the FMU lacks a variable it needs (then it is not run). These name variables by their role;
those that need a model's own variables are in differential_model_scripts.py. :data:`SCRIPTS`
has both.
"""
from __future__ import annotations

import math

H = 0.1
NAN, INF = math.nan, math.inf
OUT_OF_TABLE, MINUS_ONE = 99999, 4294967295   # no variable; -1 as pythonfmu reads it


def _roles(d, *roles):
    names = [d.role(role) for role in roles]
    return None if None in names else names


def _outputs(d, c):
    """Every output, by type."""
    for kind in ("Real", "Boolean"):
        names = [n for n, v in d.variables.items() if v.causality == "output" and d.kind(n) == kind]
        if names:
            d.get(c, names)


def _steps(d, c, n, t=0.0, h=H):
    for k in range(n):
        d.step(c, t + k * h, h)
        _outputs(d, c)
    return t + n * h


# ---------------------------------------------------------------- the life cycle

def happy_path(d):
    if not (names := _roles(d, "input")):
        return False
    c = d.started()
    _outputs(d, c)
    d.set(c, names, [1.0])
    _outputs(d, c)
    _steps(d, c, 5)
    d.simple(c, "Terminate")
    d.free(c)


def reads_before_and_during_initialization(d):
    if not (names := _roles(d, "input", "fixed")):
        return False
    u, fixed = names
    c = d.instantiate()
    _outputs(d, c)                      # Instantiated: the starts
    d.enter(c)
    d.get(c, [], "Real")                # a read of nothing sets the model up too
    _outputs(d, c)
    d.set(c, [u], [0.5])
    d.set(c, [fixed], [1.5])            # fixed parameters may change until exitInitializationMode
    _outputs(d, c)
    d.simple(c, "ExitInitializationMode")
    _outputs(d, c)
    _steps(d, c, 2)
    d.free(c)


def enter_and_exit_twice(d):
    c = d.instantiate()
    d.enter(c)
    d.enter(c)
    d.simple(c, "ExitInitializationMode")
    d.simple(c, "ExitInitializationMode")
    _steps(d, c, 1)
    d.free(c)


def setup_experiment_in_step_mode(d):
    c = d.started()
    _steps(d, c, 1)
    if d.fmi == 2:
        d.setup_experiment(c, 5.0)      # the base resets its clock in any phase
    else:
        d.enter(c, 5.0)
        d.simple(c, "ExitInitializationMode")
    d.step(c, 0.1, H)
    d.step(c, 5.0, H)
    _outputs(d, c)
    d.free(c)


def start_time_not_finite(d):
    c = d.instantiate()
    d.enter(c, NAN)
    d.simple(c, "ExitInitializationMode")
    d.step(c, 0.0, H)
    d.free(c)


def terminate_then_everything(d):
    if not (names := _roles(d, "input", "integer", "boolean_input")):
        return False
    u, integer, boolean = names
    c = d.started()
    _steps(d, c, 1)
    d.simple(c, "Terminate")
    d.set(c, [u], [3.0])
    d.set(c, [integer, OUT_OF_TABLE], [3, 4], "Integer")
    d.set(c, [boolean], [1])
    d.set(c, [], [], "Real")
    _outputs(d, c)
    d.step(c, 0.1, H)
    d.simple(c, "Terminate")
    d.simple(c, "Reset")
    d.set(c, [u], [3.0])
    _outputs(d, c)
    d.enter(c)
    d.simple(c, "ExitInitializationMode")
    _steps(d, c, 2)
    d.free(c)


# ---------------------------------------------------------------- values

def wrong_value_references(d):
    if not (names := _roles(d, "output", "integer", "boolean_input")):
        return False
    output, integer, boolean = names
    c = d.started()
    d.get(c, [output, d.vr(integer), OUT_OF_TABLE, MINUS_ONE], "Real")
    d.get(c, [d.vr(output)], "Integer")
    d.get(c, [d.vr(output), d.vr(integer)], "Boolean")
    d.set(c, [d.vr(boolean)], [1.0], "Real")
    d.step(c, 0.0, H)                   # the error state refuses it
    _outputs(d, c)
    d.free(c)


def set_an_output(d):
    if not (names := _roles(d, "output")):
        return False
    c = d.started()
    d.set(c, names, [2.0])
    d.step(c, 0.0, H)
    d.free(c)
    if (boolean := d.role("boolean_output")) is not None:
        c = d.started()
        d.set(c, [boolean], [1])
        d.free(c)


def fixed_parameter_after_initialization(d):
    if not (names := _roles(d, "fixed", "integer")):
        return False
    fixed, integer = names
    c = d.started()
    d.set(c, [fixed], [3.0])
    d.set(c, [integer], [2])
    d.step(c, 0.0, H)
    d.free(c)


def non_finite_inputs(d):
    if not (names := _roles(d, "input")):
        return False
    c = d.started()
    d.set(c, names, [NAN])
    d.set(c, names, [-INF])
    _outputs(d, c)
    d.step(c, 0.0, H)
    d.free(c)


def several_problems_in_one_set(d):
    if not (names := _roles(d, "output", "fixed", "input")):
        return False
    output, fixed, u = names
    c = d.started()
    d.set(c, [output, fixed, u, OUT_OF_TABLE], [1.0, 2.0, NAN, 4.0], "Real")
    d.get(c, [u])                       # nothing applied
    d.free(c)


def bounds(d):
    names = _roles(d, "bounded_input")
    integer = d.role("bounded_integer")
    if not names and integer is None:
        return False
    c = d.instantiate()
    d.enter(c)
    if names:
        d.set(c, names, [1e3])
        d.set(c, names, [-1e3])
    if integer is not None:
        d.set(c, [integer], [-1])
        d.set(c, [integer], [2 ** 31 - 1])
    d.simple(c, "ExitInitializationMode")
    d.free(c)


def booleans_are_truth_values(d):
    if not (names := _roles(d, "boolean_input")):
        return False
    c = d.started()
    d.set(c, names, [2])
    d.get(c, names)
    _outputs(d, c)
    d.set(c, names, [0])
    d.get(c, names)
    d.free(c)


def types_without_variables(d):
    if not (names := _roles(d, "output")):
        return False
    c = d.started()
    if d.fmi == 2:
        d.get(c, [names[0], OUT_OF_TABLE], "String")
        d.get(c, [], "String")
        d.set(c, [names[0]], [b"x"], "String")
    else:
        d.get(c, [names[0], MINUS_ONE], "Int64")
        d.set(c, [names[0]], [1], "UInt64")
        d.get(c, [names[0]], "String")
        d.set(c, [names[0]], [b"x"], "String")
        d.get(c, [], "Int64")
    d.step(c, 0.0, H)
    d.free(c)


def fmi3_time(d):
    if d.fmi != 3 or not (names := _roles(d, "output")):
        return False
    time = d.vr("time")                 # the independent variable, after the table's
    c = d.started(start=0.25)
    d.get(c, [time, names[0], time], "Real")
    _steps(d, c, 1, 0.25)
    d.get(c, [time], "Real")
    d.get(c, [time, OUT_OF_TABLE], "Real")
    d.get(c, [time], "Integer")
    d.set(c, [time], [1], "Integer")
    d.get(c, [time], "Boolean")
    d.set(c, [time, names[0]], [1.0, 2.0], "Real")
    d.free(c)


def fmi3_fewer_values_than_references(d):
    if d.fmi != 3 or not (names := _roles(d, "output", "state")):
        return False
    c = d.started()
    d.get(c, names, "Real", n_values=1)
    d.get(c, names, "Real", n_values=3)
    d.free(c)


# ---------------------------------------------------------------- steps

def bad_step_sizes(d):
    for h in (0.0, -H, NAN, INF):
        c = d.started()
        d.step(c, 0.0, h)
        d.step(c, 0.0, H)               # refused: the error state
        d.free(c)


def step_at_another_time(d):
    c = d.started()
    d.step(c, 0.5, H)
    d.free(c)
    c = d.started()
    d.step(c, 1e-12, H)                 # within the tolerance of t = 0
    d.step(c, H + 2e-9, H)              # beyond it
    d.free(c)
    c = d.started(start=1e10)
    d.step(c, 1e10, 1e-7)               # too small to advance the time
    d.free(c)


def step_sizes_change(d):
    c = d.started(start=0.3)
    t = _steps(d, c, 3, 0.3, 0.1)
    t = _steps(d, c, 2, t, 0.05)
    _steps(d, c, 3, t, 0.1)
    d.step(c, 0.3 + 0.1 * 3 + 0.05 * 2 + 0.1 * 3, 0.1)   # a master's sum, not the FMU's time
    d.free(c)


def step_outside_step_mode(d):
    c = d.instantiate()
    d.step(c, 0.0, H)
    d.free(c)
    c = d.instantiate()
    d.enter(c)
    d.step(c, 0.0, H)
    d.free(c)


def error_state_until_reset(d):
    if not (names := _roles(d, "output")):
        return False
    c = d.started()
    d.set(c, names, [1.0])
    _outputs(d, c)
    d.simple(c, "ExitInitializationMode")
    d.step(c, 0.0, H)
    d.simple(c, "Reset")
    d.enter(c)
    d.simple(c, "ExitInitializationMode")
    _steps(d, c, 2)
    d.free(c)


# ---------------------------------------------------------------- FMU states

def states(d):
    c = d.started()
    _steps(d, c, 1)
    _, s0 = d.get_state(c)
    _steps(d, c, 2, H)
    d.set_state(c, s0)
    _outputs(d, c)
    _steps(d, c, 1, H)
    d.get_state(c, s0)                  # overwritten: now the state at 0.2
    _steps(d, c, 1, 2 * H)
    d.set_state(c, s0)
    d.step(c, 2 * H, H)
    d.free_state(c, s0)
    d.set_state(c, s0)
    d.free_state(c, s0)
    d.free_state(c, None)
    _, s1 = d.get_state(c)
    d.free(c)                           # frees s1 too


def state_before_initialization(d):
    c = d.instantiate()
    _, s = d.get_state(c)
    d.enter(c)
    d.simple(c, "ExitInitializationMode")
    _steps(d, c, 2)
    d.set_state(c, s)                   # a model not yet set up, in Step Mode: set up now
    _outputs(d, c)
    _steps(d, c, 1)
    d.free_state(c, s)
    d.free(c)


def state_clears_the_error(d):
    if not (names := _roles(d, "output")):
        return False
    c = d.started()
    _steps(d, c, 1)
    _, s = d.get_state(c)
    d.set(c, names, [5.0])
    d.step(c, H, H)
    d.set_state(c, s)
    _steps(d, c, 1, H)
    d.free(c)


def state_after_terminate(d):
    c = d.started()
    _, s = d.get_state(c)
    _steps(d, c, 1)
    d.simple(c, "Terminate")
    d.set_state(c, s)                   # the phase stays Terminated
    d.step(c, 0.0, H)
    d.free(c)


def state_of_another_instance(d):
    a, b = d.started("a"), d.started("b")
    _steps(d, a, 2)
    _, s = d.get_state(a)
    d.set_state(b, s)
    _steps(d, b, 1, 2 * H)
    d.free(a)
    d.free(b)


# ---------------------------------------------------------------- the log

def logging_off_and_categories(d):
    if not (names := _roles(d, "output")):
        return False
    c = d.started(logging=False)
    d.set(c, names, [1.0])
    for on, categories in ((True, ["logStatusError"]), (True, ["logStatusDiscard", "no such category"]),
                           (True, []), (False, []), (False, ["logStatusError"]), (True, ["logAll"])):
        d.debug(c, on, categories)
        d.set(c, names, [1.0])
        d.step(c, 0.0, H)
    d.free(c)


def instance_name_with_quotes_and_percent(d):
    if not (names := _roles(d, "output")):
        return False
    for name in ("it's 100%", 'say "hi"', "tab\tand\\"):
        c = d.started(name)
        d.set(c, names, [1.0])
        d.free(c)


def wrong_token(d):
    d.instantiate(token="{00000000-0000-0000-0000-000000000000}")
    d.instantiate(token=None)


def fmi2_status_functions(d):
    if d.fmi != 2:
        return False
    c = d.started()
    d.status_of(c, "Real", 2)           # fmi2LastSuccessfulTime
    _steps(d, c, 1)
    d.status_of(c, "Real", 2)
    d.step(c, 0.5, H)
    d.status_of(c, "Real", 2)
    d.status_of(c, "Real", 0)
    d.status_of(c, "Boolean", 3)        # fmi2Terminated: never
    d.status_of(c, "Boolean", 0)
    d.status_of(c, "Integer", 0)
    d.status_of(c, "String", 0)
    d.status_of(c, "", 0)
    d.simple(c, "CancelStep")
    d.free(c)


def _scripts() -> dict:
    import differential_model_scripts

    return {name: f for module in (globals(), vars(differential_model_scripts)) for name, f in list(module.items())
            if callable(f) and getattr(f, "__module__", None) in (__name__, "differential_model_scripts")
            and not name.startswith("_")}


SCRIPTS = _scripts()
