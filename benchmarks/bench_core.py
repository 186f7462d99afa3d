"""Benchmark of the domain core: prints its figures (no assertions).

    python benchmarks/bench_core.py

- wall time of the 6 s monolithic sampled reference, both controllers (h = 1 ms);
- wall time of one plant step (h = 1 ms, load held, noise on) and of one
  controller evaluation, averaged over many calls.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from controller.sampled import ControllerState, SampledController  # noqa: E402
from controller.sliding_mode import ControllerParameters  # noqa: E402
from controller.trajectory import Trajectory, TrajectoryParameters  # noqa: E402
from orchestration.dualarm import monolithic  # noqa: E402
from plant.model import DualArmModel, PlantState  # noqa: E402
from plant.parameters import PlantParameters  # noqa: E402


def best_of(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    print("dual-arm core benchmark (best of 3 unless noted)")
    for controller in ("fsmc", "smc"):
        params = (PlantParameters(), ControllerParameters(fuzzy=controller == "fsmc"), TrajectoryParameters())
        wall = best_of(lambda: monolithic.simulate_sampled(*params, stop=6.0, step=1e-3), repeat=1)
        print(f"  sampled reference, {controller:4s}, 6 s at h = 1 ms: {wall:6.2f} s wall")

    model = DualArmModel(PlantParameters())
    traj = Trajectory(TrajectoryParameters())
    r = traj.evaluate(2.5)
    state = PlantState(x=(*r.theta, *r.omega))
    n = 2000
    wall = best_of(lambda: [model.step(2.5 + k * 1e-3, state, (5.0, 2.0, -4.0, -1.0), True, 1e-3) for k in range(n)])
    print(f"  plant step (h = 1 ms, RK4 substeps of {model.params.max_substep * 1e3:g} ms, load held): "
          f"{wall / n * 1e6:7.1f} us")
    for fuzzy in (True, False):
        ctl, ctl_state = SampledController(ControllerParameters(fuzzy=fuzzy)), ControllerState()
        wall = best_of(lambda: [ctl.output(2.5, ctl_state, r.theta, r.omega, state.x[:4], state.x[4:])
                                for _ in range(n)])
        print(f"  controller output ({'fsmc' if fuzzy else 'smc '}): {wall / n * 1e6:7.1f} us")
    wall = best_of(lambda: [traj.evaluate(2.5 + k * 1e-3) for k in range(n)])
    print(f"  trajectory evaluate: {wall / n * 1e6:7.1f} us")


if __name__ == "__main__":
    main()
