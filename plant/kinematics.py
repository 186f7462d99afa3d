"""Planar two-link arm kinematics (docs/model.md).

Each arm is a two-link chain whose base sits on the x axis. Arm 1 (joints 1, 2)
has its base at (+d2/2, 0), arm 2 (joints 3, 4) at (-d2/2, 0) (Eq. 1).

Functions work on plain floats for one arm so that the hot paths (the plant's
right-hand side, the inverse kinematics) stay free of small-array overhead.
"""
from __future__ import annotations

import math


def arm_bases(d2: float) -> tuple[float, float]:
    """x coordinates of the bases of arm 1 and arm 2 (Eq. 1)."""
    return 0.5 * d2, -0.5 * d2


def tip_position(base_x: float, la: float, lb: float, qa: float, qb: float) -> tuple[float, float]:
    """Tip position of one arm with links ``la``, ``lb`` at joint angles ``qa``, ``qb``."""
    qab = qa + qb
    return (base_x + la * math.cos(qa) + lb * math.cos(qab),
            la * math.sin(qa) + lb * math.sin(qab))


def tip_jacobian(la: float, lb: float, qa: float, qb: float) -> tuple[float, float, float, float]:
    """Tip Jacobian d(x, y)/d(qa, qb) of one arm, row-major (j11, j12, j21, j22)."""
    sa, ca = math.sin(qa), math.cos(qa)
    sab, cab = math.sin(qa + qb), math.cos(qa + qb)
    return (-la * sa - lb * sab, -lb * sab,
            la * ca + lb * cab, lb * cab)


def tip_bias_acceleration(la: float, lb: float, qa: float, qb: float,
                          wa: float, wb: float) -> tuple[float, float]:
    """The velocity term J'(q, q') q' of the tip acceleration of one arm."""
    wab = wa + wb
    sa, ca = math.sin(qa), math.cos(qa)
    sab, cab = math.sin(qa + qb), math.cos(qa + qb)
    return (-la * ca * wa * wa - lb * cab * wab * wab,
            -la * sa * wa * wa - lb * sab * wab * wab)
