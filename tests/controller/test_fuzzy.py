"""Tests of the MIMO fuzzy unit (controller/fuzzy, docs/model.md, paper Table 1).

They need nothing beyond the project; the comparisons with scikit-fuzzy are in
test_fuzzy_vs_skfuzzy.py.
"""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

from controller.fuzzy import (
    INPUT_TERMS,
    OUTPUT_TERMS,
    RULE_TABLE,
    EmptyOutputSetError,
    FuzzyParameters,
    FuzzyUnit,
    centroid,
    input_memberships,
    output_membership_functions,
    sat,
    trimf,
)

# Table 1 of the paper, copied as printed: rows e_i = NB..PB, columns de_i = NB..PB,
# "lambda_term(Gamma_term)".
TABLE_1 = """
      NB      NS     Z       PS     PB
NB  M(M)    S(B)   VS(VB)  S(B)   M(M)
NS  B(S)    M(M)   S(B)    M(M)   B(S)
Z   VB(VS)  B(S)   M(M)    B(S)   VB(VS)
PS  B(S)    M(M)   S(B)    M(M)   B(S)
PB  M(M)    S(B)   VS(VB)  S(B)   M(M)
"""


def _parse_table_1():
    lines = [ln.split() for ln in TABLE_1.strip().splitlines()]
    columns = lines[0]
    table = {}
    for row in lines[1:]:
        e_term, cells = row[0], row[1:]
        for de_term, cell in zip(columns, cells, strict=True):
            m = re.fullmatch(r"([A-Z]+)\(([A-Z]+)\)", cell)
            table[e_term, de_term] = (m.group(1), m.group(2))
    return table


# --------------------------------------------------------------------------- rule table


def test_rule_table_equals_table_1_cell_by_cell():
    expected = _parse_table_1()
    assert len(expected) == 25
    assert INPUT_TERMS == ("NB", "NS", "Z", "PS", "PB")
    assert OUTPUT_TERMS == ("VS", "S", "M", "B", "VB")
    assert len(RULE_TABLE) == 5 and all(len(row) == 5 for row in RULE_TABLE)
    for i, e_term in enumerate(INPUT_TERMS):
        for j, de_term in enumerate(INPUT_TERMS):
            lam, gam = RULE_TABLE[i][j]
            exp_lam, exp_gam = expected[e_term, de_term]
            assert lam == exp_lam, f"lambda term of rule (e={e_term}, de={de_term})"
            assert gam == exp_gam, f"Gamma term of rule (e={e_term}, de={de_term})"


def test_paper_example_rule_ps_nb():
    # Paper text: "if e_i is PS and de_i is NB then lambda_i is B and Gamma_i is S".
    assert RULE_TABLE[INPUT_TERMS.index("PS")][INPUT_TERMS.index("NB")] == ("B", "S")


# --------------------------------------------------------------------------- membership


def test_trimf_peak_feet_and_edges():
    assert trimf(2.0, 1.0, 2.0, 4.0) == 1.0
    assert trimf(1.0, 1.0, 2.0, 4.0) == 0.0
    assert trimf(4.0, 1.0, 2.0, 4.0) == 0.0
    assert trimf(1.5, 1.0, 2.0, 4.0) == pytest.approx(0.5)
    assert trimf(3.0, 1.0, 2.0, 4.0) == pytest.approx(0.5)
    assert trimf(0.0, 1.0, 2.0, 4.0) == 0.0
    assert trimf(5.0, 1.0, 2.0, 4.0) == 0.0
    with pytest.raises(ValueError, match="a <= b <= c"):
        trimf(0.0, 2.0, 1.0, 4.0)


@pytest.mark.parametrize("k, peak", list(enumerate((-1.0, -0.5, 0.0, 0.5, 1.0))))
def test_input_memberships_peak_at_their_centres(k, peak):
    mu = input_memberships(peak)
    expected = [0.0] * 5
    expected[k] = 1.0
    assert mu == pytest.approx(tuple(expected), abs=1e-15)


@pytest.mark.parametrize("x, pair", [(-0.75, (0, 1)), (-0.25, (1, 2)), (0.25, (2, 3)),
                                     (0.75, (3, 4))])
def test_input_memberships_neighbours_overlap_at_one_half(x, pair):
    mu = input_memberships(x)
    for k in range(5):
        assert mu[k] == pytest.approx(0.5 if k in pair else 0.0, abs=1e-15)


