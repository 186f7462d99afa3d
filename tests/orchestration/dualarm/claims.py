"""The paper's claims (docs/model.md) as checks on a run, shared by the reference and the
co-simulation tests.

A run is a result: the structured array with the result-file names (``time``,
``controller.e[1]``, ``plant.F[1]``, ...) that the co-simulation recorder and the monolithic
reference both return. Each check raises ``AssertionError`` with the joint (or arm) and the
value that failed.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from plant.parameters import PlantParameters

#: The paper's bound on every joint's tracking error.
BOUND = math.radians(0.5)


def column(run, name: str) -> np.ndarray:
    """Column ``name`` of a run as a float array."""
    return np.asarray(run[name], dtype=float)


def errors(run) -> list[np.ndarray]:
    """|e_i| per joint, i = 1..4."""
    return [np.abs(column(run, f"controller.e[{i}]")) for i in range(1, 5)]


def check_default_grid(run, stop: float = 6.0, step: float = 1e-3) -> None:
    """One row per communication point t_k = k h, t = 0 and t = stop included."""
    t = column(run, "time")
    n = round(stop / step)
    assert len(t) == n + 1, f"{len(t)} rows, expected {n + 1}"
    assert t[0] == 0.0 and t[-1] == pytest.approx(stop)


def check_errors_below_half_a_degree(run) -> None:
    """Every joint's tracking error stays below 0.5 deg over the whole run."""
    for i, e in enumerate(errors(run), start=1):
        assert e.max() < BOUND, f"joint {i}: {math.degrees(e.max()):.3f} deg"


def check_fsmc_beats_smc(fsmc, smc) -> None:
    """MIMO-FSMC's max and RMS tracking errors are below SMC's, joint by joint."""
    for i, (f, s) in enumerate(zip(errors(fsmc), errors(smc)), start=1):
        assert f.max() < s.max(), f"joint {i}: max {f.max():.3e} (FSMC) >= {s.max():.3e} (SMC)"
        rms_f, rms_s = np.sqrt(np.mean(f ** 2)), np.sqrt(np.mean(s ** 2))
        assert rms_f < rms_s, f"joint {i}: RMS {rms_f:.3e} (FSMC) >= {rms_s:.3e} (SMC)"


def check_grip_forces_balance_the_weight(run, plant: PlantParameters = PlantParameters()) -> None:
    """At the end, F1 + F2 = m g / mu to 0.1 % (a run with noise off)."""
    F1, F2 = column(run, "plant.F[1]")[-1], column(run, "plant.F[3]")[-1]
    assert F1 + F2 == pytest.approx(plant.load_mass_final * plant.g / plant.mu, rel=1e-3)


def check_no_visible_jump_after_the_load_change(run, change: float = 3.0) -> None:
    """The errors just after the load change stay at the size they had just before it."""
    t = column(run, "time")
    before, after = (t > change - 0.2) & (t < change), (t >= change) & (t < change + 0.2)
    for i, e in enumerate(errors(run), start=1):
        limit = 2.0 * e[before].max() + math.radians(0.01)
        assert e[after].max() < limit, f"joint {i}: {e[after].max():.3e} after, {e[before].max():.3e} before"


def check_non_chattering_and_lyapunov_decay(run) -> None:
    """u stays close to u_eq_hat late in the run, and v_(1), v_(2) decay after each phase start."""
    t = column(run, "time")
    late = t > 5.0
    for i in range(1, 5):
        u, ueq = column(run, f"controller.u[{i}]"), column(run, f"controller.u_eq[{i}]")
        gap, size = np.abs(u - ueq)[late].max(), np.abs(u)[late].max()
        assert gap < 0.1 * size + 1.0, f"joint {i}: |u - u_eq| up to {gap:.3f} N m, |u| up to {size:.3f}"
    for j in (1, 2):
        V = column(run, f"controller.V[{j}]")
        for start in (0.0, 2.0):  # approach, transport
            peak = V[(t > start) & (t < start + 0.5)].max()
            assert peak > 10 * V[late].max(), f"arm {j}: V after t = {start} s peaks at {peak:.3e}, late {V[late].max():.3e}"
