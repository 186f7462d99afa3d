"""Figures 5-12: the numbers each figure plots (checked against the results they come from),
which results each figure gets, and the rendering (slow), in one process and by worker processes,
from synthetic results: no simulation, no files outside tmp_path."""
from __future__ import annotations

import math
import struct
import subprocess
import sys

import numpy as np
import pytest
from matplotlib._pylab_helpers import Gcf

from orchestration.dualarm.figures import DPI, FIGSIZE, NAMES, FigureWriter, data, write_figures
from orchestration.dualarm.figures.data import FigureParameters
from orchestration.dualarm.figures.writer import ONE_CONTROLLER, figure_inputs
from plant.parameters import PlantParameters

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _columns(fuzzy: bool, seed: int = 0) -> dict[str, np.ndarray]:
    """All the result columns the figures read, shaped like a 6 s run at 10 ms."""
    rng = np.random.default_rng(seed)
    t = np.round(np.arange(601) * 0.01, 10)
    grip = t >= 2.0
    mass = np.where(t >= 3.0, 2.0, 1.0)
    approach = np.exp(-10 * t**2)
    psi = np.where(t >= 2.0, -np.pi * np.exp(-10 * (t - 2.0) ** 2), -np.pi)
    load_x, load_y = 0.4 * np.cos(psi), 1.4 + 0.4 * np.sin(psi)
    tip1_ref = np.where(t < 2.0, [-0.275 + 1.035 * approach, 1.4 - 0.8 * approach], [load_x + 0.125, load_y])
    tip2_ref = np.where(t < 2.0, [-0.525 - 0.235 * approach, 1.4 - 0.8 * approach], [load_x - 0.125, load_y])
    burst = np.exp(-((t % 2.0) / 0.1)) * (t < 4.0)  # a transient after each phase start
    scale = 0.6 if fuzzy else 1.0
    tab: dict[str, np.ndarray] = {"time": t}
    theta0 = (0.0, 5 * np.pi / 6, np.pi, -5 * np.pi / 6)
    for i in range(1, 5):
        ref = theta0[i - 1] + 0.5 * np.sin(0.5 * t + i)
        e = scale * 3e-3 * burst * np.sin(20 * t + i)
        tab[f"plant.theta[{i}]"] = ref - e
        tab[f"plant.omega[{i}]"] = 0.25 * np.cos(0.5 * t + i)
        tab[f"trajectory.theta_ref[{i}]"] = ref
        tab[f"trajectory.omega_ref[{i}]"] = 0.25 * np.cos(0.5 * t + i)
        tab[f"plant.Td[{i}]"] = rng.normal(0.0, 1.0, t.size)
        tab[f"controller.e[{i}]"] = e
        tab[f"controller.sigma[{i}]"] = 40 * e
        tab[f"controller.u[{i}]"] = 100 * np.sin(t + i) + rng.normal(0, 1, t.size)
        tab[f"controller.u_eq[{i}]"] = 100 * np.sin(t + i)
        tab[f"controller.lambda[{i}]"] = (2.5 + burst) if fuzzy else np.ones_like(t)
        tab[f"controller.Gamma[{i}]"] = (215 + 50 * burst) if fuzzy else np.full_like(t, 200.0)
    f_normal = grip * (mass * 9.81 / 0.35 / 2 + 20 * burst)
    f_side = grip * 10 * burst * np.sin(5 * t)
    tab["plant.F[1]"], tab["plant.F[2]"] = f_normal, f_side
    tab["plant.F[3]"], tab["plant.F[4]"] = f_normal * 1.01, f_side
    tab["plant.load_mass"] = mass
    tab["plant.tip1_x"], tab["plant.tip1_y"] = tip1_ref[0] + 1e-3 * burst, tip1_ref[1]
    tab["plant.tip2_x"], tab["plant.tip2_y"] = tip2_ref[0] - 1e-3 * burst, tip2_ref[1]
    tab["plant.load_x"], tab["plant.load_y"] = load_x, load_y
    tab["plant.grasp_error"] = np.zeros_like(t)
    for j in (1, 2):
        v = 1e-2 * scale * burst**2 + 1e-7 * rng.random(t.size)
        tab[f"controller.V[{j}]"] = v
        tab[f"controller.Vdot[{j}]"] = np.gradient(v, t)
    tab["trajectory.load_x_ref"], tab["trajectory.load_y_ref"] = load_x, load_y
    tab["trajectory.tip1_x_ref"], tab["trajectory.tip1_y_ref"] = tip1_ref
    tab["trajectory.tip2_x_ref"], tab["trajectory.tip2_y_ref"] = tip2_ref
    tab["trajectory.grip"] = grip
    return tab


