"""Closed-form inverse kinematics of one planar two-link arm, and its inverse tip Jacobian.

The forward kinematics and the Jacobian are those of :mod:`plant.kinematics`, so the plant and
the reference cannot disagree on the geometry. A target outside the workspace, or at a singular
pose, is a ValueError that names the arm, the time and the target: never a NaN.
"""
from __future__ import annotations

import math
from typing import Optional

from plant.kinematics import tip_jacobian

__all__ = ["SINGULARITY_TOLERANCE", "WORKSPACE_TOLERANCE", "inverse_kinematics", "inverse_velocity"]

#: Smallest admissible ``|sin(elbow angle)|``; below it the tip Jacobian (det = La Lb sin qb) is
#: taken as singular: the arm is stretched or folded and the rates are undefined.
SINGULARITY_TOLERANCE = 1e-9

#: Slack on the cosine of the elbow angle before a target counts as outside the workspace
#: (rather than on its boundary, which is a singular pose).
WORKSPACE_TOLERANCE = 1e-12

_TWO_PI = 2.0 * math.pi


def inverse_kinematics(base_x: float, la: float, lb: float, x: float, y: float,
                       elbow_sign: float, *, qa_centre: float = 0.0,
                       arm: Optional[int] = None, t: Optional[float] = None
                       ) -> tuple[float, float]:
    """Closed-form inverse kinematics of one planar two-link arm.

    Parameters
    ----------
    base_x : float
        x coordinate of the arm's base (on the x axis) [m].
    la, lb : float
        Lengths of the first (shoulder) and second (elbow) link [m], > 0.
    x, y : float
        Target tip position [m].
    elbow_sign : float
        Branch: > 0 gives an elbow angle ``qb`` in (0, pi), < 0 in (-pi, 0).
    qa_centre : float, optional
        Centre of the 2 pi window ``(qa_centre - pi, qa_centre + pi]`` the shoulder angle is
        reported in (0 gives (-pi, pi]; pi keeps an angle near pi continuous).
    arm, t : optional
        Arm number and time, used only to make an error message say where it happened.

    Returns
    -------
    qa, qb : float
        Shoulder and elbow angles [rad] with ``tip_position(base_x, la, lb, qa, qb) == (x, y)``.

    Raises
    ------
    ValueError
        If the target lies outside the annulus ``|la - lb| <= |p - base| <= la + lb`` (beyond
        :data:`WORKSPACE_TOLERANCE` on the elbow cosine), or on its boundary or so close to it that
        ``|sin qb| < SINGULARITY_TOLERANCE`` (stretched or folded arm, singular Jacobian).

    Notes
    -----
    Law of cosines: ``cos qb = (|p - base|^2 - la^2 - lb^2) / (2 la lb)``,
    ``qb = atan2(s sqrt(1 - cos^2 qb), cos qb)`` with s the elbow sign, and
    ``qa = atan2(dy, dx) - atan2(lb sin qb, la + lb cos qb)``.
    """
    dx = x - base_x
    cos_b = (dx * dx + y * y - la * la - lb * lb) / (2.0 * la * lb)
    sin_b_sq = 1.0 - cos_b * cos_b
    if not sin_b_sq >= SINGULARITY_TOLERANCE * SINGULARITY_TOLERANCE:
        raise ValueError(_ik_error(base_x, la, lb, x, y, cos_b, arm, t))
    sin_b = math.sqrt(sin_b_sq) if elbow_sign > 0.0 else -math.sqrt(sin_b_sq)
    qb = math.atan2(sin_b, cos_b)
    qa = math.atan2(y, dx) - math.atan2(lb * sin_b, la + lb * cos_b)
    qa = qa_centre + math.remainder(qa - qa_centre, _TWO_PI)
    return qa, qb


def _ik_error(base_x: float, la: float, lb: float, x: float, y: float, cos_b: float,
              arm: Optional[int], t: Optional[float]) -> str:
    """The message for a target the inverse kinematics cannot serve."""
    where = "" if arm is None else f"arm {arm} "
    when = "" if t is None else f" at t = {t!r} s"
    dx = x - base_x
    distance = math.sqrt(dx * dx + y * y)   # not hypot: CPython's own algorithm, which C cannot repeat
    low, high = abs(la - lb), la + lb
    target = f"target ({x!r}, {y!r}) m"
    if math.isnan(cos_b):
        return f"{where}inverse kinematics{when}: {target} is not a number"
    if abs(cos_b) > 1.0 + WORKSPACE_TOLERANCE:
        return (f"{where}cannot reach {target}{when}: its distance {distance!r} m from the base "
                f"({base_x!r}, 0) is outside the workspace [{low!r}, {high!r}] m")
    return (f"{where}{target}{when} gives a singular pose (distance {distance!r} m from the base "
            f"({base_x!r}, 0), workspace [{low!r}, {high!r}] m; |sin elbow| < "
            f"{SINGULARITY_TOLERANCE}): the joint rates are undefined")


def inverse_velocity(la: float, lb: float, qa: float, qb: float, vx: float, vy: float, *,
                     arm: Optional[int] = None, t: Optional[float] = None
                     ) -> tuple[float, float]:
    """Joint rates of one arm that give the tip velocity ``(vx, vy)``.

    Parameters
    ----------
    la, lb : float
        Link lengths [m].
    qa, qb : float
        Joint angles [rad].
    vx, vy : float
        Tip velocity [m/s].
    arm, t : optional
        Arm number and time, used only in the error message.

    Returns
    -------
    wa, wb : float
        Joint rates [rad/s], the solution of ``J(qa, qb) (wa, wb) = (vx, vy)`` with J from
        :func:`plant.kinematics.tip_jacobian`.

    Raises
    ------
    ValueError
        If the pose is singular (``|sin qb| < SINGULARITY_TOLERANCE``; det J = la lb sin qb).
    """
    j11, j12, j21, j22 = tip_jacobian(la, lb, qa, qb)
    det = j11 * j22 - j12 * j21
    if not abs(det) >= SINGULARITY_TOLERANCE * la * lb:
        where = "" if arm is None else f"arm {arm} "
        when = "" if t is None else f" at t = {t!r} s"
        raise ValueError(f"{where}pose (qa, qb) = ({qa!r}, {qb!r}) rad{when} is singular "
                         f"(det J = {det!r}): the joint rates are undefined")
    return (j22 * vx - j12 * vy) / det, (j11 * vy - j21 * vx) / det
