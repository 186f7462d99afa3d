"""The dual-arm plant as a stepping model: the library behind the DualArmPlant FMU.

State x = (th1..th4, w1..w4). Over a step [t, t + h] the inputs (u, grip) are held; the step
is split at every discontinuity inside it (:mod:`plant.segments`) and each piece is integrated
by classical RK4 with substeps no longer than ``params.max_substep`` (:mod:`plant.integrators`).

The model keeps no clock and no state of its own: :meth:`DualArmModel.step` takes the time and a
:class:`PlantState` and returns the new state, :meth:`DualArmModel.outputs` takes the time and a
state. The caller (the FMU, the monolithic reference) owns both.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, NamedTuple, Sequence

from .dynamics import ForceSolveError, accelerations, arms
from .integrators import rk4
from .kinematics import arm_bases, tip_position
from .noise import NoiseTorque
from .parameters import PlantParameters
from .segments import step_segments

__all__ = ["DualArmModel", "NonFiniteStateError", "ForceSolveError", "PlantOutputs", "PlantState",
           "MAX_STEP_SUBSTEPS"]

_ZERO4 = (0.0, 0.0, 0.0, 0.0)

#: The most RK4 substeps one step may take (its length over ``max_substep``, or over the noise
#: period with the noise on, where each interval is a piece): a longer step is an error, not a
#: computation of hours (nor, in C, an integer overflow).
MAX_STEP_SUBSTEPS = 1_000_000

#: ``integrate(x, tau, mass, a, b, guess) -> (x_b, guess)``: one smooth piece of a step.
PieceIntegrator = Callable[..., tuple[Sequence[float], object]]


class NonFiniteStateError(RuntimeError):
    """The plant state became NaN or infinite."""


class PlantState(NamedTuple):
    """Everything the plant carries from one communication point to the next (a value: a step
    returns a new one).

    Attributes
    ----------
    x : 8-tuple
        Joint angles [rad] and rates [rad/s].
    F : 4-tuple
        Interaction forces at the end of the last step (a left limit: computed with the inputs
        held over that step); 0 at the start.
    held : bool
        Whether the load was held over the last step.
    load_position : 2-tuple
        Where the load is while it is not held [m].
    """

    x: tuple[float, ...]
    F: tuple[float, ...] = _ZERO4
    held: bool = False
    load_position: tuple[float, float] = (0.0, 0.0)

    def pack(self) -> tuple[float, ...]:
        """The state as 15 floats: x, F, held (1.0 or 0.0), load_position. The order of the
        compiled plant's state (``native.c``)."""
        return (*self.x, *self.F, 1.0 if self.held else 0.0, *self.load_position)

    @classmethod
    def unpack(cls, values) -> "PlantState":
        """The state of :meth:`pack`'s 15 floats."""
        return cls(tuple(values[0:8]), tuple(values[8:12]), bool(values[12]), tuple(values[13:15]))


@dataclass(frozen=True)
class PlantOutputs:
    """What the plant shows at a communication point (the DualArmPlant FMU's outputs)."""

    theta: tuple[float, ...]
    omega: tuple[float, ...]
    F: tuple[float, ...]
    load_mass: float
    Td: tuple[float, ...]
    tip1: tuple[float, float]
    tip2: tuple[float, float]
    load: tuple[float, float]
    grasp_error: float

    #: The DualArmPlant FMU's output names, in the order of :meth:`DualArmModel.output_vector`.
    NAMES = (*(f"{name}[{i}]" for name in ("theta", "omega", "F") for i in range(1, 5)), "load_mass",
             *(f"Td[{i}]" for i in range(1, 5)), "tip1_x", "tip1_y", "tip2_x", "tip2_y", "load_x", "load_y",
             "grasp_error")

    @classmethod
    def from_vector(cls, v: Sequence[float]) -> "PlantOutputs":
        v = tuple(v)
        return cls(theta=v[0:4], omega=v[4:8], F=v[8:12], load_mass=v[12], Td=v[13:17], tip1=v[17:19],
                   tip2=v[19:21], load=v[21:23], grasp_error=v[23])

    def named(self) -> dict:
        """The values under the DualArmPlant FMU's output names."""
        return dict(zip(self.NAMES, (*self.theta, *self.omega, *self.F, self.load_mass, *self.Td, *self.tip1,
                                     *self.tip2, *self.load, self.grasp_error)))