def test_input_memberships_partition_of_unity():
    for x in np.linspace(-1.0, 1.0, 401):
        mu = input_memberships(float(x))
        assert sum(mu) == pytest.approx(1.0, abs=1e-14)
        assert sum(m > 0.0 for m in mu) <= 2


def test_saturation_clips_to_unit_interval():
    assert sat(3.0) == 1.0
    assert sat(-7.5) == -1.0
    assert sat(1.0 + 1e-12) == 1.0
    assert sat(-1.0 - 1e-12) == -1.0
    assert sat(0.3) == 0.3
    assert sat(-1.0) == -1.0
    assert input_memberships(1.05) == (0.0, 0.0, 0.0, 0.0, 1.0)
    assert input_memberships(5.0) == input_memberships(1.0) == (0.0, 0.0, 0.0, 0.0, 1.0)
    assert input_memberships(-5.0) == input_memberships(-1.0) == (1.0, 0.0, 0.0, 0.0, 0.0)


def test_unit_saturates_scaled_inputs():
    unit = FuzzyUnit(FuzzyParameters())
    # SF_e = 100, SF_de = 5: e = 0.01 and de = 0.2 are the edges of the universe.
    assert unit.evaluate(0.01, 0.05) == unit.evaluate(0.5, 0.05) == unit.evaluate(1e9, 0.05)
    assert unit.evaluate(0.003, -0.2) == unit.evaluate(0.003, -3.0)
    # and inside the universe it is not saturated
    assert unit.evaluate(0.009, 0.05) != unit.evaluate(0.01, 0.05)


def test_output_membership_functions_layout():
    tris = output_membership_functions((0.5, 1, 2, 4, 8))
    assert tris == ((0.0, 0.5, 1.0), (0.5, 1.0, 2.0), (1.0, 2.0, 4.0), (2.0, 4.0, 8.0),
                    (4.0, 8.0, 12.0))
    tris = output_membership_functions((100, 150, 200, 300, 400))
    assert tris[0] == (50.0, 100.0, 150.0) and tris[4] == (300.0, 400.0, 500.0)


# --------------------------------------------------------------------------- centroid


def _grid_centroid(triangles, levels, n=400001):
    """Brute force: sample the aggregate on a fine grid, trapezoidal integrals."""
    lo = min(t[0] for t in triangles)
    hi = max(t[2] for t in triangles)
    y = np.linspace(lo, hi, n)
    mu = np.zeros_like(y)
    for (a, b, c), w in zip(triangles, levels):
        tri = np.zeros_like(y)
        if b > a:
            tri = np.where((y > a) & (y < b), (y - a) / (b - a), tri)
        if c > b:
            tri = np.where((y > b) & (y < c), (c - y) / (c - b), tri)
        tri = np.where(y == b, 1.0, tri)
        mu = np.maximum(mu, np.minimum(w, tri))
    return float(np.trapezoid(y * mu, y) / np.trapezoid(mu, y))


def test_centroid_single_full_triangle_is_mean_of_vertices():
    assert centroid([(1.0, 2.0, 4.0)], [1.0]) == pytest.approx(7.0 / 3.0, rel=1e-14)
    assert centroid([(150.0, 200.0, 300.0)], [1.0]) == pytest.approx(650.0 / 3.0, rel=1e-14)


CENTROID_CASES = [
    # (triangles, clip levels)
    ([(1.0, 2.0, 4.0)], [0.3]),                                   # one clipped triangle
    ([(1.0, 2.0, 4.0), (2.0, 4.0, 8.0)], [0.3, 0.7]),             # adjacent, overlapping
    ([(1.0, 2.0, 4.0), (2.0, 4.0, 8.0)], [0.8, 0.6]),             # overlap above 1/2
    ([(0.0, 0.5, 1.0), (2.0, 4.0, 8.0)], [1.0, 0.25]),            # disjoint, a gap between
    ([(0.0, 3.0, 6.0), (1.0, 2.0, 5.0), (4.0, 4.5, 9.0)], [0.9, 1.0, 0.4]),  # edges cross
    ([(0.0, 0.0, 1.0), (0.5, 2.0, 2.0)], [0.6, 0.8]),             # shoulders (jumps)
    ([(50.0, 100.0, 150.0), (100.0, 150.0, 200.0), (150.0, 200.0, 300.0)], [0.2, 0.5, 0.1]),
]


@pytest.mark.parametrize("triangles, levels", CENTROID_CASES)
def test_exact_centroid_matches_brute_force_grid(triangles, levels):
    assert centroid(triangles, levels) == pytest.approx(_grid_centroid(triangles, levels),
                                                        rel=1e-7)


