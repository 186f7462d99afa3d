"""The monolithic reference: plant, controller and trajectory as one system, integrated tightly
with scipy, bypassing the FMUs (and so the proof of them).

Two modes:

``sampled``
    The controller is evaluated at t_k = t0 + k h from the state at t_k and held over
    [t_k, t_k + h], the filter advanced by its exact discretization: the very semantics of the
    co-simulation. The plant is integrated between the communication points by ``solve_ivp``
    (DOP853, tight tolerances), piecewise between the discontinuities inside each step (the same
    split as the plant FMU's).
``continuous``
    The controller and its filter are continuous (u_eq_hat is an ODE state); one ODE of 12
    states integrated piecewise between the discontinuities (grip at t_grasp, load-mass change,
    noise intervals) and sampled on the grid t_k.

Both record the outputs the FMUs would show, under the same column names, and return them as the
co-simulation recorder does: a structured array, one row per communication point.
"""
from __future__ import annotations

import contextlib
import math
import os
import time
from pathlib import Path

import numpy as np

from controller.sampled import ControllerState, SampledController
from controller.sliding_mode import ControllerParameters, SlidingModeLaw, filter_rate
from controller.trajectory import Trajectory, TrajectoryParameters
from orchestration.master.interrupt import deferred_interrupt
from orchestration.master.recorders import CHUNK_ROWS, FLUSH_SECONDS
from orchestration.master.results import partial_path
from orchestration.master.streams import CsvStream
from plant.model import DualArmModel, NonFiniteStateError, PlantState
from plant.parameters import PlantParameters

__all__ = ["MODES", "RTOL", "ATOL", "RowRecorder", "simulate", "simulate_sampled", "simulate_continuous"]

MODES = ("sampled", "continuous")
RTOL = 1e-10
ATOL = 1e-12


class RowRecorder:
    """Collects the rows of a run; :meth:`result` gives them as a structured array.

    The columns (``time``, then ``instance.variable``) are fixed by the first row; Booleans are
    kept as bool, everything else as float64, as the co-simulation recorder keeps them. With a
    ``path``, the rows are streamed to ``NAME.partial.csv`` as the co-simulation recorder streams
    them (every ``chunk`` rows and at least every ``flush_seconds``), and :meth:`finish` renames
    the file when the run is complete.
    """

    def __init__(self, path: str | os.PathLike | None = None, chunk: int = CHUNK_ROWS,
                 flush_seconds: float = FLUSH_SECONDS):
        self.columns: list[str] = ["time"]
        self.rows: list[list] = []       # the rows not yet handed on
        self.path = path
        self._chunk, self._flush_seconds = max(int(chunk), 1), float(flush_seconds)
        self._kept: list[np.ndarray] = []
        self._stream: CsvStream | None = None
        self._due = time.monotonic() + self._flush_seconds

    def add(self, t: float, parts: dict[str, dict]) -> None:
        values = {f"{inst}.{name}": v for inst, named in parts.items() for name, v in named.items()}
        if not self.rows and not self._kept:
            self.columns = ["time", *values]
        self.rows.append([t, *values.values()])
        if len(self.rows) == self._chunk or (self.path is not None and time.monotonic() >= self._due):
            self._hand_on()

    def _pending(self) -> np.ndarray:
        if self._kept:
            dtype = self._kept[0].dtype
        else:
            first = self.rows[0] if self.rows else [0.0]
            dtype = np.dtype([(name, np.bool_ if isinstance(v, (bool, np.bool_)) else np.float64)
                              for name, v in zip(self.columns, first)])
        out = np.empty(len(self.rows), dtype=dtype)
        for j, name in enumerate(self.columns):
            out[name] = [row[j] for row in self.rows]
        return out

    def _hand_on(self) -> None:
        if self.rows:
            rows = self._pending()
            if self.path is not None:
                if self._stream is None:
                    self._stream = CsvStream(self.path, rows.dtype)
                self._stream.append(rows)
            self._kept.append(rows)
            self.rows = []
        self._due = time.monotonic() + self._flush_seconds

    def finish(self, complete: bool) -> Path | None:
        """The last rows to the file, renamed to ``path`` if ``complete`` (a signal meanwhile waits
        until that is done); returns the file written (the partial one if not complete), or None."""
        with deferred_interrupt():
            self._hand_on()
            if self._stream is not None:
                return self._stream.finish(complete)
        if self.path is not None:   # no row: no file, and none of an earlier run
            for stale in (Path(self.path), partial_path(self.path)):
                with contextlib.suppress(FileNotFoundError):
                    os.remove(stale)
        return None

    def result(self) -> np.ndarray:
        parts = self._kept + ([self._pending()] if self.rows or not self._kept else [])
        return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _grid(start: float, stop: float, step: float) -> list[float]:
    if not (step > 0 and math.isfinite(step)):
        raise ValueError(f"step must be positive and finite, got {step!r}")
    if not (math.isfinite(start) and math.isfinite(stop)) or stop < start:
        raise ValueError(f"stop must be finite and >= start, got start={start!r}, stop={stop!r}")
    n = int(math.floor((stop - start) / step + 1e-9))
    return [start + k * step for k in range(n + 1)]


def _finite(rhs):
    """``rhs`` that raises NonFiniteStateError where the state or its derivative is not finite: a
    diverging loop fails, as the plant FMU fails, rather than DOP853 shrinking its step for ever."""
    def checked(t, y):
        with np.errstate(invalid="ignore", over="ignore"):   # said below, once
            dy = rhs(t, y)
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(dy))):
            raise NonFiniteStateError(f"the plant's state or its derivative is not finite at t = {float(t)!r} "
                                      "(the closed loop diverged)")
        return dy
    return checked