def _result(columns: dict[str, np.ndarray]) -> np.ndarray:
    """The columns as a result (a structured array, as the recorder and the reference give)."""
    out = np.empty(len(columns["time"]), dtype=[(n, v.dtype) for n, v in columns.items()])
    for name, values in columns.items():
        out[name] = values
    return out


def _result_of(fuzzy: bool, seed: int = 0, drop: str | None = None) -> np.ndarray:
    columns = _columns(fuzzy, seed)
    if drop is not None:
        del columns[drop]
    return _result(columns)


FSMC, SMC = _result_of(True), _result_of(False, seed=1)


# --------------------------------------------------------------------------- the numbers
def test_events_are_the_grip_and_the_load_change():
    assert data.events(FSMC) == [(2.0, "grip"), (3.0, "load change")]
    assert data.grip_time(FSMC) == 2.0 and data.mass_change_time(FSMC) == 3.0


def test_fig05_the_noise_and_its_zoom():
    d = data.load_and_noise(FSMC)
    td = np.vstack([FSMC[f"plant.Td[{i}]"] for i in range(1, 5)])
    np.testing.assert_array_equal(d.Td, td)
    assert d.std == pytest.approx(float(np.std(td)))
    assert d.limits == (-1.1 * np.abs(td).max(), 1.1 * np.abs(td).max())
    assert d.zoom == (3.0, 3.05)   # 50 ms in the middle of the run


def test_fig06_the_transport_arc_and_the_load_come_from_the_results():
    d = data.tip_paths(FSMC, FigureParameters(d2=1.0))
    assert d.bases == ((0.5, 0.0), (-0.5, 0.0))
    xc, yc, r = d.arc
    assert (xc, yc, r) == pytest.approx((0.0, 1.4, 0.4), abs=1e-9)
    (t0, x0, y0, d1), (t1, x1, y1, _) = d.loads
    assert (t0, t1, d1) == (2.0, 6.0, pytest.approx(0.25))
    assert (x0, y0) == pytest.approx((-0.4, 1.4)) and (x1, y1) == pytest.approx((0.4, 1.4), abs=1e-6)
    assert d.grip_index == 200


def test_fig08_the_maxima_quoted_are_the_largest_errors_in_degrees():
    d = data.tracking_errors({"fsmc": FSMC, "smc": SMC})
    for controller, result in (("fsmc", FSMC), ("smc", SMC)):
        expected = [math.degrees(np.abs(result[f"controller.e[{i}]"]).max()) for i in range(1, 5)]
        np.testing.assert_allclose(d.max_deg[controller], expected, rtol=1e-15)
    assert d.limit == max(1.2 * data.ERROR_BOUND_DEG, 1.1 * max(d.max_deg["smc"].max(), d.max_deg["fsmc"].max()))


def test_fig09_the_residual_line_uses_the_runs_mu_and_g():
    d = data.forces(FSMC, FigureParameters.from_plant(PlantParameters(mu=0.5, g=9.81)))
    held = FSMC["trajectory.grip"]
    assert np.isnan(d.residual[~held]).all()
    np.testing.assert_allclose(d.residual[held], FSMC["plant.load_mass"][held] * 9.81 / 0.5)
    assert d.residual[-1] == pytest.approx(39.24)            # 2 kg: not the default mu's 56.06 N
    np.testing.assert_array_equal(d.normal_sum, FSMC["plant.F[1]"] + FSMC["plant.F[3]"])
    assert d.side_forces_equal and (d.mu, d.g) == (0.5, 9.81)


