"""The MIMO fuzzy unit: per joint, (e, de) -> (lambda, Gamma) (paper Fig. 3, 4, Table 1).

1. Fuzzification: ``x_e = sat(SF_e * e)``, ``x_de = sat(SF_de * de)``, each graded by the input
   triangles (:mod:`~controller.fuzzy.membership`).
2. Inference (Mamdani): rule strength = min of the two antecedent grades (AND), each consequent
   triangle is clipped at the strength (implication = min), clipped sets are joined by max.
3. Defuzzification: exact centroid of the aggregated, piecewise-linear set.

:class:`FuzzyUnit` is the fast path called by the controller at every step: the rule table
(:mod:`~controller.fuzzy.rules`) as integer indices and the centroid as closed-form sums over the
clipped output triangles; it agrees with :func:`~controller.fuzzy.defuzz.centroid` to rounding.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Sequence

from plant.validate import Rule, validate

from .defuzz import EmptyOutputSetError
from .membership import output_membership_functions
from .rules import OUTPUT_TERMS, RULE_TABLE

#: Number of joints handled by :meth:`FuzzyUnit.evaluate_joints` (two arms, two joints each).
N_JOINTS = 4


@dataclass(frozen=True)
class FuzzyParameters:
    """Design parameters of the fuzzy unit (docs/model.md; the same for every joint).

    Parameters
    ----------
    SF_e : float
        Scaling factor of the error, ``x_e = sat(SF_e e)``; positive.
    SF_de : float
        Scaling factor of the error derivative, ``x_de = sat(SF_de de)``; positive.
    lambda_centers : sequence of 5 float
        Centres of VS..VB for the slope parameter lambda; finite, strictly increasing.
    Gamma_centers : sequence of 5 float
        Centres of VS..VB for the control gain Gamma; finite, strictly increasing.

    Raises
    ------
    ValueError
        Naming the parameter, if one is invalid. Centres are stored as tuples of float.
    """

    SF_e: float = 100.0
    SF_de: float = 5.0
    lambda_centers: tuple[float, ...] = (0.5, 1.0, 2.0, 4.0, 8.0)
    Gamma_centers: tuple[float, ...] = (100.0, 150.0, 200.0, 300.0, 400.0)

    #: The checks, in order (:mod:`plant.validate`).
    RULES: ClassVar[tuple[Rule, ...]] = (
        *(Rule("finite", name) for name in ("SF_e", "SF_de", "lambda_centers", "Gamma_centers")),
        Rule("positive", "SF_e"),
        Rule("positive", "SF_de"),
        Rule("increasing", "lambda_centers"),
        Rule("increasing", "Gamma_centers"),
    )

    def __post_init__(self) -> None:
        validate(self)


class _OutputSet:
    """Precomputed closed-form centroid terms for the five triangles of one output.

    For a triangle with left foot ``L``, peak ``c``, widths ``hl = c - L``, ``hr``, clipped at
    ``w``: area ``(hl + hr) q`` with ``q = w - w^2/2``, first moment
    ``q (hl L + hr c) + hl^2 (w/2 - w^3/6) + hr^2 (w/2 - w^2/2 + w^3/6)``.
    Adjacent triangles k, k+1 (feet at the neighbouring centres) overlap only on
    ``[c_k, c_k+1]`` (width ``h``) where ``max(p, q) = p + q - min(p, q)`` and
    ``min(w_k, w_k+1, t, 1 - t)`` is a tent clipped at ``m = min(w_k, w_k+1, 1/2)``: area
    ``h (m - m^2)``, moment ``h (m - m^2) (c_k + h/2)``. Other pairs touch in one point only.
    """

    __slots__ = ("width", "p", "hl2", "hr2", "gap", "gap_mid")

    def __init__(self, centers: Sequence[float]) -> None:
        tris = output_membership_functions(centers)
        self.width = tuple(c - a for a, _, c in tris)          # hl + hr
        self.p = tuple((b - a) * a + (c - b) * b for a, b, c in tris)
        self.hl2 = tuple((b - a) ** 2 for a, b, _ in tris)
        self.hr2 = tuple((c - b) ** 2 for _, b, c in tris)
        cs = tuple(b for _, b, _ in tris)
        self.gap = tuple(hi - lo for lo, hi in zip(cs, cs[1:]))
        self.gap_mid = tuple(0.5 * (lo + hi) for lo, hi in zip(cs, cs[1:]))


class FuzzyUnit:
    """MIMO fuzzy unit: ``(e, de) -> (lambda, Gamma)`` per joint (paper Fig. 3, 4, Table 1).

    Built once from :class:`FuzzyParameters`; holds no state that changes, so every call is a
    pure function of its arguments.

    Parameters
    ----------
    params : FuzzyParameters
        Scaling factors and output centres.
    """

    def __init__(self, params: FuzzyParameters | None = None) -> None:
        if params is None:
            params = FuzzyParameters()
        if not isinstance(params, FuzzyParameters):
            raise ValueError(f"params must be a FuzzyParameters, got {type(params).__name__}")
        self.params = params
        self._sf_e = params.SF_e
        self._sf_de = params.SF_de
        lam = {t: k for k, t in enumerate(OUTPUT_TERMS)}
        # Consequent indices per rule, flattened: [5 * i_e + i_de].
        self._lambda_rule = tuple(lam[cell[0]] for row in RULE_TABLE for cell in row)
        self._gamma_rule = tuple(lam[cell[1]] for row in RULE_TABLE for cell in row)
        self._lambda_set = _OutputSet(params.lambda_centers)
        self._gamma_set = _OutputSet(params.Gamma_centers)
        self.lambda_triangles = output_membership_functions(params.lambda_centers)
        self.Gamma_triangles = output_membership_functions(params.Gamma_centers)

    # ------------------------------------------------------------------ public, checked

    def evaluate(self, e: float, de: float) -> tuple[float, float]:
        """Slope parameter and control gain of one joint.

        Parameters
        ----------
        e : float
            Tracking error of the joint [rad].
        de : float
            Its time derivative [rad/s].

        Returns
        -------
        (lambda, Gamma) : tuple of float

        Raises
        ------
        ValueError
            If ``e`` or ``de`` is NaN or infinite.
        """
        if not math.isfinite(e):
            raise ValueError(f"e must be finite, got {e!r}")
        if not math.isfinite(de):
            raise ValueError(f"de must be finite, got {de!r}")
        return self._evaluate(e, de)

    def evaluate_joints(self, e: Sequence[float], de: Sequence[float]
                        ) -> tuple[tuple[float, float, float, float],
                                   tuple[float, float, float, float]]:
        """Slope parameters and control gains of the four joints.

        Parameters
        ----------
        e : sequence of 4 float
            Tracking errors of joints 1..4 [rad].
        de : sequence of 4 float
            Their time derivatives [rad/s].

        Returns
        -------
        lambdas, Gammas : tuple of 4 float each

        Raises
        ------
        ValueError
            If a sequence does not have 4 entries or an entry is NaN or infinite (the message
            names it, e.g. ``e[2]``).
        """
        if len(e) != N_JOINTS:
            raise ValueError(f"e must have {N_JOINTS} entries, got {len(e)}")
        if len(de) != N_JOINTS:
            raise ValueError(f"de must have {N_JOINTS} entries, got {len(de)}")
        isfinite = math.isfinite
        for k in range(N_JOINTS):
            if not isfinite(e[k]):
                raise ValueError(f"e[{k}] must be finite, got {e[k]!r}")
            if not isfinite(de[k]):
                raise ValueError(f"de[{k}] must be finite, got {de[k]!r}")
        ev = self._evaluate
        l0, g0 = ev(e[0], de[0])
        l1, g1 = ev(e[1], de[1])
        l2, g2 = ev(e[2], de[2])
        l3, g3 = ev(e[3], de[3])
        return (l0, l1, l2, l3), (g0, g1, g2, g3)

    def clip_levels(self, e: float, de: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Rule-strength clip levels of VS..VB for lambda and for Gamma (for inspection/tests).

        Parameters
        ----------
        e, de : float
            Error and its derivative; must be finite.

        Returns
        -------
        lambda_levels, Gamma_levels : tuple of 5 float each
        """
        if not math.isfinite(e):
            raise ValueError(f"e must be finite, got {e!r}")
        if not math.isfinite(de):
            raise ValueError(f"de must be finite, got {de!r}")
        lam, gam = self._fire(e, de)
        return tuple(lam), tuple(gam)

    # ------------------------------------------------------------------ private fast path

    @staticmethod
    def _fuzzify(x: float) -> tuple[int, float, float]:
        """Saturate and grade a normalised input: ``(i, mu_i, mu_i+1)``, other grades are 0.

        On ``[p_i, p_i+1]`` (peaks 0.5 apart) NB..PB reduce to ``mu_i = (p_i+1 - x) / 0.5`` and
        ``mu_i+1 = (x - p_i) / 0.5``; this is :func:`input_memberships` without the zeros.
        """
        if x >= 1.0:
            return 3, 0.0, 1.0
        if x <= -1.0:
            return 0, 1.0, 0.0
        u = (x + 1.0) * 2.0          # position in units of the half-width, in [0, 4)
        i = int(u)
        frac = u - i
        return i, 1.0 - frac, frac

    def _fire(self, e: float, de: float) -> tuple[list[float], list[float]]:
        """Clip level of each output term: max over rules of min of antecedent grades."""
        ie, a0, a1 = self._fuzzify(self._sf_e * e)
        jd, b0, b1 = self._fuzzify(self._sf_de * de)
        lam = [0.0, 0.0, 0.0, 0.0, 0.0]
        gam = [0.0, 0.0, 0.0, 0.0, 0.0]
        lrule = self._lambda_rule
        grule = self._gamma_rule
        base = 5 * ie + jd
        # The (up to) four rules with non-zero antecedents: (ie|ie+1) x (jd|jd+1).
        for r, w in ((base, a0 if a0 < b0 else b0), (base + 1, a0 if a0 < b1 else b1),
                     (base + 5, a1 if a1 < b0 else b0), (base + 6, a1 if a1 < b1 else b1)):
            if w > 0.0:
                k = lrule[r]
                if w > lam[k]:
                    lam[k] = w
                k = grule[r]
                if w > gam[k]:
                    gam[k] = w
        return lam, gam

    @staticmethod
    def _defuzzify(out: _OutputSet, levels: list[float]) -> float:
        """Exact centroid of the clipped-and-joined output set, in closed form."""
        area = 0.0
        moment = 0.0
        width, p, hl2, hr2 = out.width, out.p, out.hl2, out.hr2
        prev = 0.0
        for k in range(5):
            w = levels[k]
            if w > 0.0:
                w2 = w * w
                q = w - 0.5 * w2
                w3 = w2 * w / 6.0
                area += width[k] * q
                moment += q * p[k] + hl2[k] * (0.5 * w - w3) + hr2[k] * (0.5 * w - 0.5 * w2 + w3)
                if prev > 0.0:
                    m = w if w < prev else prev
                    if m > 0.5:
                        m = 0.5
                    ov = out.gap[k - 1] * (m - m * m)
                    area -= ov
                    moment -= ov * out.gap_mid[k - 1]
            prev = w
        if not area > 0.0:
            raise EmptyOutputSetError(f"aggregated output set has zero area (levels {levels!r})")
        return moment / area

    def _evaluate(self, e: float, de: float) -> tuple[float, float]:
        lam, gam = self._fire(e, de)
        return self._defuzzify(self._lambda_set, lam), self._defuzzify(self._gamma_set, gam)
