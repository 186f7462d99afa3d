"""Figures 5-12 from synthetic result tables (no simulation, no files outside tmp_path)."""
from __future__ import annotations

import struct

import numpy as np
import pytest
from matplotlib._pylab_helpers import Gcf

from orchestration.figures import DPI, FIGSIZE, write_figures

NAMES = ["fig05_load_and_noise", "fig06_tip_paths", "fig07_angles", "fig08_tracking_errors",
         "fig09_forces", "fig10_torques", "fig11_lambda_gamma", "fig12_lyapunov"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _table(fuzzy: bool, seed: int = 0) -> dict[str, np.ndarray]:
    """All the result columns the figures read, shaped like a 6 s run at 10 ms."""
    rng = np.random.default_rng(seed)
    t = np.round(np.arange(601) * 0.01, 10)
    grip = (t >= 2.0).astype(float)
    mass = np.where(t >= 3.0, 2.0, 1.0)
    approach = np.exp(-10 * t**2)
    psi = np.where(t >= 2.0, -np.pi * np.exp(-10 * (t - 2.0) ** 2), -np.pi)
    load_x, load_y = 0.4 * np.cos(psi), 1.4 + 0.4 * np.sin(psi)
    tip1_ref = np.where(t < 2.0, [-0.275 + 1.035 * approach, 1.4 - 0.8 * approach],
                        [load_x + 0.125, load_y])
    tip2_ref = np.where(t < 2.0, [-0.525 - 0.235 * approach, 1.4 - 0.8 * approach],
                        [load_x - 0.125, load_y])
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


def _png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, f"{path.name} is not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def _check_written(paths, out_dir, prefix=""):
    assert [p.name for p in paths] == [f"{prefix}{n}.png" for n in NAMES]
    expected = (round(FIGSIZE[0] * DPI), round(FIGSIZE[1] * DPI))
    for p in paths:
        assert p.parent == out_dir and p.is_file()
        assert p.stat().st_size > 20_000, f"{p.name} is suspiciously small"
        assert _png_size(p) == expected


def test_both_controllers_write_all_eight_figures(tmp_path):
    figures_before = len(Gcf.get_all_fig_managers())
    out = tmp_path / "figs"  # does not exist yet: write_figures creates it
    paths = write_figures({"fsmc": _table(True), "smc": _table(False, seed=1)}, out,
                          prefix="run-")
    _check_written(paths, out, prefix="run-")
    assert len(Gcf.get_all_fig_managers()) == figures_before  # nothing left in pyplot


def test_one_controller_is_enough(tmp_path):
    paths = write_figures({"fsmc": _table(True)}, tmp_path)
    _check_written(paths, tmp_path)


def test_missing_column_names_the_column_and_the_figure(tmp_path):
    fsmc = _table(True)
    del fsmc["controller.Vdot[2]"]
    with pytest.raises(ValueError, match=r"fig12_lyapunov.*'controller\.Vdot\[2\]'"):
        write_figures({"fsmc": fsmc}, tmp_path)
    assert list(tmp_path.iterdir()) == []  # checked before anything is drawn


def test_missing_column_of_the_comparison_table(tmp_path):
    smc = _table(False)
    del smc["controller.e[3]"]
    with pytest.raises(ValueError, match=r"fig08_tracking_errors.*'smc'.*'controller\.e\[3\]'"):
        write_figures({"fsmc": _table(True), "smc": smc}, tmp_path)


def test_bad_results_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="at least one"):
        write_figures({}, tmp_path)
    with pytest.raises(ValueError, match="unknown controller"):
        write_figures({"pid": _table(True)}, tmp_path)
    short = _table(True)
    short["plant.theta[1]"] = short["plant.theta[1]"][:-1]
    with pytest.raises(ValueError, match=r"'plant\.theta\[1\]'.*shape"):
        write_figures({"fsmc": short}, tmp_path)
