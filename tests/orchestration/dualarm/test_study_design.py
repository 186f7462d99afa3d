"""The study's design and its file: grids, distributions, Monte Carlo draws, run keys, bad input."""
import math

import numpy as np
import pytest

from orchestration.dualarm.settings import parse_setting
from orchestration.dualarm.study.design import Grid, Study, parse_grid
from orchestration.dualarm.study.draws import NOISE_SEED, Distribution
from orchestration.dualarm.study.studyfile import read_study


def test_a_grid_is_a_list_or_a_range_of_evenly_spaced_values():
    assert parse_grid("plant.load_mass_final=0.5,1,2,3,4").values == (0.5, 1, 2, 3, 4)
    grid = parse_grid("plant.mu=0.2:0.6:5")
    assert grid.key == "plant.mu" and grid.values == (0.2, 0.3, 0.4, 0.5, 0.6)   # no 0.30000000000000004
    assert parse_grid("plant.m[1]=1.5").values == (1.5,)


@pytest.mark.parametrize("option, message", [
    ("plant.mu", "expected KEY=V1,V2,... or KEY=START:STOP:COUNT"),
    ("plant.mu=", "expected KEY=V1,V2,..."),
    ("mu=0.2,0.3", "'mu' is no INSTANCE.VARIABLE"),
    ("plant.mu=0.2,abc", "'abc' is not a number"),
    ("plant.mu=0.2,nan", "'nan' is not a finite number"),
    ("plant.mu=0.2:0.6", "a range is START:STOP:COUNT"),
    ("plant.mu=0.2:0.6:0", "the count must be a positive integer"),
    ("plant.mu=0.2:0.6:2.5", "the count must be a positive integer"),
    ("plant.mu=0.2:0.6:1", "give a count of 2 or more"),
    ("plant.mu=0.3,0.3", "a value is given twice"),
])
def test_a_bad_grid_option_says_what_is_wrong(option, message):
    with pytest.raises(ValueError) as e:
        parse_grid(option)
    assert str(e.value).startswith(f"--grid {option}: ") and message in str(e.value)


def test_the_runs_are_the_grid_points_times_the_controllers_each_keyed_by_what_defines_it():
    study = Study(grid=(parse_grid("plant.mu=0.3,0.5"), parse_grid("plant.load_mass_final=1,3")), stop=0.3)
    runs = study.runs()
    assert [(r.controller, r.values) for r in runs[:3]] == [
        ("fsmc", (("plant.mu", 0.3), ("plant.load_mass_final", 1))),
        ("smc", (("plant.mu", 0.3), ("plant.load_mass_final", 1))),
        ("fsmc", (("plant.mu", 0.3), ("plant.load_mass_final", 3)))]
    assert len(runs) == 8 and len({r.run_id for r in runs}) == 8
    # the key is the values, not the place in the study: the same run in another study has the same id
    other = Study(grid=(parse_grid("plant.load_mass_final=3"), parse_grid("plant.mu=0.5,0.3")), stop=0.3)
    same = {(r.controller, frozenset(r.values)): r.run_id for r in other.runs()}
    assert all(same.get((r.controller, frozenset(r.values)), r.run_id) == r.run_id for r in runs)
    # and everything that changes the result changes it
    run = runs[0]
    for changed in (Study(grid=study.grid, stop=0.4), Study(grid=study.grid, stop=0.3, step=2e-3),
                    Study(grid=study.grid, stop=0.3, settings=(parse_setting("plant.noise_std=0"),)),
                    Study(grid=study.grid, stop=0.3, errors_from=0.1)):
        assert changed.runs()[0].run_id != run.run_id
    assert [s.key for s in run.all_settings()] == ["plant.mu", "plant.load_mass_final"]
    assert [s.text for s in run.all_settings()] == ["0.3", "1"]