def test_exact_centroid_of_clipped_triangle_closed_form():
    # Triangle (1, 2, 4) clipped at w: trapezoid from 1 to 4 with top [1 + w, 4 - 2w].
    w = 0.4
    a, b, c = 1.0, 2.0, 4.0
    area = (c - a) * (w - w * w / 2)
    moment = ((b - a) * (a * (w - w * w / 2) + (b - a) * (w / 2 - w ** 3 / 6))
              + (c - b) * (b * (w - w * w / 2) + (c - b) * (w / 2 - w * w / 2 + w ** 3 / 6)))
    assert centroid([(a, b, c)], [w]) == pytest.approx(moment / area, rel=1e-13)


def test_centroid_rejects_empty_set_and_bad_input():
    with pytest.raises(EmptyOutputSetError):
        centroid([(1.0, 2.0, 4.0)], [0.0])
    with pytest.raises(ValueError, match="clip_levels"):
        centroid([(1.0, 2.0, 4.0)], [1.5])
    with pytest.raises(ValueError, match="clip_levels"):
        centroid([(1.0, 2.0, 4.0)], [math.nan])
    with pytest.raises(ValueError, match="triangles"):
        centroid([(3.0, 2.0, 4.0)], [0.5])
    with pytest.raises(ValueError, match="same length"):
        centroid([(1.0, 2.0, 4.0)], [0.5, 0.5])


# --------------------------------------------------------------------------- whole unit


def test_zero_error_fires_only_m_m():
    unit = FuzzyUnit(FuzzyParameters())
    lam, gam = unit.evaluate(0.0, 0.0)
    # Only rule (Z, Z) -> M(M) fires, with strength 1: centroids of the full M triangles
    # (1, 2, 4) and (150, 200, 300) are the means of their vertices.
    assert lam == pytest.approx(7.0 / 3.0, rel=1e-14)
    assert gam == pytest.approx(650.0 / 3.0, rel=1e-14)


def _sample_points():
    rng = np.random.default_rng(20240611)
    e = rng.uniform(-0.015, 0.015, 220)
    de = rng.uniform(-0.3, 0.3, 220)
    # plus the grid of peaks, overlaps and saturation edges of both inputs
    special_e = np.array([-0.012, -0.01, -0.0075, -0.005, -0.0025, 0.0, 0.0025, 0.005, 0.01])
    special_de = np.array([-0.25, -0.2, -0.15, -0.1, -0.05, 0.0, 0.05, 0.1, 0.2])
    e = np.concatenate([e, special_e, special_e[::-1]])
    de = np.concatenate([de, special_de, special_de])
    return list(zip(e.tolist(), de.tolist()))


def test_sample_points_cover_all_regions():
    params = FuzzyParameters()
    regions = set()
    for e, de in _sample_points():
        regions.add((min(int((sat(params.SF_e * e) + 1) * 2), 3),
                     min(int((sat(params.SF_de * de) + 1) * 2), 3),
                     abs(params.SF_e * e) > 1, abs(params.SF_de * de) > 1))
    cells = {(i, j) for i, j, _, _ in regions}
    assert len(cells) == 16                      # every 2x2 block of adjacent rules
    assert any(se for _, _, se, _ in regions) and any(sd for _, _, _, sd in regions)
    assert any(se and sd for _, _, se, sd in regions)


def test_fast_path_equals_generic_exact_centroid():
    unit = FuzzyUnit(FuzzyParameters())
    for e, de in _sample_points():
        lam, gam = unit.evaluate(e, de)
        lam_levels, gam_levels = unit.clip_levels(e, de)
        assert lam == pytest.approx(centroid(unit.lambda_triangles, lam_levels), rel=1e-12)
        assert gam == pytest.approx(centroid(unit.Gamma_triangles, gam_levels), rel=1e-12)


def test_fast_defuzzifier_equals_generic_centroid_for_any_levels():
    # The unit's closed-form defuzzifier (private) must be exact for every level vector, not
    # only those two overlapping input partitions produce (which never fire two adjacent
    # output terms both above 1/2).
    unit = FuzzyUnit(FuzzyParameters())
    rng = np.random.default_rng(7)
    for _ in range(300):
        levels = rng.uniform(0.0, 1.0, 5) * (rng.uniform(size=5) < 0.7)
        if not levels.any():
            continue
        levels = levels.tolist()
        for out_set, tris in ((unit._lambda_set, unit.lambda_triangles),
                              (unit._gamma_set, unit.Gamma_triangles)):
            assert unit._defuzzify(out_set, levels) == pytest.approx(
                centroid(tris, levels), rel=1e-12)


