"""MIMO fuzzy unit that tunes the sliding-surface slope and the control gain (model.md section 7).

For every joint the unit maps the tracking error ``e`` and its derivative ``de`` to the slope
parameter ``lambda`` and the control gain ``Gamma`` (paper Fig. 4, Table 1):

1. Fuzzification: ``x_e = sat(SF_e * e)``, ``x_de = sat(SF_de * de)``, each graded by five
   triangles NB, NS, Z, PS, PB peaking at -1, -0.5, 0, 0.5, 1 (half-width 0.5).
2. Inference (Mamdani): rule strength = min of the two antecedent grades (AND), each consequent
   triangle is clipped at the strength (implication = min), clipped sets are joined by max.
3. Defuzzification: exact centroid of the aggregated, piecewise-linear set.

The module keeps the three parts apart, as scikit-fuzzy does: membership functions are pure
functions (:func:`trimf`, :func:`input_memberships`, :func:`output_membership_functions`), the
rules are data (:data:`RULE_TABLE`), and defuzzification is its own function (:func:`centroid`).

:class:`FuzzyUnit` is the fast path called by the controller at every step. It precomputes the
rule table as integer indices and the centroid as closed-form sums over the clipped output
triangles (see :meth:`FuzzyUnit._defuzzify`); it agrees with :func:`centroid` to rounding.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

__all__ = [
    "INPUT_TERMS",
    "OUTPUT_TERMS",
    "RULE_TABLE",
    "N_JOINTS",
    "EmptyOutputSetError",
    "sat",
    "trimf",
    "input_memberships",
    "output_membership_functions",
    "centroid",
    "FuzzyParameters",
    "FuzzyUnit",
]

INPUT_TERMS: tuple[str, ...] = ("NB", "NS", "Z", "PS", "PB")
OUTPUT_TERMS: tuple[str, ...] = ("VS", "S", "M", "B", "VB")

#: Peaks of the input triangles NB..PB on the normalised universe [-1, 1].
INPUT_PEAKS: tuple[float, ...] = (-1.0, -0.5, 0.0, 0.5, 1.0)
#: Half-width of every input triangle; neighbours overlap at membership 0.5.
INPUT_HALF_WIDTH = 0.5

#: Table 1 of the paper. ``RULE_TABLE[i][j]`` is the consequent ``(lambda_term, Gamma_term)`` of
#: the rule "if e is INPUT_TERMS[i] and de is INPUT_TERMS[j]". Rows: e; columns: de.
RULE_TABLE: tuple[tuple[tuple[str, str], ...], ...] = (
    # de:  NB           NS           Z             PS           PB
    (("M", "M"), ("S", "B"), ("VS", "VB"), ("S", "B"), ("M", "M")),   # e = NB
    (("B", "S"), ("M", "M"), ("S", "B"), ("M", "M"), ("B", "S")),     # e = NS
    (("VB", "VS"), ("B", "S"), ("M", "M"), ("B", "S"), ("VB", "VS")),  # e = Z
    (("B", "S"), ("M", "M"), ("S", "B"), ("M", "M"), ("B", "S")),     # e = PS
    (("M", "M"), ("S", "B"), ("VS", "VB"), ("S", "B"), ("M", "M")),   # e = PB
)

#: Number of joints handled by :meth:`FuzzyUnit.evaluate_joints` (two arms, two joints each).
N_JOINTS = 4


class EmptyOutputSetError(ValueError):
    """The aggregated output fuzzy set has zero area, so it has no centroid."""


# --------------------------------------------------------------------------- membership


def sat(x: float) -> float:
    """Saturation: clip ``x`` to the normalised universe [-1, 1].

    Parameters
    ----------
    x : float
        Scaled input, ``SF * e``.

    Returns
    -------
    float
        ``min(max(x, -1), 1)``.
    """
    if x > 1.0:
        return 1.0
    if x < -1.0:
        return -1.0
    return float(x)


def trimf(x: float, a: float, b: float, c: float) -> float:
    """Triangular membership function with feet ``a``, ``c`` and peak ``b``.

    Parameters
    ----------
    x : float
        Point of the universe.
    a, b, c : float
        Left foot, peak and right foot, ``a <= b <= c``. ``a == b`` or ``b == c`` give a
        shoulder (the grade jumps to 1 at ``b``), as in ``skfuzzy.trimf``.

    Returns
    -------
    float
        Grade of membership in [0, 1].

    Raises
    ------
    ValueError
        If not ``a <= b <= c``.
    """
    if not (a <= b <= c):
        raise ValueError(f"trimf requires a <= b <= c, got (a, b, c) = ({a!r}, {b!r}, {c!r})")
    if x == b:
        return 1.0
    if a < x < b:
        return (x - a) / (b - a)
    if b < x < c:
        return (c - x) / (c - b)
    return 0.0


_INPUT_TRIANGLES: tuple[tuple[float, float, float], ...] = tuple(
    (p - INPUT_HALF_WIDTH, p, p + INPUT_HALF_WIDTH) for p in INPUT_PEAKS
)


def input_memberships(x: float) -> tuple[float, float, float, float, float]:
    """Grades of a normalised input in NB, NS, Z, PS, PB.

    Parameters
    ----------
    x : float
        Normalised input; it is saturated to [-1, 1] first (so ``NB(-1) = PB(1) = 1`` and
        every input outside the universe is graded like its end point).

    Returns
    -------
    tuple of 5 float
        Grades in the order of :data:`INPUT_TERMS`. At most two adjacent grades are non-zero
        and they sum to 1.

    Raises
    ------
    ValueError
        If ``x`` is NaN.
    """
    if math.isnan(x):
        raise ValueError(f"x must not be NaN, got {x!r}")
    xs = sat(x)
    return tuple(trimf(xs, a, b, c) for a, b, c in _INPUT_TRIANGLES)  # type: ignore[return-value]


def _validate_centers(name: str, centers: Sequence[float]) -> tuple[float, ...]:
    """Return ``centers`` as a tuple of 5 finite, strictly increasing floats or raise."""
    try:
        values = tuple(float(c) for c in centers)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of 5 numbers, got {centers!r}") from None
    if len(values) != len(OUTPUT_TERMS):
        raise ValueError(f"{name} must have {len(OUTPUT_TERMS)} centres, got {len(values)}: "
                         f"{centers!r}")
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name} must be finite, got {centers!r}")
    if not all(lo < hi for lo, hi in zip(values, values[1:])):
        raise ValueError(f"{name} must be strictly increasing, got {centers!r}")
    return values


def output_membership_functions(
        centers: Sequence[float]) -> tuple[tuple[float, float, float], ...]:
    """Triangles VS, S, M, B, VB of an output variable (model.md section 7, the [choice]).

    Each triangle peaks at its centre and has its feet at the neighbouring centres; the outer
    feet are mirrored, ``c1 - (c2 - c1)`` and ``c5 + (c5 - c4)``.

    Parameters
    ----------
    centers : sequence of 5 float
        Finite, strictly increasing centres ``c1..c5``.

    Returns
    -------
    tuple of 5 (a, b, c)
        Feet and peak of each triangle, in the order of :data:`OUTPUT_TERMS`.

    Raises
    ------
    ValueError
        If ``centers`` is not 5 finite, strictly increasing numbers.
    """
    c = _validate_centers("centers", centers)
    feet = (c[0] - (c[1] - c[0]),) + c + (c[4] + (c[4] - c[3]),)
    return tuple((feet[k], feet[k + 1], feet[k + 2]) for k in range(len(c)))


# --------------------------------------------------------------------------- defuzzification


def _aggregate(y: float, triangles, levels) -> float:
    """Mamdani aggregated grade ``max_k min(w_k, tri_k(y))`` at one point."""
    mu = 0.0
    for (a, b, c), w in zip(triangles, levels):
        if w > 0.0:
            g = min(w, trimf(y, a, b, c))
            if g > mu:
                mu = g
    return mu


def centroid(triangles: Sequence[tuple[float, float, float]],
             clip_levels: Sequence[float]) -> float:
    """Exact centroid of the Mamdani aggregate ``mu(y) = max_k min(w_k, tri_k(y))``.

    Parameters
    ----------
    triangles : sequence of (a, b, c)
        Consequent triangles, each with ``a <= b <= c`` and ``a < c``.
    clip_levels : sequence of float
        Clip level (rule strength) ``w_k`` in [0, 1] of each triangle; 0 switches it off.

    Returns
    -------
    float
        ``integral(y * mu) / integral(mu)``.

    Raises
    ------
    ValueError
        If the lengths differ, a triangle is malformed or a level is outside [0, 1].
    EmptyOutputSetError
        If the aggregated set has zero area (for instance all levels are 0).

    Notes
    -----
    ``mu`` is piecewise linear. Its breakpoints are among: the triangle vertices, the points
    where a triangle edge crosses a clip level (its own or another triangle's) and the points
    where two edges cross. Between consecutive breakpoints ``mu`` is linear, so with the
    midpoint ``m`` and width ``h`` of the piece, ``integral(mu) = h mu(m)`` and
    ``integral(y mu) = h m mu(m) + slope h**3 / 12`` exactly. ``mu`` is sampled strictly inside
    each piece (at its quarter points), so jumps at shoulder triangles (``a == b``) are handled.
    No grid is involved: the result is exact up to rounding.
    """
    tris = [tuple(float(v) for v in t) for t in triangles]
    levels = [float(w) for w in clip_levels]
    if len(tris) != len(levels):
        raise ValueError(f"triangles and clip_levels must have the same length, got "
                         f"{len(tris)} and {len(levels)}")
    for t in tris:
        if len(t) != 3 or not all(math.isfinite(v) for v in t) or not (t[0] <= t[1] <= t[2]) \
                or not t[0] < t[2]:
            raise ValueError(f"triangles must be finite (a, b, c) with a <= b <= c and a < c, "
                             f"got {t!r}")
    for w in levels:
        if not 0.0 <= w <= 1.0:  # also rejects NaN
            raise ValueError(f"clip_levels must lie in [0, 1], got {w!r}")

    active = [(t, w) for t, w in zip(tris, levels) if w > 0.0]
    if not active:
        raise EmptyOutputSetError("aggregated output set is empty: all clip levels are 0")

    # Edges as (x0, y0, x1, y1) line segments with x0 < x1.
    edges = []
    points = set()
    for (a, b, c), _ in active:
        points.update((a, b, c))
        if b > a:
            edges.append((a, 0.0, b, 1.0))
        if c > b:
            edges.append((b, 1.0, c, 0.0))
    clip = [w for _, w in active if w < 1.0]
    for x0, y0, x1, y1 in edges:
        for w in clip:  # where this edge crosses a clip level
            points.add(x0 + (w - y0) * (x1 - x0) / (y1 - y0))
    for i, (p0, q0, p1, q1) in enumerate(edges):  # where two edges cross
        s1 = (q1 - q0) / (p1 - p0)
        for r0, t0, r1, t1 in edges[i + 1:]:
            s2 = (t1 - t0) / (r1 - r0)
            if s1 != s2:
                # q0 + s1 (x - p0) = t0 + s2 (x - r0)
                x = (t0 - q0 + s1 * p0 - s2 * r0) / (s1 - s2)
                if max(p0, r0) < x < min(p1, r1):
                    points.add(x)

    lo = min(t[0] for t, _ in active)
    hi = max(t[2] for t, _ in active)
    xs = sorted(x for x in points if lo <= x <= hi)

    area = 0.0
    moment = 0.0
    for x0, x1 in zip(xs, xs[1:]):
        h = x1 - x0
        if h <= 0.0:
            continue
        mu_q1 = _aggregate(x0 + 0.25 * h, tris, levels)
        mu_q3 = _aggregate(x0 + 0.75 * h, tris, levels)
        mu_mid = 0.5 * (mu_q1 + mu_q3)
        slope = (mu_q3 - mu_q1) / (0.5 * h)
        mid = 0.5 * (x0 + x1)
        area += h * mu_mid
        moment += h * mid * mu_mid + slope * h ** 3 / 12.0
    if not area > 0.0:
        raise EmptyOutputSetError(f"aggregated output set has zero area (area = {area!r})")
    return moment / area


# --------------------------------------------------------------------------- parameters


def _validate_scale(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return v


@dataclass(frozen=True)
class FuzzyParameters:
    """Design parameters of the fuzzy unit (model.md section 7; the same for every joint).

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

    def __post_init__(self) -> None:
        object.__setattr__(self, "SF_e", _validate_scale("SF_e", self.SF_e))
        object.__setattr__(self, "SF_de", _validate_scale("SF_de", self.SF_de))
        object.__setattr__(self, "lambda_centers",
                           _validate_centers("lambda_centers", self.lambda_centers))
        object.__setattr__(self, "Gamma_centers",
                           _validate_centers("Gamma_centers", self.Gamma_centers))


# --------------------------------------------------------------------------- the unit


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