def test_monte_carlo_draws_are_seeded_per_sample_and_shared_by_the_controllers():
    draws = (Distribution("plant.mu", "normal", 0.35, 0.05), Distribution("plant.m[1]", "uniform", 1.2, 1.8),
             Distribution("controller.m_nom[1]", "lognormal", 1.5, 0.1))
    study = Study(draws=draws, samples=6, seed=7)
    runs = study.runs()
    assert study.factors == ["plant.mu", "plant.m[1]", "controller.m_nom[1]", NOISE_SEED]
    assert runs == Study(draws=draws, samples=6, seed=7).runs()                         # reproducible
    assert [r.values for r in runs[::2]] == [r.values for r in runs[1::2]]                # fsmc and smc paired
    assert runs[:8] == Study(draws=draws, samples=4, seed=7).runs()                       # sample k is sample k
    assert runs != Study(draws=draws, samples=6, seed=8).runs()
    values = np.array([[v for _, v in r.values] for r in runs[::2]])
    assert np.all((values[:, 1] >= 1.2) & (values[:, 1] < 1.8)) and np.all(values[:, 2] > 0)
    assert len(set(values[:, 3])) == 6 and all(isinstance(r.values[3][1], int) for r in runs)
    # a noise seed that is given is not drawn
    fixed = Study(draws=draws, samples=3, settings=(parse_setting("plant.noise_seed=5"),))
    assert NOISE_SEED not in fixed.factors


def test_the_distributions_have_the_moments_they_say():
    rng = np.random.default_rng(3)
    normal = [Distribution("plant.mu", "normal", 0.35, 0.05).draw(rng) for _ in range(4000)]
    assert abs(np.mean(normal) - 0.35) < 0.005 and abs(np.std(normal) - 0.05) < 0.005
    lognormal = [Distribution("plant.mu", "lognormal", 2.0, 0.1).draw(rng) for _ in range(4000)]
    assert abs(np.median(lognormal) - 2.0) < 0.02 and abs(np.std(np.log(lognormal)) - 0.1) < 0.01
    # uniform on [low, high): the whole width, evenly (mean (low + high) / 2, std (high - low) / sqrt(12)), not
    # only inside the bounds
    uniform = np.array([Distribution("plant.mu", "uniform", 0.2, 0.6).draw(rng) for _ in range(4000)])
    assert uniform.min() >= 0.2 and uniform.max() < 0.6
    assert abs(uniform.mean() - 0.4) < 0.01 and abs(uniform.std() - 0.4 / math.sqrt(12)) < 0.005
    assert np.histogram(uniform, bins=4, range=(0.2, 0.6))[0].min() > 900   # each quarter about 1000 of 4000


@pytest.mark.parametrize("make, message", [
    (lambda: Distribution("plant.mu", "gauss", 0.3, 0.1), "unknown distribution 'gauss' (one of normal, uniform"),
    (lambda: Distribution("plant.mu", "normal", 0.3, 0), "normal needs std > 0"),
    (lambda: Distribution("plant.mu", "uniform", 0.5, 0.2), "uniform needs low < high"),
    (lambda: Distribution("plant.mu", "lognormal", -1, 0.1), "lognormal needs median > 0"),
    (lambda: Distribution("plant.mu", "normal", math.inf, 0.1), "mean = inf is not a finite number"),
    (lambda: Study(draws=(Distribution("plant.mu", "normal", 0.3, 0.1),)), "give samples = N too"),
    (lambda: Study(grid=(Grid("plant.mu", (0.3,)),), settings=(parse_setting("plant.mu=0.4"),)),
     "plant.mu is given more than once"),
    (lambda: Study(controllers=("pid",)), "controllers must be some of fsmc, smc"),
    (lambda: Study(stop=2.0, errors_from=2.0), "measured from t = 2 s: that must be at least 0 and before the stop"),
    (lambda: Study(samples=3, settings=(parse_setting("plant.noise_seed=1"),)).runs(), "the same run twice"),
    (lambda: Study(grid=(Grid("plant.noise_seed", (1, 2)),)).with_types({"plant.noise_seed": "Integer"})
     .with_types({"plant.noise_seed": "Boolean"}), "a factor must be a Real or an Integer parameter"),
    (lambda: Study(grid=(Grid("plant.noise_seed", (1.5, 2)),)).with_types({"plant.noise_seed": "Integer"}),
     "is an Integer: [1.5, 2] has a fraction"),
])
def test_a_bad_design_says_what_is_wrong(make, message):
    with pytest.raises(ValueError) as e:
        make()
    assert message in str(e.value)