def _tight(model: DualArmModel):
    """A piece integrator for :meth:`DualArmModel.step`: DOP853 at tight tolerances, with a
    right-hand side that has no side effect (each force solve starts afresh)."""
    from scipy.integrate import solve_ivp  # here: `dualarm simulate` imports this module, never runs it

    def integrate(x, tau, mass, a, b, guess=None):
        sol = solve_ivp(_finite(lambda t, y: model.derivative(y, tau, mass)[0]), (a, b), np.asarray(x, float),
                        method="DOP853", rtol=RTOL, atol=ATOL)
        if not sol.success:
            raise RuntimeError(f"reference integration failed on [{a!r}, {b!r}]: {sol.message}")
        return sol.y[:, -1], None
    return integrate


def simulate_sampled(plant: PlantParameters, controller: ControllerParameters,
                     trajectory: TrajectoryParameters, stop: float = 6.0, step: float = 1e-3,
                     start: float = 0.0, recorder: RowRecorder | None = None,
                     plant_integrator: str = "tight") -> np.ndarray:
    """The sampled-data loop with the plant integrated tightly between the points.

    ``plant_integrator="rk4"`` uses the plant FMU's own RK4 step instead (to measure it). With a
    ``recorder``, the rows computed before a failure are there for the caller to keep.
    """
    if plant_integrator not in ("tight", "rk4"):
        raise ValueError(f"plant_integrator must be 'tight' or 'rk4', got {plant_integrator!r}")
    grid = _grid(start, stop, step)
    model = DualArmModel(plant)
    integrate = _tight(model) if plant_integrator == "tight" else None
    ctl, traj = SampledController(controller), Trajectory(trajectory)
    state, ctl_state = model.initial_state(), ControllerState()
    rec = recorder if recorder is not None else RowRecorder()
    for k, t in enumerate(grid):
        ref = traj.evaluate(t)
        out, vdot = ctl.output(t, ctl_state, ref.theta, ref.omega, state.x[0:4], state.x[4:8])
        rec.add(t, {"plant": model.outputs(t, state).named(), "controller": out.named(vdot),
                    "trajectory": ref.named()})
        if k + 1 == len(grid):
            break
        h = grid[k + 1] - t          # t_k from integers, never accumulated
        state = model.step(t, state, out.u, ref.grip, h, integrate)
        ctl_state = ctl.advance(t, ctl_state, out, h)
    return rec.result()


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
                        start: float = 0.0, recorder: RowRecorder | None = None) -> np.ndarray:
    """The continuous loop (continuous controller and filter) sampled on the grid."""
    from scipy.integrate import solve_ivp  # here, as in _tight

    grid = _grid(start, stop, step)
    model = DualArmModel(plant)
    law = SlidingModeLaw(controller)
    traj = Trajectory(trajectory)
    T = controller.T_filter
    rec = recorder if recorder is not None else RowRecorder()

    def rhs_factory(tau_noise, mass):
        def rhs(t, y):
            ref = traj.evaluate(t)
            out = law.evaluate(ref.theta, ref.omega, y[0:4], y[4:8], y[8:12])
            tau = [ui + ni for ui, ni in zip(out.u, tau_noise)]
            dx, _ = model.derivative(y[0:8], tau, mass)
            return [*dx, *filter_rate(y[8:12], out.u, T)]
        return rhs

    edges = [start, *_discontinuities(model, trajectory, start, grid[-1]), grid[-1]]
    initial = model.initial_state()
    y = np.array([*initial.x, 0.0, 0.0, 0.0, 0.0])
    load_position = initial.load_position
    previous_V = None
    gi = 0
    for a, b in zip(edges[:-1], edges[1:]):
        grip = traj.evaluate(0.5 * (a + b)).grip
        tau_noise = model.noise.on_piece(a, b)
        mass = model.held_mass(0.5 * (a + b), grip)
        sol = None
        if b > a:
            sol = solve_ivp(_finite(rhs_factory(tau_noise, mass)), (a, b), y, method="DOP853",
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
            x = tuple(yt[0:8])
            state = PlantState(x=x, F=model.forces(x, tau, mass), held=grip, load_position=load_position)
            plant_out = model.outputs(t, state)
            if grip:
                load_position = plant_out.load
            vdot = (0.0, 0.0) if previous_V is None else tuple(
                (v - pv) / (t - previous_V[0]) for v, pv in zip(out.V, previous_V[1]))
            previous_V = (t, out.V)
            rec.add(t, {"plant": plant_out.named(), "controller": out.named(vdot), "trajectory": ref.named()})
        if sol is not None:
            y = sol.y[:, -1]
    return rec.result()


def simulate(mode: str, plant: PlantParameters, controller: ControllerParameters,
             trajectory: TrajectoryParameters, stop: float = 6.0, step: float = 1e-3,
             recorder: RowRecorder | None = None) -> np.ndarray:
    """Run the monolithic reference in ``mode`` ('sampled' or 'continuous')."""
    if mode == "sampled":
        return simulate_sampled(plant, controller, trajectory, stop, step, recorder=recorder)
    if mode == "continuous":
        return simulate_continuous(plant, controller, trajectory, stop, step, recorder=recorder)
    raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