def test_fig10_the_chattering_measure_is_the_rms_of_u_minus_u_eq():
    d = data.torques(FSMC)
    for i in range(1, 5):
        gap = FSMC[f"controller.u[{i}]"] - FSMC[f"controller.u_eq[{i}]"]
        assert d.rms[i - 1] == pytest.approx(float(np.sqrt(np.mean(gap**2))))


def test_fig11_the_smcs_fixed_gains_are_shown_only_when_constant():
    d = data.gains(FSMC, SMC)
    assert (d.fixed_lambda, d.fixed_gamma) == (1.0, 200.0)
    assert data.gains(FSMC, FSMC).fixed_lambda is None and data.gains(FSMC).fixed_gamma is None


def test_fig12_zooms_after_each_phase_start_and_spans_six_decades():
    d = data.lyapunov(FSMC)
    assert d.starts == ((0.0, "approach"), (2.0, "transport")) and d.zoom == 0.05
    top = float(d.V.max())
    assert d.log_limits == (max(float(d.V[d.V > 0].min()), 1e-6 * top), 3 * top)


def test_missing_column_names_the_column_the_controller_and_the_figure(tmp_path):
    with pytest.raises(ValueError, match=r"fig12_lyapunov.*'fsmc'.*'controller\.Vdot\[2\]'"):
        write_figures({"fsmc": _result_of(True, drop="controller.Vdot[2]")}, tmp_path)
    assert list(tmp_path.iterdir()) == []  # checked before anything is drawn
    with pytest.raises(ValueError, match=r"fig08_tracking_errors.*'smc'.*'controller\.e\[3\]'"):
        write_figures({"fsmc": FSMC, "smc": _result_of(False, drop="controller.e[3]")}, tmp_path)


def test_bad_results_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="at least one"):
        write_figures({}, tmp_path)
    with pytest.raises(ValueError, match="unknown controller"):
        write_figures({"pid": FSMC}, tmp_path)
    with pytest.raises(ValueError, match="at least 2 are needed"):
        write_figures({"fsmc": FSMC[:1]}, tmp_path)


# --------------------------------------------------------------------------- which results a figure gets
def test_each_figure_gets_the_results_it_shows():
    inputs = figure_inputs({"smc": SMC, "fsmc": FSMC})
    assert list(inputs) == list(NAMES)
    for name in ONE_CONTROLLER:
        assert list(inputs[name]) == ["fsmc"] and inputs[name]["fsmc"] is FSMC
    assert list(inputs["fig08_tracking_errors"]) == ["fsmc", "smc"]   # both overlaid, MIMO-FSMC's events
    assert list(inputs["fig11_lambda_gamma"]) == ["fsmc", "smc"]      # the SMC's fixed gains
    only_smc = figure_inputs({"smc": SMC})
    assert all(list(shown) == ["smc"] for shown in only_smc.values())
    no_gains = {"fsmc": FSMC, "smc": _result_of(False, drop="controller.Gamma[2]")}
    assert list(figure_inputs(no_gains, ["fig11_lambda_gamma"])["fig11_lambda_gamma"]) == ["fsmc"]  # no fixed lines


def test_start_hands_out_only_what_the_mimo_fsmc_result_settles_and_draws_nothing_itself(tmp_path):
    with FigureWriter(tmp_path, workers=0) as writer:
        writer.start({"smc": SMC})                  # an SMC-only run: its figures wait for finish()
        writer.start({"fsmc": FSMC})
        assert list(tmp_path.iterdir()) == []
        with pytest.raises(ValueError, match=r"fig08_tracking_errors.*'smc'.*'controller\.e\[1\]'"):
            writer.finish({"fsmc": FSMC, "smc": _result_of(False, drop="controller.e[1]")})
        assert list(tmp_path.iterdir()) == []       # checked before this process draws anything


