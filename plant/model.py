"""The dual-arm plant as a stepping model: the library behind the DualArmPlant FMU.

State x = (th1..th4, w1..w4). Over a step [t, t + h] the inputs (u, grip) are held;
the step is split at every discontinuity inside it (noise interval boundaries, the
load-mass change) and each piece is integrated by classical RK4 with substeps no
longer than ``params.max_substep``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from .dynamics import ForceSolveError, accelerations, arm_constants
from .kinematics import tip_position
from .noise import INDEX_TOLERANCE, NoiseTorque
from .parameters import PlantParameters

__all__ = ["DualArmModel", "NonFiniteStateError", "ForceSolveError", "PlantOutputs", "PlantState", "PlantSimulator"]


class NonFiniteStateError(RuntimeError):
    """The plant state became NaN or infinite."""


@dataclass(frozen=True)
class PlantOutputs:
    """What the plant shows at a communication point (interfaces.md, DualArmPlant)."""

    theta: tuple[float, ...]
    omega: tuple[float, ...]
    F: tuple[float, ...]
    load_mass: float
    Td: tuple[float, ...]
    tip1: tuple[float, float]
    tip2: tuple[float, float]
    load: tuple[float, float]
    grasp_error: float

    def named(self) -> dict:
        """The values under the DualArmPlant FMU's output names (interfaces.md)."""
        out = {}
        for name in ("theta", "omega", "F"):
            out.update({f"{name}[{i}]": v for i, v in enumerate(getattr(self, name), start=1)})
        out["load_mass"] = self.load_mass
        out.update({f"Td[{i}]": v for i, v in enumerate(self.Td, start=1)})
        out.update(tip1_x=self.tip1[0], tip1_y=self.tip1[1], tip2_x=self.tip2[0], tip2_y=self.tip2[1],
                   load_x=self.load[0], load_y=self.load[1], grasp_error=self.grasp_error)
        return out


