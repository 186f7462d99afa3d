"""The monolithic reference: plant, controller and trajectory as one system,
integrated tightly with scipy, bypassing the FMUs (and so the proof of them).

Two modes:

``sampled``
    The controller is evaluated at t_k = t0 + k h from the state at t_k and held
    over [t_k, t_k + h], the filter advanced by its exact discretization: the very
    semantics of the co-simulation. The plant is integrated between the
    communication points by ``solve_ivp`` (DOP853, tight tolerances), piecewise
    between the discontinuities inside each step (the same split as the plant FMU).
``continuous``
    The controller and its filter are continuous (u_eq_hat is an ODE state); one
    ODE of 12 states integrated piecewise between the discontinuities (grip at
    t_grasp, load-mass change, noise intervals) and sampled on the grid t_k.

Both record the outputs the FMUs would show, under the same column names.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from controller.sliding_mode import ControllerParameters, SampledController, SlidingModeLaw, filter_rate
from controller.trajectory import Trajectory, TrajectoryParameters
from plant import DualArmModel, PlantParameters, PlantSimulator, accelerations

MODES = ("sampled", "continuous")
RTOL = 1e-10
ATOL = 1e-12


@dataclass
class ReferenceResult:
    """Recorded columns (``time`` first, then ``instance.variable``) and rows."""

    columns: list[str]
    rows: list[list[float]]

    def array(self, name: str) -> np.ndarray:
        i = self.columns.index(name)
        return np.array([r[i] for r in self.rows], dtype=float)


class RowRecorder:
    """Collects rows of named values; the columns are fixed by the first row."""

    def __init__(self):
        self.columns: list[str] | None = None
        self.rows: list[list[float]] = []

    def add(self, t: float, parts: dict[str, dict]):
        values = {f"{inst}.{name}": v for inst, named in parts.items() for name, v in named.items()}
        if self.columns is None:
            self.columns = ["time", *values]
        self.rows.append([t, *values.values()])


def _grid(start: float, stop: float, step: float) -> list[float]:
    if not (step > 0 and math.isfinite(step)):
        raise ValueError(f"step must be positive and finite, got {step!r}")
    if not (math.isfinite(start) and math.isfinite(stop)) or stop < start:
        raise ValueError(f"stop must be finite and >= start, got start={start!r}, stop={stop!r}")
    n = int(math.floor((stop - start) / step + 1e-9))
    return [start + k * step for k in range(n + 1)]


def _tight(model: DualArmModel):
    """A segment integrator for :meth:`DualArmModel.step`: DOP853 at tight tolerances."""
    def integrate(x, tau, mass, a, b):
        sol = solve_ivp(lambda t, y: model.derivative(y, tau, mass), (a, b), np.asarray(x, float),
                        method="DOP853", rtol=RTOL, atol=ATOL)
        if not sol.success:
            raise RuntimeError(f"reference integration failed on [{a!r}, {b!r}]: {sol.message}")
        return sol.y[:, -1]
    return integrate


def simulate_sampled(plant: PlantParameters, controller: ControllerParameters,
                     trajectory: TrajectoryParameters, stop: float = 6.0, step: float = 1e-3,
                     start: float = 0.0, recorder: RowRecorder | None = None,
                     plant_integrator: str = "tight") -> ReferenceResult:
    """The sampled-data loop with the plant integrated tightly between the points.

    ``plant_integrator="rk4"`` uses the plant FMU's own RK4 step instead (to measure it).
    """
    grid = _grid(start, stop, step)
    model = DualArmModel(plant)
    if plant_integrator not in ("tight", "rk4"):
        raise ValueError(f"plant_integrator must be 'tight' or 'rk4', got {plant_integrator!r}")
    sim = PlantSimulator(model, start, integrate=_tight(model) if plant_integrator == "tight" else None)
    ctl = SampledController(controller, start)
    traj = Trajectory(trajectory)
    rec = recorder or RowRecorder()
    try:
        for k, t in enumerate(grid):
            ref = traj.evaluate(t)
            s = sim.state
            out, vdot = ctl.output(ref.theta, ref.omega, s.x[0:4], s.x[4:8])
            rec.add(t, {"plant": sim.outputs().named(), "controller": out.named(vdot),
                        "trajectory": ref.named()})
            if k + 1 == len(grid):
                break
            h = grid[k + 1] - t          # t_k from integers, never accumulated
            sim.step(out.u, ref.grip, h)
            sim.state.time = grid[k + 1]
            ctl.advance(h, out)
            ctl.time = grid[k + 1]
    finally:
        result = ReferenceResult(rec.columns or ["time"], rec.rows)
    return result


def _discontinuities(model: DualArmModel, traj: TrajectoryParameters, start: float, stop: float):
    cuts = {traj.t_grasp, model.params.load_mass_change_time}
    noise = model.noise
    if noise.enabled:
        j = noise.index(start) + 1
        while noise.boundary(j) < stop:
            cuts.add(noise.boundary(j))
            j += 1
    return sorted(c for c in cuts if start < c < stop)


def simulate_continuous(plant: PlantParameters, controller: ControllerParameters,
                        trajectory: TrajectoryParameters, stop: float = 6.0, step: float = 1e-3,
                        start: float = 0.0, recorder: RowRecorder | None = None) -> ReferenceResult:
    """The continuous loop (continuous controller and filter) sampled on the grid."""
    grid = _grid(start, stop, step)
    model = DualArmModel(plant)
    law = SlidingModeLaw(controller)
    traj = Trajectory(trajectory)
    p = plant
    T = controller.T_filter
    rec = recorder or RowRecorder()

    def rhs_factory(tau_noise, mass):
        def rhs(t, y):
            ref = traj.evaluate(t)
            out = law.evaluate(ref.theta, ref.omega, y[0:4], y[4:8], y[8:12])
            tau = [ui + ni for ui, ni in zip(out.u, tau_noise)]
            alpha = accelerations(model.arm1, model.arm2, y[0:4], y[4:8], tau, mass, p.mu, p.g)[0]
            return [*y[4:8], *alpha, *filter_rate(y[8:12], out.u, T)]
        return rhs

    edges = [start, *_discontinuities(model, trajectory, start, grid[-1]), grid[-1]]
    y = np.array([*model.initial_state(), 0.0, 0.0, 0.0, 0.0])
    load_position = (p.load_start_x, p.load_start_y)
    previous_V = None
    gi = 0
    try:
        for a, b in zip(edges[:-1], edges[1:]):
            mid = 0.5 * (a + b)
            grip = traj.evaluate(mid).grip
            tau_noise = model.noise.row(math.floor(mid / model.noise.period)) if model.noise.enabled else (0.0,) * 4
            mass = model.held_mass(mid, grip)
            sol = None
            if b > a:
                sol = solve_ivp(rhs_factory(tau_noise, mass), (a, b), y, method="DOP853",
                                rtol=RTOL, atol=ATOL, dense_output=True)
                if not sol.success:
                    raise RuntimeError(f"continuous reference failed on [{a!r}, {b!r}]: {sol.message}")
            # the grid points this piece owns: a <= t < b, and the final piece also owns b
            final = b == edges[-1]
            while gi < len(grid) and (grid[gi] < b - 1e-12 or final):
                t = grid[gi]
                gi += 1
                yt = y if (sol is None or abs(t - a) <= 1e-12) else sol.sol(t)
                ref = traj.evaluate(t)
                out = law.evaluate(ref.theta, ref.omega, yt[0:4], yt[4:8], yt[8:12])
                tau = tuple(ui + ni for ui, ni in zip(out.u, tau_noise))
                F = model.forces(yt[0:8], tau, mass)
                plant_out = model.outputs(t, yt[0:8], F, grip, load_position)
                if grip:
                    load_position = plant_out.load
                vdot = (0.0, 0.0) if previous_V is None else tuple(
                    (v - pv) / (t - previous_V[0]) for v, pv in zip(out.V, previous_V[1]))
                previous_V = (t, out.V)
                rec.add(t, {"plant": plant_out.named(), "controller": out.named(vdot),
                            "trajectory": ref.named()})
            if sol is not None:
                y = sol.y[:, -1]
    finally:
        result = ReferenceResult(rec.columns or ["time"], rec.rows)
    return result


def simulate(mode: str, plant: PlantParameters, controller: ControllerParameters,
             trajectory: TrajectoryParameters, stop: float = 6.0, step: float = 1e-3,
             recorder: RowRecorder | None = None) -> ReferenceResult:
    """Run the monolithic reference in ``mode`` ('sampled' or 'continuous')."""
    if mode == "sampled":
        return simulate_sampled(plant, controller, trajectory, stop, step, recorder=recorder)
    if mode == "continuous":
        return simulate_continuous(plant, controller, trajectory, stop, step, recorder=recorder)
    raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
