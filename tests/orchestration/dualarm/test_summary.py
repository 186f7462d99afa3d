"""The summary printed after a run: the run's own mu and g, and a load that is not held."""
from __future__ import annotations

import math

import numpy as np
import pytest

from orchestration.dualarm.summary import format_summary, summarize
from plant.parameters import PlantParameters
from test_figures import FSMC


def test_the_force_balance_uses_the_runs_parameters():
    s = summarize(FSMC, PlantParameters(mu=0.5), wall_time=2.0)
    assert s["final_weight_over_mu"] == pytest.approx(2.0 * 9.81 / 0.5)     # 39.24 N, not 56.06 N
    assert s["final_grip_force"] == pytest.approx(FSMC["plant.F[1]"][-1] + FSMC["plant.F[3]"][-1])
    assert s["max_error_deg"] == pytest.approx([math.degrees(np.abs(FSMC[f"controller.e[{i}]"]).max())
                                                for i in range(1, 5)])
    assert s["real_time_factor"] == pytest.approx(3.0)
    text = format_summary("fsmc", s)
    assert "m g / mu = 39.2400 N with mu = 0.5, g = 9.81 m/s2" in text


def test_a_run_that_ends_before_the_grip_says_the_load_is_not_held():
    early = FSMC[FSMC["time"] <= 1.0]
    s = summarize(early, PlantParameters())
    assert s["final_grip_force"] is None and s["final_weight_over_mu"] is None
    text = format_summary("smc", s)
    assert "the load is not held at t = 1 s" in text and "%" not in text
