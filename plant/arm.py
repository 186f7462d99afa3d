"""One planar two-link arm: its lumped inertia constants, M, C and the tip kinematics (appendix ii).

The paper's A_1..A_6 are the K_1..K_6 it defines: for an arm with links a (shoulder) and b
(elbow), K1 = m_a k_a^2 + m_b L_a^2 + I_a, K2 = m_b k_b^2 + I_b, K3 = m_b L_a k_b (K4..K6 are
the same for arm 2). The dual-arm model (:mod:`plant.dynamics`) has one of these per arm; the
controller builds its nominal mass matrix from one of its own.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from .kinematics import tip_bias_acceleration, tip_jacobian


@dataclass(frozen=True)
class TwoLinkArm:
    """Lumped constants of one two-link arm.

    Attributes
    ----------
    K1, K2, K3 : float
        The inertia constants of appendix ii [kg m^2].
    la, lb : float
        Lengths of the shoulder and elbow links [m].
    ba, bb : float
        Viscous friction of the shoulder and elbow joints [N m s/rad].
    """

    K1: float
    K2: float
    K3: float
    la: float
    lb: float
    ba: float = 0.0
    bb: float = 0.0

    @classmethod
    def from_links(cls, m: Sequence[float], I: Sequence[float], L: Sequence[float],
                   k: Sequence[float], b: Sequence[float] = (0.0, 0.0)) -> "TwoLinkArm":
        """The arm of two links given as (shoulder, elbow) pairs of mass [kg], moment of inertia
        [kg m^2], length [m], centre-of-mass distance from the joint [m] and joint friction."""
        return cls(K1=m[0] * k[0] ** 2 + m[1] * L[0] ** 2 + I[0],
                   K2=m[1] * k[1] ** 2 + I[1],
                   K3=m[1] * L[0] * k[1],
                   la=L[0], lb=L[1], ba=b[0], bb=b[1])

    def inertia(self, qb: float) -> tuple[float, float, float]:
        """The mass-matrix block (m11, m12, m22) at elbow angle ``qb``."""
        k3c = self.K3 * math.cos(qb)
        return self.K1 + self.K2 + 2.0 * k3c, self.K2 + k3c, self.K2

    def coriolis(self, qb: float, wa: float, wb: float) -> tuple[float, float]:
        """C(th, th'): Coriolis, centrifugal and viscous friction torques, with Lagrange's factor 2
        in the Coriolis term (docs/model.md: the printed C_1 lacks it)."""
        k3s = self.K3 * math.sin(qb)
        return (-k3s * (wb * wb + 2.0 * wa * wb) + self.ba * wa,
                k3s * wa * wa + self.bb * wb)

    def tip_jacobian(self, qa: float, qb: float) -> tuple[float, float, float, float]:
        """d(tip x, tip y)/d(qa, qb), row-major."""
        return tip_jacobian(self.la, self.lb, qa, qb)

    def tip_bias_acceleration(self, qa: float, qb: float, wa: float, wb: float) -> tuple[float, float]:
        """J'(q, q') q', the velocity term of the tip acceleration."""
        return tip_bias_acceleration(self.la, self.lb, qa, qb, wa, wb)