def test_clip_levels_follow_rules_min_max():
    unit = FuzzyUnit(FuzzyParameters())
    # x_e = 0.35 -> Z 0.3, PS 0.7 ; x_de = -0.9 -> NB 0.8, NS 0.2
    lam, gam = unit.clip_levels(0.0035, -0.18)
    # rules: (Z,NB)->VB(VS) 0.3, (Z,NS)->B(S) 0.2, (PS,NB)->B(S) 0.7, (PS,NS)->M(M) 0.2
    assert lam == pytest.approx((0.0, 0.0, 0.2, 0.7, 0.3), abs=1e-12)
    assert gam == pytest.approx((0.3, 0.7, 0.2, 0.0, 0.0), abs=1e-12)


def test_evaluate_joints_equals_per_joint_and_is_pure():
    unit = FuzzyUnit(FuzzyParameters())
    e = (0.003, -0.007, 0.012, 0.0001)
    de = (0.1, -0.25, 0.02, 0.0)
    lams, gams = unit.evaluate_joints(e, de)
    assert len(lams) == len(gams) == 4
    for k in range(4):
        assert (lams[k], gams[k]) == unit.evaluate(e[k], de[k])
    assert unit.evaluate_joints(list(e), np.array(de)) == (lams, gams)
    assert unit.evaluate_joints(e, de) == (lams, gams)


def test_outputs_stay_in_range_of_centres():
    unit = FuzzyUnit(FuzzyParameters())
    for e, de in _sample_points():
        lam, gam = unit.evaluate(e, de)
        assert 0.5 < lam < 8.0
        assert 100.0 < gam < 400.0


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_rejected(bad):
    unit = FuzzyUnit(FuzzyParameters())
    with pytest.raises(ValueError, match=r"^e must be finite"):
        unit.evaluate(bad, 0.0)
    with pytest.raises(ValueError, match=r"^de must be finite"):
        unit.evaluate(0.0, bad)
    with pytest.raises(ValueError, match=re.escape("e[2]")):
        unit.evaluate_joints((0.0, 0.0, bad, 0.0), (0.0,) * 4)
    with pytest.raises(ValueError, match=re.escape("de[1]")):
        unit.evaluate_joints((0.0,) * 4, (0.0, bad, 0.0, 0.0))


def test_evaluate_joints_rejects_wrong_length():
    unit = FuzzyUnit(FuzzyParameters())
    with pytest.raises(ValueError, match="e must have 4"):
        unit.evaluate_joints((0.0,) * 3, (0.0,) * 4)
    with pytest.raises(ValueError, match="de must have 4"):
        unit.evaluate_joints((0.0,) * 4, (0.0,) * 5)


@pytest.mark.parametrize("kwargs, name", [
    ({"SF_e": 0.0}, "SF_e"),
    ({"SF_e": -100.0}, "SF_e"),
    ({"SF_de": math.nan}, "SF_de"),
    ({"SF_de": math.inf}, "SF_de"),
    ({"SF_de": "five"}, "SF_de"),
    ({"lambda_centers": (0.5, 1, 2, 4)}, "lambda_centers"),
    ({"lambda_centers": (0.5, 1, 1, 4, 8)}, "lambda_centers"),
    ({"lambda_centers": (0.5, 2, 1, 4, 8)}, "lambda_centers"),
    ({"lambda_centers": (0.5, 1, 2, 4, math.inf)}, "lambda_centers"),
    ({"Gamma_centers": (100, 150, math.nan, 300, 400)}, "Gamma_centers"),
    ({"Gamma_centers": (100, 150, 200, 300, 400, 500)}, "Gamma_centers"),
    ({"Gamma_centers": 7}, "Gamma_centers"),
])
def test_invalid_parameters_raise_value_error_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        FuzzyParameters(**kwargs)


def test_parameters_normalised_and_frozen():
    p = FuzzyParameters(lambda_centers=[0.5, 1, 2, 4, 8])
    assert p.lambda_centers == (0.5, 1.0, 2.0, 4.0, 8.0)
    assert isinstance(p.lambda_centers, tuple)
    with pytest.raises(AttributeError):
        p.SF_e = 3.0  # type: ignore[misc]


def test_output_membership_functions_validates_centres():
    with pytest.raises(ValueError, match="centers"):
        output_membership_functions((1, 2, 3, 4))
    with pytest.raises(ValueError, match="centers"):
        output_membership_functions((1, 3, 2, 4, 5))