def test_types_make_real_values_floats_and_integer_values_ints():
    study = Study(grid=(parse_grid("plant.mu=1,2"), parse_grid("plant.noise_seed=1:3:3")))
    typed = study.with_types({"plant.mu": "Real", "plant.noise_seed": "Integer"})
    assert [type(v) for g in typed.grid for v in g.values] == [float, float, int, int, int]


EXAMPLE = """
controller = "smc"
stop = 2.5
errors_from = 1.5
samples = 4
seed = 11

[set]
"plant.noise_std" = 0.5
controller.lambda_smc = 2

[grid]
"plant.load_mass_final" = [0.5, 1, 4]
plant.mu = "0.2:0.6:3"
"plant.m[2]" = {start = 1.0, stop = 2.0, count = 2}

[draw]
"plant.m[1]" = {distribution = "normal", mean = 1.5, std = 0.1}
"""


def test_a_study_file_gives_the_factors_the_draws_and_the_options(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(EXAMPLE)
    study = read_study(path)
    assert [(g.key, g.values) for g in study.grid] == [("plant.load_mass_final", (0.5, 1, 4)),
                                                       ("plant.mu", (0.2, 0.4, 0.6)), ("plant.m[2]", (1.0, 2.0))]
    assert study.draws == (Distribution("plant.m[1]", "normal", 1.5, 0.1),)
    assert (study.samples, study.seed, study.controllers, study.stop, study.step, study.errors_from) == (
        4, 11, ("smc",), 2.5, 1e-3, 1.5)
    assert [(s.key, s.text) for s in study.settings] == [("plant.noise_std", "0.5"), ("controller.lambda_smc", "2")]
    assert len(study.runs()) == 3 * 3 * 2 * 4
    # the command line replaces the controller, stop and step, and adds factors and settings
    more = read_study(path, grid=(parse_grid("plant.b[1]=100,120"),), controllers=("fsmc", "smc"), stop=2.0,
                      settings=(parse_setting("plant.noise_period=0.002"),))
    assert more.factors[3] == "plant.b[1]" and more.controllers == ("fsmc", "smc") and more.stop == 2.0
    assert more.settings[-1].key == "plant.noise_period"


@pytest.mark.parametrize("text, message", [
    ("stop = ", "not valid TOML"),
    ("samples = 3\nsamplez = 4", "unknown key 'samplez'"),
    ("[grid]\n\"plant.mu\" = \"0.2-0.6\"", "[grid] plant.mu: expected a list of numbers"),
    ("[grid]\n\"plant.mu\" = {start = 0.2, stop = 0.6}", "[grid] plant.mu: expected a list of numbers"),
    ("[grid]\n\"plant.mu\" = [0.2, \"x\"]", "[grid] plant.mu: expected a finite number, got 'x'"),
    ("samples = 2\n[draw]\n\"plant.mu\" = {distribution = \"beta\", a = 1, b = 2}", "unknown distribution 'beta'"),
    ("samples = 2\n[draw]\n\"plant.mu\" = {distribution = \"normal\", mean = 0.3}", "normal takes mean and std"),
    ("samples = 2\n[draw]\n\"plant.mu\" = {mean = 0.3, std = 0.1}", "[draw] plant.mu: expected {distribution"),
    ("[draw]\n\"plant.mu\" = {distribution = \"normal\", mean = 0.3, std = 0.1}", "give samples = N too"),
    ("controller = \"pid\"", "controller must be fsmc, smc or both"),
    ("stop = -1", "stop = -1.0 is not a positive finite number"),
    ("errors_from = -1", "errors_from = -1.0 is not a non-negative finite number"),
    ("stop = 2\nerrors_from = 3", "measured from t = 3 s: that must be at least 0 and before the stop at 2 s"),
    ("samples = 2.5", "samples = 2.5 is not an integer"),
    ("grid = 3", "grid must be a table"),
    ("[set]\n\"plant.mu\" = [1, 2]", "[set] plant.mu: expected a number"),
    ("[set]\nmu = 0.3", "[set] mu: expected \"INSTANCE.VARIABLE\" = VALUE"),
])
def test_a_bad_study_file_names_the_file_the_table_and_the_key(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ValueError) as e:
        read_study(path)
    assert str(e.value).startswith(f"study file {path}: ") and message in str(e.value)


def test_a_missing_study_file_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="study file .*nope.toml: No such file"):
        read_study(tmp_path / "nope.toml")