class DualArmModel:
    """Equations of motion, disturbance and step integrator of the two arms with the load.

    Parameters
    ----------
    params : PlantParameters
    """

    def __init__(self, params: PlantParameters):
        self.params = params
        self.arm1, self.arm2 = arm_constants(params)
        self.noise = NoiseTorque(params.noise_std, params.noise_period, params.noise_seed)
        self._mu, self._g = params.mu, params.g
        # Newton's start for the next force solve: the last solution within the current step
        # (reset at every step, so a step's result depends on its arguments only).
        self._guess = None

    # -- pieces -------------------------------------------------------------------------
    def initial_state(self) -> tuple[float, ...]:
        return tuple(self.params.theta_start) + tuple(self.params.omega_start)

    def held_mass(self, t: float, grip: bool) -> float:
        """Load mass acting on the arms: m(t) while held, else 0."""
        return self.params.load_mass(t) if grip else 0.0

    def derivative(self, x: Sequence[float], tau: Sequence[float], mass: float):
        """dx/dt for state x under total joint torque ``tau`` = u + T_d."""
        alpha, _, a = accelerations(self.arm1, self.arm2, x[0:4], x[4:8], tau, mass, self._mu, self._g,
                                    self._guess)
        self._guess = a
        return (x[4], x[5], x[6], x[7], alpha[0], alpha[1], alpha[2], alpha[3])

    def forces(self, x: Sequence[float], tau: Sequence[float], mass: float) -> tuple[float, ...]:
        """Interaction forces F = (F1, Fs1y, F2, Fs2y) at state x."""
        return accelerations(self.arm1, self.arm2, x[0:4], x[4:8], tau, mass, self._mu, self._g,
                             self._guess)[1]

    def segments(self, t: float, h: float) -> list[tuple[float, float]]:
        """Split [t, t + h] at every discontinuity strictly inside it.

        Boundaries within a tiny tolerance of either end are ignored (rounding of
        the communication points).
        """
        end = t + h
        cuts = []
        noise = self.noise
        if noise.enabled:
            tol = INDEX_TOLERANCE * noise.period
            j = noise.index(t) + 1
            b = noise.boundary(j)
            while b < end - tol:
                if b > t + tol:
                    cuts.append(b)
                j += 1
                b = noise.boundary(j)
        tc = self.params.load_mass_change_time
        tol = 1e-9 * max(1.0, abs(t))
        if t + tol < tc < end - tol:
            cuts.append(tc)
        cuts.sort()
        edges = [t, *cuts, end]
        return list(zip(edges[:-1], edges[1:]))

    def segment_inputs(self, a: float, b: float, u: Sequence[float], grip: bool):
        """Total torque u + T_d and held load mass, constant on the piece [a, b]."""
        mid = 0.5 * (a + b)
        td = self.noise.row(math.floor(mid / self.noise.period)) if self.noise.enabled else (0.0,) * 4
        tau = (u[0] + td[0], u[1] + td[1], u[2] + td[2], u[3] + td[3])
        return tau, self.held_mass(mid, grip)

    # -- the step ---------------------------------------------------------------------------
    def step(self, t: float, x: Sequence[float], u: Sequence[float], grip: bool, h: float,
             integrate=None):
        """Advance the state over [t, t + h] with u and grip held.

        ``integrate(x, tau, mass, a, b) -> x_b`` integrates one smooth piece; the
        default is classical RK4 (:meth:`rk4`). The monolithic reference passes a
        tight scipy integrator instead, so both share the segmentation.

        Returns
        -------
        (x_new, F_end)
            The state at t + h and the interaction forces there (left limit: computed
            with the inputs held over this step).

        Raises
        ------
        ValueError
            If h is not positive and finite.
        ForceSolveError, NonFiniteStateError
        """
        if not (h > 0.0 and math.isfinite(h)):
            raise ValueError(f"step size must be positive and finite, got {h!r} at t={t!r}")
        integrate = integrate or self.rk4
        self._guess = None
        x = tuple(x)
        tau = mass = None
        for a, b in self.segments(t, h):
            tau, mass = self.segment_inputs(a, b, u, grip)
            x = tuple(integrate(x, tau, mass, a, b))
            if not all(map(math.isfinite, x)):
                raise NonFiniteStateError(
                    f"plant state became non-finite at t={b!r}: x={x!r} (inputs u={tuple(u)!r})")
        return x, self.forces(x, tau, mass)

    def rk4(self, x, tau, mass, a, b):
        """Classical RK4 over [a, b] in equal substeps no longer than ``max_substep``."""
        span = b - a
        n = max(1, math.ceil(span / self.params.max_substep - 1e-9))
        dt = span / n
        half, sixth = 0.5 * dt, dt / 6.0
        f = self.derivative
        for _ in range(n):
            k1 = f(x, tau, mass)
            k2 = f([a + half * b for a, b in zip(x, k1)], tau, mass)
            k3 = f([a + half * b for a, b in zip(x, k2)], tau, mass)
            k4 = f([a + dt * b for a, b in zip(x, k3)], tau, mass)
            x = tuple([xi + sixth * (a + 2.0 * (b + c) + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)])
        return x

    # -- outputs ----------------------------------------------------------------------------
    def outputs(self, t: float, x: Sequence[float], F: Sequence[float], held: bool,
                load_position: tuple[float, float]) -> PlantOutputs:
        """The plant's outputs at time t.

        ``F`` is the force at the end of the last step, ``held`` whether the load was
        held over it, ``load_position`` where the load is when it is not held.
        """
        c1, c2 = self.arm1, self.arm2
        tip1 = tip_position(c1.base_x, c1.la, c1.lb, x[0], x[1])
        tip2 = tip_position(c2.base_x, c2.la, c2.lb, x[2], x[3])
        if held:
            load = (0.5 * (tip1[0] + tip2[0]), 0.5 * (tip1[1] + tip2[1]))
            grasp_error = math.hypot(tip1[0] - tip2[0] - self.params.d1, tip1[1] - tip2[1])
        else:
            load, grasp_error = tuple(load_position), 0.0
        return PlantOutputs(theta=tuple(x[0:4]), omega=tuple(x[4:8]), F=tuple(F),
                            load_mass=self.params.load_mass(t), Td=self.noise.at(t),
                            tip1=tip1, tip2=tip2, load=load, grasp_error=grasp_error)


@dataclass
class PlantState:
    """Everything the plant carries from one communication point to the next."""

    time: float
    x: tuple[float, ...]
    F: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    held: bool = False
    load_position: tuple[float, float] = (0.0, 0.0)


class PlantSimulator:
    """The plant as a stepping system with explicit state (the FMU's model).

    Outputs at t_k: the state, the forces at the end of the step that reached t_k
    (computed with the inputs held over it; 0 at the start), the load position
    (the grasp midpoint while held, else where it was left).
    """

    def __init__(self, model: DualArmModel, start_time: float = 0.0, integrate=None):
        self.model = model
        self.integrate = integrate
        p = model.params
        self.state = PlantState(time=float(start_time), x=model.initial_state(),
                                load_position=(p.load_start_x, p.load_start_y))

    def outputs(self) -> PlantOutputs:
        s = self.state
        return self.model.outputs(s.time, s.x, s.F, s.held, s.load_position)

    def step(self, u: Sequence[float], grip: bool, h: float) -> None:
        s = self.state
        x, F = self.model.step(s.time, s.x, u, grip, h, self.integrate)
        load_position = s.load_position
        if s.held and not grip:   # released: the load stays where the grasp left it
            load_position = self.model.outputs(s.time, s.x, s.F, True, load_position).load
        self.state = PlantState(time=s.time + h, x=x, F=F, held=bool(grip), load_position=load_position)
