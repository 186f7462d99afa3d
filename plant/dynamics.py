"""Arm and load dynamics (docs/model.md; Eqs. 3-11, appendix ii).

    M(th) th'' + C(th, th') = u + J^T F + T_d                        (Eq. 3)

M is block diagonal (one 2x2 block an arm, :class:`~plant.arm.TwoLinkArm`), C carries the
Coriolis, centrifugal and viscous terms with the Lagrange-correct factor 2 (docs/model.md), and
F = (F1, Fs1y, F2, Fs2y) are the interaction forces of Eqs. 8-11 at the acceleration of the
grasp midpoint. Because F depends on th'' and th'' on F, every evaluation
solves that small implicit equation by Newton's method on the 2-vector of the load acceleration.

:func:`accelerations` is the plant's hot path, on plain floats with the arm's terms inlined; its
readable twins :func:`inertia`, :func:`coriolis`, :func:`jacobian_transpose` and
:func:`interaction_forces` state Eq. 3 term by term, and the tests hold one against the other.
"""
from __future__ import annotations

import math
from typing import Sequence

from .arm import TwoLinkArm
from .kinematics import tip_bias_acceleration, tip_jacobian
from .parameters import PlantParameters

#: Newton iterations allowed for the implicit force solve before it is an error.
MAX_NEWTON_ITERATIONS = 30


class ForceSolveError(RuntimeError):
    """The implicit interaction-force equation did not converge."""


def arms(params: PlantParameters) -> tuple[TwoLinkArm, TwoLinkArm]:
    """The two arms (joints 1, 2 and 3, 4) of ``params``."""
    return tuple(TwoLinkArm.from_links(params.m[j:j + 2], params.I[j:j + 2], params.L[j:j + 2],
                                       params.k[j:j + 2], params.b[j:j + 2]) for j in (0, 2))


def inertia(params: PlantParameters, theta: Sequence[float]) -> list[list[float]]:
    """The 4x4 mass matrix M(th) (appendix ii, with A_i = K_i)."""
    arm1, arm2 = arms(params)
    a11, a12, a22 = arm1.inertia(theta[1])
    b11, b12, b22 = arm2.inertia(theta[3])
    return [[a11, a12, 0.0, 0.0], [a12, a22, 0.0, 0.0],
            [0.0, 0.0, b11, b12], [0.0, 0.0, b12, b22]]


def coriolis(params: PlantParameters, theta: Sequence[float], omega: Sequence[float]) -> list[float]:
    """The 4-vector C(th, th') (appendix ii, factor 2 in the Coriolis term)."""
    arm1, arm2 = arms(params)
    return [*arm1.coriolis(theta[1], omega[0], omega[1]), *arm2.coriolis(theta[3], omega[2], omega[3])]


def jacobian_transpose(params: PlantParameters, theta: Sequence[float]) -> list[list[float]]:
    """The 4x4 J^T of appendix ii mapping F = (F1, Fs1y, F2, Fs2y) to joint torques.

    Its columns are +d(tip1_x)/dth, -d(tip1_y)/dth, -d(tip2_x)/dth, -d(tip2_y)/dth:
    the load pushes tip1 along +x, tip2 along -x and both tips along -y.
    """
    L = params.L
    j11, j12, j21, j22 = tip_jacobian(L[0], L[1], theta[0], theta[1])
    k11, k12, k21, k22 = tip_jacobian(L[2], L[3], theta[2], theta[3])
    return [[j11, -j21, 0.0, 0.0], [j12, -j22, 0.0, 0.0],
            [0.0, 0.0, -k11, -k21], [0.0, 0.0, -k12, -k22]]


def interaction_forces(mass: float, ax: float, ay: float, mu: float, g: float) -> tuple[float, float, float]:
    """F1, F2 and Fs (= Fs1y = Fs2y) for a load of ``mass`` accelerating at (ax, ay).

    Eqs. 8-11 (the branch by the sign of ax; both agree at ax = 0) and Eq. 5.
    """
    grip = math.sqrt((0.5 * mass * ay) ** 2 + (0.5 * mass * g) ** 2) / mu
    if ax >= 0.0:
        return grip, grip + mass * ax, 0.5 * mass * ay   # Eqs. 8-9
    return grip - mass * ax, grip, 0.5 * mass * ay       # Eqs. 10-11


