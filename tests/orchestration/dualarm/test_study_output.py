"""The study's outputs without a cluster: the table files and --resume, the figures' numbers and
drawings, the summary, the progress display."""
import io
import logging

import numpy as np
import pytest

from orchestration.dualarm.study import figures, rows, table
from orchestration.dualarm.study.design import Study, parse_grid
from orchestration.dualarm.study.draws import Distribution
from orchestration.dualarm.study.execute import metrics
from orchestration.dualarm.study.progress import StudyProgress, duration
from orchestration.dualarm.study.report import format_report, short
from plant.parameters import PlantParameters

GRID = Study(grid=(parse_grid("plant.mu=0.3,0.5"), parse_grid("plant.load_mass_final=1,2,4")), stop=6.0)
TYPES = {"plant.mu": "Real", "plant.load_mass_final": "Real"}


def _metrics(worst):
    return {**{f"max_e{i}_deg": worst / i for i in rows.JOINTS}, **{f"rms_e{i}_deg": worst / 10 for i in rows.JOINTS},
            **{f"max_u{i}_Nm": 10.0 * i for i in rows.JOINTS}, "F1_plus_F2_N": 50.0, "m_g_over_mu_N": 49.0,
            "end_time": 6.0}


def _rows(study=GRID, fail=()):
    """A row per run: max |e| = 2 mu + mass / 10 (+ 0.1 for SMC); the runs at ``fail`` (mu, mass) failed."""
    out = []
    for run in study.runs():
        values = dict(run.values)
        point = (values.get("plant.mu"), values.get("plant.load_mass_final"))
        worst = (2 * values.get("plant.mu", 0.3) + values.get("plant.load_mass_final", 1) / 10
                 + 0.1 * (run.controller == "smc") + values.get("plant.m[1]", 0))
        if point in fail:
            out.append(rows.row(run, "failed", "CosimulationError: discard\nat t = 3 s", {"end_time": 3.0}, 1.0, "w"))
        else:
            out.append(rows.row(run, "ok", "", _metrics(worst), 2.5, "tcp://127.0.0.1:1"))
    return out


def test_the_metrics_are_those_of_the_summary_over_the_window_the_study_measures():
    t = np.arange(0, 1.001, 0.1)
    columns = {"time": t, **{f"controller.e[{i}]": np.where(t < 0.5, -0.02 * i, 0.01 * i) for i in rows.JOINTS},
               **{f"controller.u[{i}]": np.where(t < 0.5, -100.0, 10.0 * i) for i in rows.JOINTS},
               "plant.F[1]": np.full(t.size, 20.0), "plant.F[3]": np.full(t.size, 30.0),
               "plant.load_mass": np.full(t.size, 2.0), "trajectory.grip": t >= 0.8}
    result = np.rec.fromarrays(list(columns.values()), names=list(columns))
    plant = PlantParameters(mu=0.4)
    whole, late = metrics(result, plant), metrics(result, plant, errors_from=0.5)
    assert whole["max_e2_deg"] == pytest.approx(np.degrees(0.04)) and whole["max_u3_Nm"] == 100.0
    assert late["max_e2_deg"] == pytest.approx(np.degrees(0.02)) and late["max_u3_Nm"] == 30.0
    assert late["rms_e1_deg"] == pytest.approx(np.degrees(0.01))
    assert whole["F1_plus_F2_N"] == late["F1_plus_F2_N"] == 50.0
    assert late["m_g_over_mu_N"] == pytest.approx(2.0 * plant.g / 0.4) and late["end_time"] == 1.0
    assert metrics(result, plant, errors_from=2.0) == {"end_time": 1.0}   # it ended before the window
    assert metrics(result[:0], plant) == {} and metrics(result, None) == {}


def test_the_table_files_hold_every_row_and_the_study_and_read_back_exactly(tmp_path):
    data = _rows(fail=[(0.5, 4)])
    parquet, csv = table.write_table(tmp_path, data, TYPES, {"study": GRID.as_dict(), "fmus_sha256": "ab" * 32})
    assert (parquet.name, csv.name) == ("runs.parquet", "runs.csv")
    back, meta = table.read_table(tmp_path)
    assert back == data and meta["factor_types"] == TYPES and meta["study"]["stop"] == 6.0
    assert table.read_csv_table(tmp_path, TYPES).to_pylist() == data   # the message's newline too
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs.csv", "runs.parquet"]   # no temporary file left
    assert list(back[0]) == rows.columns(TYPES)


def test_a_study_folder_is_never_overwritten_and_resumed_only_by_the_same_study(tmp_path):
    meta = {"study": GRID.as_dict(), "fmus_sha256": "ab" * 32}
    assert table.read_table(tmp_path) is None
    first = table.StudyTable(tmp_path, resume=False)
    first.expect(TYPES, meta)
    for r in _rows()[:5]:
        first.add(r)
    first.write()
    with pytest.raises(ValueError, match="holds a study already .*give --resume to continue it"):
        table.StudyTable(tmp_path, resume=False)
    again = table.StudyTable(tmp_path, resume=True)
    with pytest.raises(ValueError, match="varies plant.mu, plant.load_mass_final, this one plant.mu"):
        again.expect({"plant.mu": "Real"}, meta)
    with pytest.raises(ValueError, match="ran other FMUs"):
        again.expect(TYPES, {**meta, "fmus_sha256": "cd" * 32})
    again.expect(TYPES, meta)
    order = [r.run_id for r in GRID.runs()]
    assert again.done == set(order[:5])
    again.add(_rows()[7])
    assert [r["run_id"] for r in again.rows(order)] == order[:5] + [order[7]]
    assert [r["run_id"] for r in again.rows(order[::-1])] == [order[7]] + order[:5][::-1]