class DualArmModel:
    """Equations of motion, disturbance and step integrator of the two arms with the load.

    Parameters
    ----------
    params : PlantParameters
    native : plant.native.NativeLibrary, optional
        The compiled plant (:func:`plant.native.find`), whose RK4 pieces the steps take; without
        it the model runs in Python. Either gives the same numbers.
    """

    def __init__(self, params: PlantParameters, native=None):
        self.params = params
        self.arm1, self.arm2 = arms(params)
        self.native = None if native is None else native.plant(params)
        self.bases = arm_bases(params.d2)
        self.noise = NoiseTorque(params.noise_std, params.noise_period, params.noise_seed)

    def initial_state(self) -> PlantState:
        p = self.params
        return PlantState(x=tuple(p.theta_start) + tuple(p.omega_start),
                          load_position=(p.load_start_x, p.load_start_y))

    def held_mass(self, t: float, grip: bool) -> float:
        """Load mass acting on the arms: m(t) while held, else 0."""
        return self.params.load_mass(t) if grip else 0.0

    def derivative(self, x: Sequence[float], tau: Sequence[float], mass: float, guess=None):
        """(dx/dt, load acceleration) at state x under total joint torque ``tau`` = u + T_d.

        ``guess`` is where the force solve starts (a previous load acceleration, or None); the
        load acceleration returned is the next call's natural guess.
        """
        p = self.params
        alpha, _, a = accelerations(self.arm1, self.arm2, x[0:4], x[4:8], tau, mass, p.mu, p.g, guess)
        return (x[4], x[5], x[6], x[7], alpha[0], alpha[1], alpha[2], alpha[3]), a

    def forces(self, x: Sequence[float], tau: Sequence[float], mass: float, guess=None) -> tuple[float, ...]:
        """Interaction forces F = (F1, Fs1y, F2, Fs2y) at state x."""
        if self.native is not None:
            forces = self.native.forces(x, tau, mass, guess)
            if forces is not None:
                return forces
        p = self.params   # also where the compiled solve failed: the error with its message
        return accelerations(self.arm1, self.arm2, x[0:4], x[4:8], tau, mass, p.mu, p.g, guess)[1]

    def piece_inputs(self, a: float, b: float, u: Sequence[float], grip: bool):
        """Total torque u + T_d and held load mass, constant on the piece [a, b] of a step."""
        td = self.noise.on_piece(a, b)
        tau = (u[0] + td[0], u[1] + td[1], u[2] + td[2], u[3] + td[3])
        return tau, self.held_mass(0.5 * (a + b), grip)

    def rk4_piece(self, x, tau, mass, a: float, b: float, guess=None):
        """The default :data:`PieceIntegrator`: classical RK4 in substeps of at most ``max_substep``."""
        if self.native is not None:
            piece = self.native.rk4_piece(x, tau, mass, a, b, self.params.max_substep, guess)
            if piece is not None:
                return piece
        # Python, also where the compiled solve failed: the same steps, up to the error's message
        return rk4(self.derivative, x, a, b, self.params.max_substep, tau, mass, guess)

    def step(self, t: float, state: PlantState, u: Sequence[float], grip: bool, h: float,
             integrate: PieceIntegrator | None = None) -> PlantState:
        """The state at t + h, from ``state`` at ``t`` with u and grip held over the step.

        ``integrate`` integrates one smooth piece (default :meth:`rk4_piece`); the monolithic
        reference passes a tight scipy integrator, so both share the split of the step.

        Raises
        ------
        ValueError
            If h is not positive and finite, or the step would take more than
            :data:`MAX_STEP_SUBSTEPS` substeps.
        ForceSolveError, NonFiniteStateError
        """
        if not (h > 0.0 and math.isfinite(h)):
            raise ValueError(f"step size must be positive and finite, got {h!r} at t={t!r}")
        p = self.params
        substeps = h / p.max_substep
        if self.noise.enabled:
            substeps = max(substeps, h / self.noise.period)
        if not substeps <= MAX_STEP_SUBSTEPS:
            raise ValueError(f"a step of {h!r} s would take {substeps!r} RK4 substeps (of at most max_substep = "
                             f"{p.max_substep!r} s, and at least one per noise interval of noise_period = "
                             f"{p.noise_period!r} s while noise_std > 0), more than the {MAX_STEP_SUBSTEPS} a step may take: take "
                             f"shorter communication steps")
        integrate = integrate or self.rk4_piece
        x, guess = state.x, None
        tau = mass = None
        for a, b in step_segments(t, h, self.noise, self.params.load_mass_change_time):
            tau, mass = self.piece_inputs(a, b, u, grip)
            x, guess = integrate(x, tau, mass, a, b, guess)
            x = tuple(x)
            if not all(map(math.isfinite, x)):
                raise NonFiniteStateError(
                    f"plant state became non-finite at t={b!r}: x={x!r} (inputs u={tuple(u)!r})")
        load_position = state.load_position
        if state.held and not grip:   # released: the load stays where the grasp left it
            load_position = self.outputs(t, state).load
        return PlantState(x, self.forces(x, tau, mass, guess), bool(grip), load_position)

    def outputs(self, t: float, state: PlantState) -> PlantOutputs:
        """The plant's outputs at time t in ``state``: the load at the grasp midpoint while it is
        held, else where it waits or was left."""
        return PlantOutputs.from_vector(self.output_vector(t, state))

    def output_vector(self, t: float, state: PlantState) -> tuple[float, ...]:
        """:meth:`outputs` as one flat tuple, in the order of :attr:`PlantOutputs.NAMES` (the
        FMU's hot path: no object per step)."""
        x, c1, c2 = state.x, self.arm1, self.arm2
        tip1 = tip_position(self.bases[0], c1.la, c1.lb, x[0], x[1])
        tip2 = tip_position(self.bases[1], c2.la, c2.lb, x[2], x[3])
        if state.held:
            load = (0.5 * (tip1[0] + tip2[0]), 0.5 * (tip1[1] + tip2[1]))
            dx, dy = tip1[0] - tip2[0] - self.params.d1, tip1[1] - tip2[1]
            grasp_error = math.sqrt(dx * dx + dy * dy)   # not hypot: CPython's own algorithm, not C's
        else:
            load, grasp_error = state.load_position, 0.0
        return (*x, *state.F, self.params.load_mass(t), *self.noise.at(t), *tip1, *tip2, *load, grasp_error)
