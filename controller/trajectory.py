"""Reference trajectory and closed-form inverse kinematics (docs/model.md, Eqs. 28-32).

Two phases:

- approach, ``0 <= t < t_grasp``: each arm's tip moves on its own from its start point
  (x_i, y_i) to its final point (x_f, y_f) (Eqs. 28-29),
  ``x_r = x_f + (x_i - x_f) exp(-10 t^2)``, same for y;
- transport, ``t >= t_grasp``: the load centre follows a circular arc (Eqs. 30-32),
  ``x = x_ro + r cos psi``, ``y = y_ro + r sin psi``,
  ``psi = psi_f + (psi_i - psi_f) exp(-10 (t - t_grasp)^2)``, and the tips hold it at its +x face
  (tip 1) and -x face (tip 2): ``tip1 = centre + (d1/2, 0)``, ``tip2 = centre - (d1/2, 0)``.

The reference joint angles come from a closed-form two-link inverse kinematics per arm, the
reference rates from the analytic tip velocity through the inverse tip Jacobian
(:mod:`controller.inverse_kinematics`).

This module is plain Python on floats (no numpy, no FMI): :meth:`Trajectory.evaluate` is called at
every communication point of the co-simulation and must stay cheap. Its compiled twin
(:mod:`controller.trajectory_native`, the same numbers bit for bit) serves it where it is given.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Sequence

from plant.kinematics import arm_bases, tip_position
from plant.validate import Rule, validate

from .inverse_kinematics import _TWO_PI, SINGULARITY_TOLERANCE, inverse_kinematics, inverse_velocity

__all__ = [
    "GRIP_TIME_TOLERANCE",
    "TrajectoryParameters",
    "ReferencePoint",
    "Trajectory",
    "FLAT_ORDER",
    "forward",
]

#: The order of :meth:`Trajectory.evaluate_flat`'s values: theta[4], omega[4], load[2], tip1[2],
#: tip2[2] (floats), then grip (a bool).
FLAT_ORDER = ("theta", "omega", "load", "tip1", "tip2", "grip")

#: Slack [s] on the phase switch: the transport phase (and ``grip``) starts at
#: ``t >= t_grasp - GRIP_TIME_TOLERANCE``, so that a communication point ``k * h`` meant to
#: equal ``t_grasp`` but rounded just below it (e.g. 2000 * 0.001 accumulated) is not missed.
GRIP_TIME_TOLERANCE = 1e-9

# Exponent coefficient of the paper's smooth-step profiles, exp(-10 t^2) (Eqs. 28-32).
_RATE = 10.0

# Elbow branch per arm (docs/model.md: arm 1 th2 > 0, arm 2 th4 < 0, the initial pose) and
# the centre of the window in which the shoulder angle is reported: arm 1's th1 in (-pi, pi],
# arm 2's th3 in (0, 2 pi] so that it stays continuous near pi instead of wrapping to -pi.
_ELBOW_SIGN = (1.0, -1.0)
_SHOULDER_CENTRE = (0.0, math.pi)


@dataclass(frozen=True)
class TrajectoryParameters:
    """Parameters of the reference trajectory (appendix iv), named as the LoadTrajectory FMU's.

    Parameters
    ----------
    tip1_start_x, tip1_start_y, tip2_start_x, tip2_start_y : float
        Tip positions (x_i, y_i) at t = 0 [m], arm 1 and arm 2 (Eqs. 28-29).
    tip1_final_x, tip1_final_y, tip2_final_x, tip2_final_y : float
        Tip positions (x_f, y_f) the approach converges to [m].
    circle_x, circle_y : float
        Centre (x_ro, y_ro) of the transport arc [m] (Eqs. 30-31).
    circle_r : float
        Radius r of the transport arc [m], > 0.
    psi_start, psi_final : float
        Polar angle of the load centre on the arc at the start (psi_i) and end (psi_f) of the
        transport [rad] (Eq. 32).
    t_grasp : float
        End of the approach and start of the transport [s], >= 0.
    d1 : float
        Load width [m], > 0: distance between the two tips while the load is held.
    d2 : float
        Distance between the two arm bases [m], > 0.
    L : tuple of 4 float
        Link lengths L1..L4 [m], each > 0 (the FMU parameters ``L[1]``..``L[4]``).

    Raises
    ------
    ValueError
        If a value is not a finite real number or violates its bound; the message names the field
        and the value.

    Notes
    -----
    Continuity of the reference at ``t_grasp`` needs the approach's final tips to be the tips of the
    load at the transport start, ``(circle_x + circle_r cos psi_start +- d1/2, circle_y + circle_r
    sin psi_start)``. The defaults satisfy it; other values are accepted as given (the reference
    then jumps at ``t_grasp``), see :meth:`Trajectory.grasp_mismatch`.
    """

    tip1_start_x: float = 0.76
    tip1_start_y: float = 0.6
    tip2_start_x: float = -0.76
    tip2_start_y: float = 0.6
    tip1_final_x: float = -0.275
    tip1_final_y: float = 1.4
    tip2_final_x: float = -0.525
    tip2_final_y: float = 1.4
    circle_x: float = 0.0
    circle_y: float = 1.4
    circle_r: float = 0.4
    psi_start: float = -math.pi
    psi_final: float = 0.0
    t_grasp: float = 2.0
    d1: float = 0.25
    d2: float = 1.2
    L: tuple[float, float, float, float] = (1.2, 1.2, 1.2, 1.2)

    #: The checks, in order (:mod:`plant.validate`).
    RULES: ClassVar[tuple[Rule, ...]] = (
        *(Rule("finite", name) for name in (
            "tip1_start_x", "tip1_start_y", "tip2_start_x", "tip2_start_y", "tip1_final_x", "tip1_final_y",
            "tip2_final_x", "tip2_final_y", "circle_x", "circle_y", "circle_r", "psi_start", "psi_final",
            "t_grasp", "d1", "d2", "L")),
        Rule("positive", "circle_r"),
        Rule("positive", "d1"),
        Rule("positive", "d2"),
        Rule("non_negative", "t_grasp"),
        Rule("positive", "L"),
    )

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True, slots=True)
class ReferencePoint:
    """The reference at one instant (the LoadTrajectory FMU's outputs).

    Attributes
    ----------
    theta : tuple of 4 float
        Reference joint angles th1..th4 [rad] (``theta_ref[i]``).
    omega : tuple of 4 float
        Reference joint rates [rad/s] (``omega_ref[i]``).
    tip1, tip2 : tuple of 2 float
        Reference tip positions (x, y) of arm 1 and arm 2 [m].
    load : tuple of 2 float
        Reference load centre (x, y) [m] (``load_x_ref``, ``load_y_ref``); during the approach the
        load's waiting position, the start of the transport arc.
    grip : bool
        True from ``t_grasp`` on (transport phase): the load is held.
    """

    theta: tuple[float, float, float, float]
    omega: tuple[float, float, float, float]
    tip1: tuple[float, float]
    tip2: tuple[float, float]
    load: tuple[float, float]
    grip: bool

    def named(self) -> dict:
        """The values under the LoadTrajectory FMU's output names (docs/fmus.md)."""
        out = {f"theta_ref[{i}]": v for i, v in enumerate(self.theta, start=1)}
        out.update({f"omega_ref[{i}]": v for i, v in enumerate(self.omega, start=1)})
        out.update(load_x_ref=self.load[0], load_y_ref=self.load[1],
                   tip1_x_ref=self.tip1[0], tip1_y_ref=self.tip1[1],
                   tip2_x_ref=self.tip2[0], tip2_y_ref=self.tip2[1], grip=self.grip)
        return out


def forward(theta: Sequence[float], params: TrajectoryParameters
            ) -> tuple[tuple[float, float], tuple[float, float]]:
    """Tip positions of both arms at joint angles ``theta`` (docs/model.md).

    Parameters
    ----------
    theta : sequence of 4 float
        Joint angles th1..th4 [rad].
    params : TrajectoryParameters
        Supplies the link lengths ``L`` and the base distance ``d2``.

    Returns
    -------
    tip1, tip2 : tuple of 2 float
        Tip positions (x, y) of arm 1 and arm 2 [m], from :func:`plant.kinematics.tip_position`.
    """
    if len(theta) != 4:
        raise ValueError(f"theta must have 4 joint angles, got {len(theta)}: {theta!r}")
    base1, base2 = arm_bases(params.d2)
    l1, l2, l3, l4 = params.L
    return (tip_position(base1, l1, l2, theta[0], theta[1]),
            tip_position(base2, l3, l4, theta[2], theta[3]))


class Trajectory:
    """The reference generator: tips, load centre, joint angles and rates as functions of time.

    Parameters
    ----------
    params : TrajectoryParameters
        The trajectory's parameters (validated on construction of the parameter object).
    native : controller.trajectory_native.NativeLibrary, optional
        The compiled reference (:func:`controller.trajectory_native.find`); without it the
        reference is computed in Python. Either gives the same numbers (bit for bit) and raises the
        same errors.

    Notes
    -----
    Reachability is checked lazily: :meth:`evaluate` raises a ValueError naming the arm, the time
    and the target the first time a target is outside the workspace or singular;
    :meth:`check_reachable` sweeps a time grid up front.

    During the approach the load is not held; its reference centre is its waiting position, the
    start of the transport arc ``(circle_x + circle_r cos psi_start, circle_y + circle_r sin
    psi_start)``.
    """

    def __init__(self, params: TrajectoryParameters, native=None) -> None:
        if not isinstance(params, TrajectoryParameters):
            raise ValueError(f"params must be a TrajectoryParameters, got {type(params).__name__}")
        self._params = params
        p = params
        self._base1, self._base2 = arm_bases(p.d2)
        self._l1, self._l2, self._l3, self._l4 = p.L
        self._half_d1 = 0.5 * p.d1
        self._t_switch = p.t_grasp - GRIP_TIME_TOLERANCE
        # Waiting position of the load = start of the transport arc.
        self._load_wait = (p.circle_x + p.circle_r * math.cos(p.psi_start),
                           p.circle_y + p.circle_r * math.sin(p.psi_start))
        self.native = None if native is None else native.trajectory(params)
        self._native_evaluate = None if self.native is None else self.native.reference

    def _native_constants(self) -> list[float]:
        """The constants of the compiled reference as Python computes them (what trajectory_setup
        must build), in the order of ``trajectory_native.CONSTS``."""
        p = self._params
        return [_RATE, p.t_grasp, self._t_switch,
                p.tip1_start_x, p.tip1_start_y, p.tip2_start_x, p.tip2_start_y,
                p.tip1_final_x, p.tip1_final_y, p.tip2_final_x, p.tip2_final_y,
                p.circle_x, p.circle_y, p.circle_r, p.psi_start, p.psi_final,
                self._half_d1, *self._load_wait, self._base1, self._base2,
                self._l1, self._l2, self._l3, self._l4, *_ELBOW_SIGN, *_SHOULDER_CENTRE,
                SINGULARITY_TOLERANCE, _TWO_PI]

    @property
    def params(self) -> TrajectoryParameters:
        """The parameters this trajectory was built from."""
        return self._params

    def grasp_mismatch(self) -> float:
        """Largest jump [m] of a reference tip at ``t_grasp`` (about 0 for the defaults).

        It is the distance between the approach's final tips and the tips at the start of the
        transport arc, plus the approach's residual ``exp(-10 t_grasp^2)`` term.
        """
        p = self._params
        before = self._tips_approach(p.t_grasp)
        after = self._tips_transport(p.t_grasp)
        return max(math.hypot(before[0] - after[0], before[1] - after[1]),
                   math.hypot(before[4] - after[4], before[5] - after[5]))

    def _tips_approach(self, t: float) -> tuple[float, ...]:
        """Tips and their velocities in the approach (Eqs. 28-29): x1, y1, vx1, vy1, x2, ..."""
        p = self._params
        decay = math.exp(-_RATE * t * t)
        ddecay = -2.0 * _RATE * t * decay
        a1x, a1y = p.tip1_start_x - p.tip1_final_x, p.tip1_start_y - p.tip1_final_y
        a2x, a2y = p.tip2_start_x - p.tip2_final_x, p.tip2_start_y - p.tip2_final_y
        return (p.tip1_final_x + a1x * decay, p.tip1_final_y + a1y * decay,
                a1x * ddecay, a1y * ddecay,
                p.tip2_final_x + a2x * decay, p.tip2_final_y + a2y * decay,
                a2x * ddecay, a2y * ddecay)

    def _tips_transport(self, t: float) -> tuple[float, ...]:
        """Tips and their velocities in the transport (Eqs. 30-32), then the load centre."""
        p = self._params
        s = t - p.t_grasp
        decay = math.exp(-_RATE * s * s)
        dpsi = p.psi_start - p.psi_final
        psi = p.psi_final + dpsi * decay
        psi_rate = -2.0 * _RATE * s * decay * dpsi
        c, sn = math.cos(psi), math.sin(psi)
        cx, cy = p.circle_x + p.circle_r * c, p.circle_y + p.circle_r * sn
        vx, vy = -p.circle_r * sn * psi_rate, p.circle_r * c * psi_rate
        h = self._half_d1
        return (cx + h, cy, vx, vy, cx - h, cy, vx, vy, cx, cy)

    def evaluate(self, t: float) -> ReferencePoint:
        """The reference at time ``t``: compiled where the trajectory has its native twin, else
        (and wherever the compiled code declines: every error) :meth:`_evaluate_python`.

        Parameters
        ----------
        t : float
            Time [s], finite and >= 0. The transport phase (and ``grip``) starts at
            ``t >= t_grasp - GRIP_TIME_TOLERANCE``.

        Returns
        -------
        ReferencePoint
            Joint angles and rates, tips, load centre and the grip flag.

        Raises
        ------
        ValueError
            If ``t`` is negative or not finite, or if a tip target is outside its arm's workspace
            or at a singular pose (the message names the arm, the time and the target).
        """
        native = self._native_evaluate
        if native is not None and isinstance(t, float):
            f = native(t)
            if f is not None:
                return ReferencePoint(f[0:4], f[4:8], f[10:12], f[12:14], f[8:10], f[14])
        return self._evaluate_python(t)

    def evaluate_flat(self, t: float) -> tuple:
        """:meth:`evaluate`'s values as one tuple in the order of :data:`FLAT_ORDER`: theta[4],
        omega[4], load[2], tip1[2], tip2[2] (14 floats), then grip (a bool); the hot path, no
        objects. Raises as :meth:`evaluate`."""
        native = self._native_evaluate
        if native is not None and isinstance(t, float):   # (an int t: Python, exact int compares)
            f = native(t)
            if f is not None:
                return f
        r = self._evaluate_python(t)
        return (*r.theta, *r.omega, *r.load, *r.tip1, *r.tip2, r.grip)

    def _evaluate_python(self, t: float) -> ReferencePoint:
        """The readable reference (the oracle of the compiled one), which raises the errors."""
        if not 0.0 <= t < math.inf:
            raise ValueError(f"t must be finite and >= 0, got {t!r}")
        grip = t >= self._t_switch
        if grip:
            x1, y1, vx1, vy1, x2, y2, vx2, vy2, lx, ly = self._tips_transport(t)
            load = (lx, ly)
        else:
            x1, y1, vx1, vy1, x2, y2, vx2, vy2 = self._tips_approach(t)
            load = self._load_wait
        l1, l2, l3, l4 = self._l1, self._l2, self._l3, self._l4
        q1, q2 = inverse_kinematics(self._base1, l1, l2, x1, y1, _ELBOW_SIGN[0],
                                    qa_centre=_SHOULDER_CENTRE[0], arm=1, t=t)
        q3, q4 = inverse_kinematics(self._base2, l3, l4, x2, y2, _ELBOW_SIGN[1],
                                    qa_centre=_SHOULDER_CENTRE[1], arm=2, t=t)
        w1, w2 = inverse_velocity(l1, l2, q1, q2, vx1, vy1, arm=1, t=t)
        w3, w4 = inverse_velocity(l3, l4, q3, q4, vx2, vy2, arm=2, t=t)
        return ReferencePoint((q1, q2, q3, q4), (w1, w2, w3, w4),
                              (x1, y1), (x2, y2), load, grip)

    def check_reachable(self, t0: float, t1: float, dt: float) -> None:
        """Evaluate the reference on ``t0 + n dt`` (n = 0, 1, ...) up to ``t1``, plus ``t_grasp``.

        Parameters
        ----------
        t0, t1 : float
            First and last time of the sweep [s], ``0 <= t0 <= t1``.
        dt : float
            Grid spacing [s], > 0.

        Raises
        ------
        ValueError
            On the first time whose target is unreachable or singular (the message of
            :meth:`evaluate`), or if the arguments are invalid.
        """
        if not (math.isfinite(t0) and math.isfinite(t1) and 0.0 <= t0 <= t1):
            raise ValueError(f"need finite 0 <= t0 <= t1, got t0 = {t0!r}, t1 = {t1!r}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        # Times from integers, never accumulated; the small slack keeps t1 itself on the grid.
        n_steps = math.floor((t1 - t0) / dt + 1e-9)
        t_grasp = self._params.t_grasp
        grasp_pending = t0 <= t_grasp <= t1
        for n in range(n_steps + 1):
            t = t0 + n * dt
            if grasp_pending and t >= t_grasp:
                grasp_pending = False
                self.evaluate(t_grasp)
            self.evaluate(t)
        if grasp_pending:
            self.evaluate(t_grasp)
