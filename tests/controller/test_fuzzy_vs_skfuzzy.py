"""The fuzzy unit against an independent Mamdani evaluation with scikit-fuzzy's functions.

Skipped where scikit-fuzzy is missing (it is a test requirement; in CI a missing one fails).
"""
from __future__ import annotations

import numpy as np
import pytest

from controller.fuzzy import FuzzyParameters, FuzzyUnit
from external import import_or_skip
from test_fuzzy import _parse_table_1, _sample_points


@pytest.fixture(scope="module")
def fuzz():
    return import_or_skip("skfuzzy", "the fuzzy unit is compared with scikit-fuzzy")


def _skfuzzy_mamdani(fuzz, e, de, params, n_out=20001):
    """Independent Mamdani evaluation with scikit-fuzzy's membership and defuzz functions.

    skfuzzy.control needs networkx, which is not a dependency, so the inference is spelled
    out with skfuzzy.trimf, min/max and skfuzzy.defuzz(..., "centroid"). defuzz is exact for
    the sampled (piecewise-linear) set; the only error is from kinks between grid points,
    O(h^2): about 2e-7 relative at 20001 points, below the 1e-6 tolerance. defuzz loops in
    Python, so a finer universe would make this test slow.
    """
    x_e = float(np.clip(params.SF_e * e, -1.0, 1.0))
    x_de = float(np.clip(params.SF_de * de, -1.0, 1.0))
    peaks = {"NB": -1.0, "NS": -0.5, "Z": 0.0, "PS": 0.5, "PB": 1.0}
    grade_e = {t: float(fuzz.trimf(np.array([x_e]), [p - 0.5, p, p + 0.5])[0])
               for t, p in peaks.items()}
    grade_de = {t: float(fuzz.trimf(np.array([x_de]), [p - 0.5, p, p + 0.5])[0])
                for t, p in peaks.items()}
    expected = _parse_table_1()
    results = []
    for out, centers in ((0, params.lambda_centers), (1, params.Gamma_centers)):
        c = list(centers)
        feet = [c[0] - (c[1] - c[0])] + c + [c[4] + (c[4] - c[3])]
        y = np.linspace(feet[0], feet[-1], n_out)
        mfs = {t: fuzz.trimf(y, [feet[k], feet[k + 1], feet[k + 2]])
               for k, t in enumerate(("VS", "S", "M", "B", "VB"))}
        aggregate = np.zeros_like(y)
        for (te, tde), cons in expected.items():
            strength = min(grade_e[te], grade_de[tde])          # AND = min
            if strength == 0.0:
                continue
            aggregate = np.fmax(aggregate, np.fmin(strength, mfs[cons[out]]))
        results.append(float(fuzz.defuzz(y, aggregate, "centroid")))
    return tuple(results)


@pytest.mark.slow
def test_unit_matches_skfuzzy_mamdani(fuzz):
    params = FuzzyParameters()
    unit = FuzzyUnit(params)
    points = _sample_points()
    assert len(points) >= 200
    for e, de in points:
        lam, gam = unit.evaluate(e, de)
        ref_lam, ref_gam = _skfuzzy_mamdani(fuzz, e, de, params)
        assert lam == pytest.approx(ref_lam, rel=1e-6), f"lambda at e={e}, de={de}"
        assert gam == pytest.approx(ref_gam, rel=1e-6), f"Gamma at e={e}, de={de}"


@pytest.mark.slow
def test_unit_with_other_parameters_matches_skfuzzy(fuzz):
    params = FuzzyParameters(SF_e=50.0, SF_de=2.0, lambda_centers=(1, 2, 3, 7, 9),
                             Gamma_centers=(10, 11, 30, 31, 60))
    unit = FuzzyUnit(params)
    for e, de in _sample_points()[:30]:
        lam, gam = unit.evaluate(e, de)
        ref_lam, ref_gam = _skfuzzy_mamdani(fuzz, e, de, params)
        assert lam == pytest.approx(ref_lam, rel=1e-6)
        assert gam == pytest.approx(ref_gam, rel=1e-6)