def test_a_heat_map_cell_is_the_worst_of_its_runs_and_blank_where_one_was_not_ok():
    study = Study(grid=GRID.grid, draws=(Distribution("plant.m[1]", "uniform", 0.0, 0.01),), samples=3, stop=6.0)
    data = _rows(study, fail=[(0.5, 4)])
    worst, bad, most = figures.cells(data, "smc", (study.grid[0], study.grid[1]))
    assert most == 3 and bad.tolist() == [[0, 0, 0], [0, 0, 3]]
    for (i, mu), (j, mass) in [(a, b) for a in enumerate((0.3, 0.5)) for b in enumerate((1, 2, 4))]:
        if (mu, mass) == (0.5, 4):
            assert np.isnan(worst[i, j])
        else:
            draws = [dict(r.values)["plant.m[1]"] for r in study.runs()
                     if r.controller == "smc" and dict(r.values)["plant.mu"] == mu
                     and dict(r.values)["plant.load_mass_final"] == mass]
            assert worst[i, j] == pytest.approx(2 * mu + mass / 10 + 0.1 + max(draws))


@pytest.mark.slow
def test_one_grid_factor_gets_a_line_figure_and_no_heat_map(tmp_path):
    """(Two grid factors get the heat map, a Monte Carlo study the distributions: the cluster tests.)"""
    one = Study(grid=(parse_grid("plant.mu=0.3,0.5"),), stop=6.0)
    written = figures.write_study_figures(_rows(one, fail=[(0.5, None)]), one, tmp_path)
    assert [p.name for p in written] == [figures.LINE] and written[0].stat().st_size > 10_000
    assert figures.write_study_figures(_rows(Study(stop=6.0)), Study(stop=6.0), tmp_path / "none") == []


def test_the_summary_says_what_ran_the_best_and_worst_points_and_what_failed():
    data = _rows(fail=[(0.5, 4)])
    text = format_report(data, GRID, ran=10, elapsed=30.0, workers=2, resumed=2)
    assert "12 runs: 10 ok, 2 failed, 0 ended early" in text
    assert "ran 10 in 30.0 s on 2 workers: 20.0 runs/min; 2 were done already" in text
    assert "MIMO-FSMC  best   max |e|   0.7000 deg (joint 1)  at plant.mu=0.3, plant.load_mass_final=1" in text
    assert "           worst  max |e|   1.2000 deg (joint 1)  at plant.mu=0.5, plant.load_mass_final=2" in text
    assert "SMC        best   max |e|   0.8000 deg (joint 1)" in text
    assert "smc at plant.mu=0.5, plant.load_mass_final=4: failed: CosimulationError: discard\n" in text
    assert "nothing to run: the 12 runs were done already" in format_report(data, GRID, ran=0, elapsed=0.0,
                                                                            workers=0, resumed=12)


def test_a_message_in_the_summary_is_its_first_line_and_the_error_the_fmu_logged():
    message = ("CosimulationError: instance 'plant': fmi2DoStep failed at t=3.0 with status 2 (discard)\n"
               "FMU log messages:\n  [discard] logStatusDiscard: DualArmPlant 'plant': doStep(...) failed at t=3.0: "
               "ForceSolveError: implicit interaction-force solve did not converge in 30 Newton iterations (load mass "
               "3.0 kg, ...)\nTraceback (most recent call last):\n ...")
    assert short(message) == ("CosimulationError: instance 'plant': fmi2DoStep failed at t=3.0 with status 2 (discard) "
                              "(ForceSolveError: implicit interaction-force solve did not converge in 30 Newton "
                              "iterations)")
    assert short("ValueError: k[1] = 1.5 m lies beyond the end of link 1") == \
        "ValueError: k[1] = 1.5 m lies beyond the end of link 1"
    assert len(short("x" * 500)) == 200


class _Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_the_progress_bar_counts_done_and_failed_runs_and_the_time_left():
    clock, stream = _Clock(), io.StringIO()
    progress = StudyProgress(10, stream=stream, bar=True, clock=clock)
    for ok in (True, False, True):
        progress.finished(ok)
    clock.now += 30.0
    progress.tick()
    assert stream.getvalue() == "\r[#########.....................] 3/10 runs, 1 failed, 6.0 runs/min, " \
                                "about 1 min 10 s left\x1b[K"
    progress.close()
    assert stream.getvalue().endswith("\n")


def test_without_a_terminal_the_progress_is_a_log_line_every_few_seconds(caplog):
    clock = _Clock()
    progress = StudyProgress(4, stream=io.StringIO(), clock=clock)
    assert not progress.bar and progress.interval == 5.0
    with caplog.at_level(logging.INFO, logger="dualarm.study"):
        progress.finished(True)
        clock.now += 1.0
        progress.tick()                 # not due yet
        clock.now += 5.0
        progress.tick()
    assert [r.getMessage() for r in caplog.records] == ["1/4 runs, 0 failed, 10.0 runs/min, about 18.0 s left"]


def test_durations_read_as_a_person_would():
    assert [duration(s) for s in (12.34, 200, 7260)] == ["12.3 s", "3 min 20 s", "2 h 01 min"]