def kinetic_energy(params: PlantParameters, theta: Sequence[float], omega: Sequence[float]) -> float:
    """Kinetic energy of the two arms, 0.5 th'^T M th' [J]."""
    M = inertia(params, theta)
    return 0.5 * sum(omega[i] * M[i][j] * omega[j] for i in range(4) for j in range(4))


def _arm_free_motion(c: TwoLinkArm, qa, qb, wa, wb, ta, tb):
    """Per-arm pieces of the implicit solve.

    Returns the inverse mass block, the tip Jacobian, the unloaded joint
    acceleration and the unloaded tip acceleration. (The hot path: the arm's
    inertia, Coriolis term, tip Jacobian and J' q' inlined, each sine once.)
    """
    sb, cb = math.sin(qb), math.cos(qb)
    k3c, k3s = c.K3 * cb, c.K3 * sb
    m11, m12, m22 = c.K1 + c.K2 + 2.0 * k3c, c.K2 + k3c, c.K2         # TwoLinkArm.inertia
    det = m11 * m22 - m12 * m12
    i11, i12, i22 = m22 / det, -m12 / det, m11 / det
    ra = ta + k3s * (wb * wb + 2.0 * wa * wb) - c.ba * wa              # tau - TwoLinkArm.coriolis
    rb = tb - k3s * wa * wa - c.bb * wb
    alpha_a, alpha_b = i11 * ra + i12 * rb, i12 * ra + i22 * rb
    la, lb = c.la, c.lb
    sa, ca = math.sin(qa), math.cos(qa)
    sab, cab = sa * cb + ca * sb, ca * cb - sa * sb
    j11, j12, j21, j22 = -la * sa - lb * sab, -lb * sab, la * ca + lb * cab, lb * cab   # tip_jacobian
    wab2, wa2 = (wa + wb) * (wa + wb), wa * wa
    bx = -la * ca * wa2 - lb * cab * wab2                              # tip_bias_acceleration
    by = -la * sa * wa2 - lb * sab * wab2
    return ((i11, i12, i22), (j11, j12, j21, j22), (alpha_a, alpha_b),
            (j11 * alpha_a + j12 * alpha_b + bx, j21 * alpha_a + j22 * alpha_b + by))


def _force_map(inv, jac, sx, sy):
    """Joint-acceleration gains P (2x2) and tip-acceleration gains G = J Minv P.

    P = Minv J^T-block, where the J^T block's columns are (sx * dx/dq, sy * dy/dq).
    """
    i11, i12, i22 = inv
    j11, j12, j21, j22 = jac
    # J^T block columns: force x (sign sx), force y (sign sy)
    t11, t12, t21, t22 = sx * j11, sy * j21, sx * j12, sy * j22
    p11, p12 = i11 * t11 + i12 * t21, i11 * t12 + i12 * t22
    p21, p22 = i12 * t11 + i22 * t21, i12 * t12 + i22 * t22
    g11, g12 = j11 * p11 + j12 * p21, j11 * p12 + j12 * p22
    g21, g22 = j21 * p11 + j22 * p21, j21 * p12 + j22 * p22
    return (p11, p12, p21, p22), (g11, g12, g21, g22)