def test_the_figures_load_without_matplotlib():
    """Only drawing imports matplotlib: not `dualarm` before its runs, nor a worker before its warm-up."""
    code = ("import sys, orchestration.dualarm.cli, orchestration.dualarm.figures.writer; "
            "print(sorted(m for m in ('matplotlib', 'orchestration.dualarm.figures.render') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


# --------------------------------------------------------------------------- the files
def _png_size(path) -> tuple[int, int]:
    raw = path.read_bytes()
    assert raw[:8] == PNG_MAGIC, f"{path.name} is not a PNG"
    assert raw[12:16] == b"IHDR"
    return struct.unpack(">II", raw[16:24])


def _check_written(paths, out_dir, prefix=""):
    assert [p.name for p in paths] == [f"{prefix}{n}.png" for n in NAMES]
    expected = (round(FIGSIZE[0] * DPI), round(FIGSIZE[1] * DPI))
    for p in paths:
        assert p.parent == out_dir and _png_size(p) == expected


@pytest.mark.slow
def test_both_controllers_write_all_eight_figures(tmp_path):
    figures_before = len(Gcf.get_all_fig_managers())
    out = tmp_path / "figs"  # does not exist yet: write_figures creates it
    paths = write_figures({"fsmc": FSMC, "smc": SMC}, out, prefix="run-")
    _check_written(paths, out, prefix="run-")
    assert len(Gcf.get_all_fig_managers()) == figures_before  # nothing left in pyplot


@pytest.mark.slow
def test_one_controller_is_enough(tmp_path):
    _check_written(write_figures({"smc": SMC}, tmp_path), tmp_path)


@pytest.mark.slow
def test_worker_processes_write_the_same_files_as_one_process(tmp_path):
    """The figures of one controller handed out early, the rest at the end, this process taking
    what no worker has: byte for byte the files of write_figures."""
    alone = write_figures({"fsmc": FSMC, "smc": SMC}, tmp_path / "alone")
    with FigureWriter(tmp_path / "workers", workers=1) as writer:
        writer.start({"fsmc": FSMC})
        paths = write_figures({"fsmc": FSMC, "smc": SMC}, writer)   # as dualarm simulate does
    _check_written(paths, tmp_path / "workers")
    for one, other in zip(alone, paths):
        assert one.read_bytes() == other.read_bytes(), one.name


# --------------------------------------------------------------------------- what is plotted
@pytest.mark.parametrize("name, axis, line, x, y", [
    ("fig07_angles", 0, 0, "time", "plant.theta[1]"),
    ("fig07_angles", 3, 1, "time", "trajectory.theta_ref[4]"),
    ("fig05_load_and_noise", None, None, "time", "plant.Td[2]"),
])
def test_a_figure_plots_the_numbers_of_the_csv_file(name, axis, line, x, y, tmp_path, monkeypatch):
    """A result written as CSV and read back, drawn: the line's points are the file's column, and
    the PNG is written (the drawn figure kept before render clears it)."""
    from orchestration.dualarm.figures import render as render_module
    from orchestration.master import read_csv, write_csv

    path = write_csv(tmp_path / "fsmc.csv", FSMC)
    table = read_csv(path)
    drawn = []

    class Kept(render_module.Figure):
        def clear(self, keep_observers=False):
            drawn.append([[(ln.get_xdata(), ln.get_ydata()) for ln in ax.get_lines()] for ax in self.axes])
            super().clear(keep_observers)

    monkeypatch.setattr(render_module, "Figure", Kept)
    png = render_module.render(name, {"fsmc": table}, tmp_path / f"{name}.png", FigureParameters.from_plant(PlantParameters()))
    assert _png_size(png) == (round(FIGSIZE[0] * DPI), round(FIGSIZE[1] * DPI))
    axes = drawn[-1]   # (Figure() clears itself when made, too)
    lines = [axes[axis][line]] if axis is not None else [ln for ax in axes for ln in ax]
    expected_x, expected_y = np.asarray(table[x], dtype=float), np.asarray(table[y], dtype=float)
    assert any(len(lx) == len(expected_x) and np.array_equal(np.asarray(lx, float), expected_x)
               and np.array_equal(np.asarray(ly, float), expected_y) for lx, ly in lines), f"{y} is not plotted"
