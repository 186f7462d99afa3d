"""The call sequences of the differential host that need a model's own variables: the test lag's
(``lag_``, lag_fmu.py) and the project's FMUs' (``plant_``, ``controller_``, ``trajectory_``). Each
returns False on an FMU without the variables it needs (then it is not run).
"""
from __future__ import annotations

from differential_scripts import H, _outputs, _steps

# ---------------------------------------------------------------- the test lag's own

def _lag(d):
    return "x_max" in d.variables and "breakpoints[3]" in d.variables


def _initialized_with(d, parameters, inputs=()):
    c = d.instantiate()
    d.enter(c)
    for name, value in [*parameters, *inputs]:
        d.set(c, [name], [value])
    d.simple(c, "ExitInitializationMode")
    return c


def lag_rules_at_initialization(d):
    if not _lag(d):
        return False
    for parameters in ([("k", -1.0)], [("offset[2]", 2.0)], [("limit[1]", 0.0), ("offset[1]", -1.0)],
                       [("breakpoints[2]", 0.1)], [("breakpoints[3]", 0.2)], [("x_max", 0.0), ("k", 0.0)],
                       [("delay", 6)], [("delay", -1)]):
        c = _initialized_with(d, parameters)
        _outputs(d, c)
        d.step(c, 0.0, H)
        d.free(c)


def lag_rule_at_the_first_read(d):
    if not _lag(d):
        return False
    c = d.instantiate()
    d.enter(c)
    d.set(c, ["k"], [-2.0])
    _outputs(d, c)                      # set up, and refused, at the first read
    d.set(c, ["k"], [2.0])
    _outputs(d, c)                      # the error state stays
    d.simple(c, "ExitInitializationMode")
    d.free(c)


def lag_tunable_parameters(d):
    if not _lag(d):
        return False
    c = d.started(parameters=[("u", 1.0)])
    _steps(d, c, 1)
    d.set(c, ["gain[1]", "gain[2]", "gain[1]"], [3.0, 4.0, 5.0])
    _outputs(d, c)
    _steps(d, c, 1, H)
    d.set(c, ["offset[1]"], [5.0])      # beyond limit[1]: refused, the old value back
    d.get(c, ["offset[1]", "gain[1]"])
    d.step(c, 2 * H, H)
    d.free(c)
    c = d.started(parameters=[("u", 1.0)])
    d.set(c, ["offset[2]", "gain[2]"], [0.5, 7.0])
    _steps(d, c, 1)
    d.free(c)


def lag_discarded_step(d):
    if not _lag(d):
        return False
    c = _initialized_with(d, [("x_max", 0.55)], [("u", 1.0)])
    _steps(d, c, 2)                     # the second step leaves [-x_max, x_max]: discarded
    d.step(c, H, H)
    d.free(c)
    c = _initialized_with(d, [("x_max", 0.55)], [("u", 1.0)])
    _, s = d.get_state(c)
    d.step(c, 0.0, 0.5)                 # discarded; a master goes back and takes a smaller step
    d.set_state(c, s)
    _steps(d, c, 1, 0.0, 0.05)
    d.free(c)


def lag_step_error(d):
    if not _lag(d):
        return False
    c = _initialized_with(d, [("x_start", 1.7e308), ("x_max", 1.79e308), ("gain[2]", 0.0)], [("u", -1.7e308)])
    _steps(d, c, 1)
    d.free(c)


def lag_evaluation_error(d):
    if not _lag(d):
        return False
    c = _initialized_with(d, [], [("enable", 0), ("u", 1.0)])   # the first read fails at exit
    _steps(d, c, 1)
    d.free(c)
    c = d.started()
    d.set(c, ["enable", "u"], [0, 0], "Boolean")
    d.set(c, ["enable"], [0])
    d.set(c, ["u"], [2.5])
    d.step(c, 0.0, H)
    _outputs(d, c)
    d.free(c)


def lag_outputs_not_finite(d):
    if not _lag(d):
        return False
    c = _initialized_with(d, [("gain[1]", 1e300)], [("u", 1e300)])
    _outputs(d, c)
    d.free(c)
    c = d.started(parameters=[("gain[1]", 1e300)])
    _outputs(d, c)
    d.set(c, ["u"], [1e300])
    d.step(c, 0.0, H)
    _outputs(d, c)
    d.free(c)


def lag_bounded_input_and_integer(d):
    if not _lag(d):
        return False
    c = d.started()
    d.set(c, ["u_bias", "seed", "noise"], [20.0, 5, -1.0], "Real")
    d.set(c, ["u_bias"], [-10.5])
    d.set(c, ["seed"], [1001])
    d.set(c, ["u_bias"], [10.0])
    _steps(d, c, 1)
    d.free(c)



# ---------------------------------------------------------------- the project's FMUs' own

def _has(d, *names):
    return all(name in d.variables for name in names)


def plant_rules_at_initialization(d):
    if not _has(d, "k[1]", "L[1]", "noise_seed", "max_substep"):
        return False
    for parameters in ([("k[1]", 1.3)], [("L[3]", 0.4)], [("m[2]", 0.0)], [("noise_seed", -1)],
                       [("noise_std", -1.0)], [("mu", 0.0)], [("max_substep", 0.0)]):
        c = _initialized_with(d, parameters)
        _outputs(d, c)
        d.step(c, 0.0, 1e-3)
        d.free(c)


def plant_noise_grip_and_load_change(d):
    if not _has(d, "noise_std", "grip", "u[1]", "load_mass_change_time"):
        return False
    c = _initialized_with(d, [("noise_std", 1.0), ("noise_seed", 7), ("load_mass_change_time", 0.01)],
                          [("grip", 1), ("u[1]", 5.0), ("u[3]", -2.0)])
    _, s = d.get_state(c)
    t = _steps(d, c, 12, 0.0, 1e-3)
    _steps(d, c, 3, t, 2.5e-3)
    d.set_state(c, s)
    _steps(d, c, 4, 0.0, 1e-3)
    d.free(c)


def controller_tunable_gains(d):
    if not _has(d, "lambda_smc", "theta_ref[1]", "u[1]"):
        return False
    c = d.started(parameters=[("theta_ref[1]", 0.3), ("theta[2]", -0.2), ("omega_ref[3]", 0.1)])
    _outputs(d, c)
    _steps(d, c, 3, 0.0, 1e-3)
    d.set(c, ["lambda_smc"], [3.0])
    _outputs(d, c)
    _steps(d, c, 2, 3e-3, 1e-3)
    d.set(c, ["lambda_smc"], [-1.0])             # the rule fails: the old gain back, the error state
    d.get(c, ["lambda_smc"])
    d.step(c, 5e-3, 1e-3)
    d.free(c)
    c = d.started()
    d.set(c, ["fuzzy"], [0])                     # fixed after initialization
    d.free(c)


def trajectory_in_time(d):
    if not _has(d, "t_grasp", "grip", "theta_ref[1]"):
        return False
    c = _initialized_with(d, [("t_grasp", 0.25)])
    t = _steps(d, c, 4, 0.0, 0.1)
    d.get(c, ["grip"])
    d.free(c)
    c = _initialized_with(d, [("t_grasp", -1.0)])
    _outputs(d, c)
    d.free(c)