def accelerations(arm1: TwoLinkArm, arm2: TwoLinkArm, theta, omega, tau,
                  mass: float, mu: float, g: float, guess=None):
    """Joint accelerations th'' and interaction forces F for joint torques ``tau``.

    Parameters
    ----------
    arm1, arm2 : TwoLinkArm
    theta, omega, tau : sequences of 4 floats
        Joint angles, rates, and the total applied torque u + T_d.
    mass : float
        The load mass while it is held; 0 when it is not (then F = 0).
    mu, g : float
    guess : (ax, ay), optional
        Where Newton's method starts (default (0, 0)); a nearby solution saves iterations.

    Returns
    -------
    (alpha, F, a) : two 4-tuples and a 2-tuple
        th'' [rad/s^2], F = (F1, Fs1y, F2, Fs2y) [N] and the load acceleration [m/s^2].

    Raises
    ------
    ForceSolveError
        If Newton's method on the load acceleration does not converge.
    """
    inv1, jac1, al1, a01 = _arm_free_motion(arm1, theta[0], theta[1], omega[0], omega[1], tau[0], tau[1])
    inv2, jac2, al2, a02 = _arm_free_motion(arm2, theta[2], theta[3], omega[2], omega[3], tau[2], tau[3])
    if mass == 0.0:
        return (al1[0], al1[1], al2[0], al2[1]), (0.0, 0.0, 0.0, 0.0), None

    p1, g1 = _force_map(inv1, jac1, 1.0, -1.0)    # arm 1: F1 along +x, Fs1y along -y
    p2, g2 = _force_map(inv2, jac2, -1.0, -1.0)   # arm 2: F2 along -x, Fs2y along -y
    cx, cy = 0.5 * (a01[0] + a02[0]), 0.5 * (a01[1] + a02[1])
    h = 0.5 * mass
    wg = h * g
    mu2 = mu * mu
    # loads accelerate gently: (0, 0) is a better start than the unloaded tip acceleration
    ax, ay = (0.0, 0.0) if guess is None else guess
    for _ in range(MAX_NEWTON_ITERATIONS):
        q = math.sqrt((h * ay) ** 2 + wg * wg)
        grip = q / mu
        dgrip = h * h * ay / (mu2 * grip)
        fs = h * ay
        if ax >= 0.0:
            f1, f2, df1x, df2x = grip, grip + mass * ax, 0.0, mass
        else:
            f1, f2, df1x, df2x = grip - mass * ax, grip, -mass, 0.0
        # residual R(a) = a - 0.5 (a0_1 + a0_2 + G1 f_1 + G2 f_2), f_1 = (F1, Fs), f_2 = (F2, Fs)
        rx = ax - cx - 0.5 * (g1[0] * f1 + g1[1] * fs + g2[0] * f2 + g2[1] * fs)
        ry = ay - cy - 0.5 * (g1[2] * f1 + g1[3] * fs + g2[2] * f2 + g2[3] * fs)
        # Jacobian dR/da; df/dax = (df1x, 0), df/day = (dgrip, h)
        d11 = 1.0 - 0.5 * (g1[0] * df1x + g2[0] * df2x)
        d12 = -0.5 * (g1[0] * dgrip + g1[1] * h + g2[0] * dgrip + g2[1] * h)
        d21 = -0.5 * (g1[2] * df1x + g2[2] * df2x)
        d22 = 1.0 - 0.5 * (g1[2] * dgrip + g1[3] * h + g2[2] * dgrip + g2[3] * h)
        det = d11 * d22 - d12 * d21
        dx = (d22 * rx - d12 * ry) / det
        dy = (d11 * ry - d21 * rx) / det
        ax -= dx
        ay -= dy
        if not (math.isfinite(ax) and math.isfinite(ay)):
            break
        if abs(dx) + abs(dy) <= 1e-14 * (1.0 + abs(ax) + abs(ay)):
            f1, f2, fs = interaction_forces(mass, ax, ay, mu, g)
            return ((al1[0] + p1[0] * f1 + p1[1] * fs, al1[1] + p1[2] * f1 + p1[3] * fs,
                     al2[0] + p2[0] * f2 + p2[1] * fs, al2[1] + p2[2] * f2 + p2[3] * fs),
                    (f1, fs, f2, fs), (ax, ay))
    raise ForceSolveError(
        f"implicit interaction-force solve did not converge in {MAX_NEWTON_ITERATIONS} Newton "
        f"iterations (load mass {mass!r} kg, last load acceleration ({ax!r}, {ay!r}) m/s^2, "
        f"theta={tuple(theta)!r}, omega={tuple(omega)!r})")


def load_acceleration(arm1: TwoLinkArm, arm2: TwoLinkArm, theta, omega, alpha) -> tuple[float, float]:
    """Acceleration of the grasp midpoint, (a_tip1 + a_tip2) / 2, for given th''."""
    out = [0.0, 0.0]
    for c, i in ((arm1, 0), (arm2, 2)):
        j11, j12, j21, j22 = tip_jacobian(c.la, c.lb, theta[i], theta[i + 1])
        bx, by = tip_bias_acceleration(c.la, c.lb, theta[i], theta[i + 1], omega[i], omega[i + 1])
        out[0] += 0.5 * (j11 * alpha[i] + j12 * alpha[i + 1] + bx)
        out[1] += 0.5 * (j21 * alpha[i] + j22 * alpha[i + 1] + by)
    return out[0], out[1]
