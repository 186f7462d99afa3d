"""The paper's result figures (Figs. 5-12) drawn from result tables.

A result table is ``{column name: array}`` as :func:`orchestration.results.read_csv`
returns it (``time`` first, then ``instance.variable`` columns, interfaces.md).
:func:`write_figures` takes one table per controller (``"fsmc"``, ``"smc"``) and
writes one PNG per figure of the paper's section 4. Figures that show a single
controller use the MIMO-FSMC table if there is one, else the SMC table; Fig. 8
overlays both when both are given.

Everything is drawn on :class:`matplotlib.figure.Figure` objects with the Agg
canvas, never through ``pyplot``: no global figure registry, no backend switch
for the caller, and a figure is freed as soon as its last reference goes.

The figures themselves are not in the paper's text; what each one shows here is
taken from the paper's description of it (section 4), see the ``_fig*`` functions.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator

Table = Mapping[str, np.ndarray]

CONTROLLERS = ("fsmc", "smc")
LABELS = {"fsmc": "MIMO-FSMC", "smc": "SMC"}
COLORS = {"fsmc": "tab:blue", "smc": "tab:orange"}
JOINT_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
ARM_COLORS = ("tab:blue", "tab:red")

FIGSIZE = (10.0, 6.0)  # inches
DPI = 120
ERROR_BOUND_DEG = 0.5  # the paper's claim on every joint's tracking error (section 4)
ZOOM_S = 0.05  # [s] Fig. 12's zoom after each phase start


@dataclasses.dataclass(frozen=True)
class FigureParameters:
    """Physical constants the figures need but the result files do not carry.

    Defaults are the paper's appendix values (model.md section 1).
    """

    d2: float = 1.2  # [m] distance between the arm bases (bases at +-d2/2, 0)
    mu: float = 0.35  # dry-friction coefficient, for the residual-force line m g / mu
    g: float = 9.81  # [m/s2]
    load_depth: float = 0.12  # [m] drawn extent of the load along y (the paper gives only d1)


def _i(name: str, n: int) -> list[str]:
    return [f"{name}[{i}]" for i in range(1, n + 1)]


# Columns each figure reads, per table it draws from.
_TRAJ_TIPS = ["trajectory.tip1_x_ref", "trajectory.tip1_y_ref",
              "trajectory.tip2_x_ref", "trajectory.tip2_y_ref"]
REQUIRED: dict[str, list[str]] = {
    "fig05_load_and_noise": ["time", "plant.load_mass", *_i("plant.Td", 4)],
    "fig06_tip_paths": ["time", "plant.tip1_x", "plant.tip1_y", "plant.tip2_x", "plant.tip2_y",
                        *_TRAJ_TIPS, "trajectory.load_x_ref", "trajectory.load_y_ref",
                        "trajectory.grip"],
    "fig07_angles": ["time", *_i("plant.theta", 4), *_i("trajectory.theta_ref", 4),
                     "trajectory.grip"],
    "fig08_tracking_errors": ["time", *_i("controller.e", 4), "trajectory.grip",
                              "plant.load_mass"],
    "fig09_forces": ["time", *_i("plant.F", 4), "plant.load_mass", "trajectory.grip"],
    "fig10_torques": ["time", *_i("controller.u", 4), *_i("controller.u_eq", 4),
                      "trajectory.grip"],
    "fig11_lambda_gamma": ["time", *_i("controller.lambda", 4), *_i("controller.Gamma", 4),
                           "trajectory.grip"],
    "fig12_lyapunov": ["time", *_i("controller.V", 2), *_i("controller.Vdot", 2),
                       "trajectory.grip"],
}
PAPER_FIGURE = {name: f"Fig. {int(name[3:5])}" for name in REQUIRED}


# --------------------------------------------------------------------------------------
# Public entry point
# --------------------------------------------------------------------------------------
def write_figures(results: Mapping[str, Table], out_dir: str | Path, prefix: str = "", *,
                  params: FigureParameters = FigureParameters()) -> list[Path]:
    """Write the paper's Figs. 5-12 as PNG files.

    Parameters
    ----------
    results
        ``{"fsmc": table, "smc": table}``; either or both may be present. A table
        maps column names (``time``, ``plant.theta[1]``, ...) to equal-length arrays.
    out_dir
        Folder for the PNG files (created if missing).
    prefix
        Put in front of every file name, e.g. ``"cosim-"``.
    params
        Constants not carried by the result files (paper defaults).

    Returns
    -------
    list of Path
        The written files, in figure order (``fig05_load_and_noise.png`` ...
        ``fig12_lyapunov.png``).

    Raises
    ------
    ValueError
        No table, an unknown controller name, a missing column (the message names
        the column, the table and the figure), or columns of unequal length. All
        tables are checked before any file is written.
    """
    tables = _check_results(results)
    main = "fsmc" if "fsmc" in tables else "smc"
    figure_tables: dict[str, dict[str, Table]] = {name: {main: tables[main]} for name in REQUIRED}
    figure_tables["fig08_tracking_errors"] = dict(tables)  # both controllers overlaid
    smc = tables.get("smc")
    if main == "fsmc" and smc is not None and all(c in smc for c in REQUIRED["fig11_lambda_gamma"]):
        figure_tables["fig11_lambda_gamma"]["smc"] = smc  # optional: its fixed lambda, Gamma
    for name, used in figure_tables.items():
        for controller, table in used.items():
            _check_columns(table, REQUIRED[name], name, controller)

    drawers: dict[str, Callable[[Figure, dict[str, Table], FigureParameters], None]] = {
        "fig05_load_and_noise": _fig05_load_and_noise,
        "fig06_tip_paths": _fig06_tip_paths,
        "fig07_angles": _fig07_angles,
        "fig08_tracking_errors": _fig08_tracking_errors,
        "fig09_forces": _fig09_forces,
        "fig10_torques": _fig10_torques,
        "fig11_lambda_gamma": _fig11_lambda_gamma,
        "fig12_lyapunov": _fig12_lyapunov,
    }
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, draw in drawers.items():
        fig = Figure(figsize=FIGSIZE, dpi=DPI, layout="constrained")
        FigureCanvasAgg(fig)
        draw(fig, figure_tables[name], params)
        path = out_dir / f"{prefix}{name}.png"
        fig.savefig(path, dpi=DPI)
        fig.clear()  # the figure is not registered anywhere; drop its artists now
        written.append(path)
    return written


# --------------------------------------------------------------------------------------
# Checks
# --------------------------------------------------------------------------------------
def _check_results(results: Mapping[str, Table]) -> dict[str, Table]:
    if not results:
        raise ValueError("write_figures needs at least one result table ('fsmc' or 'smc')")
    unknown = [k for k in results if k not in CONTROLLERS]
    if unknown:
        raise ValueError(f"unknown controller name(s) {unknown}; expected {list(CONTROLLERS)}")
    return {k: results[k] for k in CONTROLLERS if k in results}


def _check_columns(table: Table, columns: Sequence[str], figure: str, controller: str) -> None:
    for column in columns:
        if column not in table:
            raise ValueError(f"{figure} ({PAPER_FIGURE[figure]}): the {controller!r} result table "
                             f"has no column {column!r}")
    n = len(table["time"])
    if n < 2:
        raise ValueError(f"{figure} ({PAPER_FIGURE[figure]}): the {controller!r} result table "
                         f"has {n} row(s); at least 2 are needed")
    for column in columns:
        if np.shape(table[column]) != (n,):
            raise ValueError(f"{figure} ({PAPER_FIGURE[figure]}): column {column!r} of the "
                             f"{controller!r} table has shape {np.shape(table[column])}, "
                             f"expected ({n},) like 'time'")


# --------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------
def _col(table: Table, name: str) -> np.ndarray:
    return np.asarray(table[name], dtype=float)


def _only(tables: dict[str, Table]) -> tuple[str, Table]:
    (controller, table), = tables.items()
    return controller, table


def _grip_time(table: Table) -> float | None:
    """First time the load is held, or None if it never is."""
    held = np.flatnonzero(_col(table, "trajectory.grip") > 0.5)
    return float(_col(table, "time")[held[0]]) if held.size else None


def _mass_change_time(table: Table) -> float | None:
    """First time the load mass differs from its initial value, or None."""
    m = _col(table, "plant.load_mass")
    changed = np.flatnonzero(np.abs(m - m[0]) > 1e-12 * max(1.0, abs(m[0])))
    return float(_col(table, "time")[changed[0]]) if changed.size else None


def _events(table: Table) -> list[tuple[float, str]]:
    events = []
    t_grip = _grip_time(table)
    if t_grip is not None and t_grip > _col(table, "time")[0]:
        events.append((t_grip, "grip"))
    if "plant.load_mass" in table:
        t_mass = _mass_change_time(table)
        if t_mass is not None:
            events.append((t_mass, "load change"))
    return events


def _mark_events(ax, events: list[tuple[float, str]], label: bool = False) -> None:
    """Vertical dotted lines at the phase start (grip) and the load change."""
    styles = {"grip": ("0.35", ":"), "load change": ("0.35", "-.")}
    for t, what in events:
        color, ls = styles[what]
        ax.axvline(t, color=color, ls=ls, lw=1.0, zorder=0,
                   label=f"{what} (t = {t:g} s)" if label else None)


def _time_axis(ax, table: Table, xlabel: bool = True) -> None:
    t = _col(table, "time")
    ax.set_xlim(t[0], t[-1])
    ax.grid(True, alpha=0.4)
    if xlabel:
        ax.set_xlabel("time $t$ [s]")


def _title(fig: Figure, name: str, text: str, controller: str | None = None) -> None:
    who = f" ({LABELS[controller]})" if controller else ""
    fig.suptitle(f"{PAPER_FIGURE[name]}. {text}{who}", fontsize=13)


def _sym(values: np.ndarray, margin: float = 1.1, floor: float = 0.0) -> tuple[float, float]:
    """Symmetric y-limits around zero covering ``values``."""
    peak = float(np.nanmax(np.abs(values))) if np.size(values) else 0.0
    peak = max(peak * margin, floor) or 1.0
    return -peak, peak


# --------------------------------------------------------------------------------------
# The figures
# --------------------------------------------------------------------------------------
def _fig05_load_and_noise(fig: Figure, tables: dict[str, Table], p: FigureParameters) -> None:
    """(a) load mass m(t); (b) the four noise torques, and a zoom showing their steps."""
    controller, tab = _only(tables)
    t = _col(tab, "time")
    axd = fig.subplot_mosaic([["m", "m"], ["d", "z"]], height_ratios=(1, 1.6),
                             width_ratios=(2.4, 1))
    ax_m, ax_d, ax_z = axd["m"], axd["d"], axd["z"]

    m = _col(tab, "plant.load_mass")
    ax_m.plot(t, m, color="k", lw=1.6, drawstyle="steps-post", label="$m(t)$")
    lo, hi = float(m.min()), float(m.max())
    pad = 0.15 * (hi - lo) if hi > lo else 0.5
    ax_m.set_ylim(lo - pad, hi + pad)
    ax_m.set_ylabel("load mass $m$ [kg]")
    ax_m.set_title("(a) change in load mass", loc="left", fontsize=11)
    _time_axis(ax_m, tab)
    _mark_events(ax_m, [e for e in _events(tab) if e[1] == "grip"], label=True)
    ax_m.legend(loc="upper left")

    td = [_col(tab, c) for c in _i("plant.Td", 4)]
    lim = _sym(np.concatenate(td), margin=1.1)
    std = float(np.std(np.concatenate(td)))
    for i, d in enumerate(td):
        ax_d.plot(t, d, lw=0.4, alpha=0.75, color=JOINT_COLORS[i], drawstyle="steps-post",
                  label=f"$T_{{d{i + 1}}}$")
    ax_d.set_ylim(*lim)
    ax_d.set_ylabel("noise torque $T_d$ [N m]")
    ax_d.set_title(f"(b) noise disturbance on the joints (sample std {std:.2f} N m)",
                   loc="left", fontsize=11)
    _time_axis(ax_d, tab)
    ax_d.legend(loc="upper left", ncols=4, fontsize=8.5)

    # Zoom: a 50 ms window in the middle of the run, where the piecewise-constant steps show.
    t_mid = t[0] + 0.5 * (t[-1] - t[0])
    window = min(0.05, 0.1 * (t[-1] - t[0]))
    sel = (t >= t_mid) & (t <= t_mid + window)
    for i, d in enumerate(td):
        ax_z.plot(t[sel], d[sel], lw=1.0, color=JOINT_COLORS[i], drawstyle="steps-post")
    ax_z.set_xlim(t_mid, t_mid + window)
    ax_z.set_ylim(*lim)
    ax_z.xaxis.set_major_locator(MaxNLocator(nbins=3))
    ax_z.grid(True, alpha=0.4)
    ax_z.set_xlabel("time $t$ [s]")
    ax_z.set_title(f"(b') zoom {t_mid:g}-{t_mid + window:g} s", loc="left", fontsize=11)
    ax_d.axvspan(t_mid, t_mid + window, color="gold", alpha=0.5, lw=0, zorder=3)
    _title(fig, "fig05_load_and_noise", "Change in load mass and noise disturbance", controller)


def _fit_circle(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float] | None:
    """Least-squares (Kasa) circle through the points, or None if they are (near) collinear."""
    if x.size < 3:
        return None
    a = np.column_stack([2 * x, 2 * y, np.ones_like(x)])
    sol, *_ = np.linalg.lstsq(a, x**2 + y**2, rcond=None)
    xc, yc, c = sol
    r2 = c + xc**2 + yc**2
    if not np.isfinite(r2) or r2 <= 0:
        return None
    r = float(np.sqrt(r2))
    if np.max(np.abs(np.hypot(x - xc, y - yc) - r)) > 1e-3 * max(r, 1e-9) or r > 1e3:
        return None
    return float(xc), float(yc), r


def _fig06_tip_paths(fig: Figure, tables: dict[str, Table], p: FigureParameters) -> None:
    """Tip paths in the x-y plane, actual vs reference, with bases, load arc and load."""
    controller, tab = _only(tables)
    ax = fig.subplots()
    t = _col(tab, "time")
    t_grip = _grip_time(tab)
    held = _col(tab, "trajectory.grip") > 0.5

    # Bases.
    bases = ((p.d2 / 2, 0.0), (-p.d2 / 2, 0.0))
    for j, (bx, by) in enumerate(bases):
        ax.plot(bx, by, marker="^", ms=12, color=ARM_COLORS[j], mec="k", ls="none",
                label=f"base of arm {j + 1} ({bx:+.2f}, {by:.0f}) m", zorder=5)

    # Load centre path during transport and its circle.
    lx, ly = _col(tab, "trajectory.load_x_ref"), _col(tab, "trajectory.load_y_ref")
    if held.any():
        ax.plot(lx[held], ly[held], color="0.4", ls="--", lw=1.2,
                label="load centre reference (transport arc)")
        circle = _fit_circle(lx[held], ly[held])
        if circle is not None:
            xc, yc, r = circle
            ax.plot(xc, yc, marker="+", ms=10, color="0.4", ls="none")
            ax.annotate(f"arc centre ({xc:.2f}, {yc:.2f}) m\n$r$ = {r:.2f} m", (xc, yc),
                        xytext=(0, 7), textcoords="offset points", ha="center", va="bottom",
                        fontsize=8,
                        color="0.3")

        # The load (width d1 from the reference tips) at the start and end of transport.
        k0, k1 = int(np.flatnonzero(held)[0]), int(np.flatnonzero(held)[-1])
        d1 = float(tab["trajectory.tip1_x_ref"][k1] - tab["trajectory.tip2_x_ref"][k1])
        for k, what, alpha in ((k0, "start", 0.25), (k1, "end", 0.5)):
            ax.add_patch(Rectangle((lx[k] - d1 / 2, ly[k] - p.load_depth / 2), d1, p.load_depth,
                                   facecolor="tan", edgecolor="saddlebrown", alpha=alpha, lw=1.2,
                                   label=f"load at transport {what} ($t$ = {t[k]:g} s, "
                                         f"$d_1$ = {d1:.2f} m)", zorder=1))

    # Tip paths: reference dashed, actual solid; markers at start, grip and end.
    for j in (1, 2):
        c = ARM_COLORS[j - 1]
        xr, yr = _col(tab, f"trajectory.tip{j}_x_ref"), _col(tab, f"trajectory.tip{j}_y_ref")
        xa, ya = _col(tab, f"plant.tip{j}_x"), _col(tab, f"plant.tip{j}_y")
        ax.plot(xa, ya, color=c, lw=1.8, label=f"tip {j} actual", zorder=3)
        ax.plot(xr, yr, color="k", lw=0.9, ls="--", label="tip references" if j == 2 else None,
                zorder=4)
        ax.plot(xa[0], ya[0], marker="o", ms=7, mfc="white", mec=c, ls="none", zorder=6)
        ax.plot(xa[-1], ya[-1], marker="s", ms=6, color=c, ls="none", zorder=6)
        if t_grip is not None:
            kg = int(np.flatnonzero(held)[0])
            ax.plot(xa[kg], ya[kg], marker="D", ms=5, mfc="white", mec=c, ls="none", zorder=6)
    # Marker legend entries (once, in neutral colour).
    ax.plot([], [], marker="o", mfc="white", mec="k", ls="none", label="tip at $t$ = 0")
    if t_grip is not None:
        ax.plot([], [], marker="D", mfc="white", mec="k", ls="none",
                label=f"tip at grip ($t$ = {t_grip:g} s)")
    ax.plot([], [], marker="s", color="k", ls="none", label=f"tip at $t$ = {t[-1]:g} s")

    ax.margins(0.06)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("$x$ [m]")
    ax.set_ylabel("$y$ [m]")
    ax.grid(True, alpha=0.4)
    ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8.5, frameon=True)
    _title(fig, "fig06_tip_paths",
           "Trajectories of the arm tips during approach and transport", controller)


def _fig07_angles(fig: Figure, tables: dict[str, Table], p: FigureParameters) -> None:
    """Reference and actual joint angles, one panel per joint."""
    controller, tab = _only(tables)
    t = _col(tab, "time")
    axes = fig.subplots(2, 2, sharex=True)
    events = _events(tab)
    for i, ax in enumerate(axes.flat, start=1):
        ax.plot(t, _col(tab, f"plant.theta[{i}]"), color=JOINT_COLORS[i - 1], lw=2.2,
                label=f"actual $\\theta_{i}$")
        ax.plot(t, _col(tab, f"trajectory.theta_ref[{i}]"), color="k", lw=1.0, ls="--",
                label=f"reference $\\theta_{{r{i}}}$")
        _mark_events(ax, events, label=(i == 1))
        ax.set_ylabel(f"$\\theta_{i}$ [rad]")
        ax.set_title(f"joint {i} (arm {1 if i <= 2 else 2})", fontsize=10)
        _time_axis(ax, tab, xlabel=(i > 2))
        ax.legend(loc="best", fontsize=8)
    _title(fig, "fig07_angles", "Reference and actual joint angles", controller)


def _fig08_tracking_errors(fig: Figure, tables: dict[str, Table], p: FigureParameters) -> None:
    """Tracking errors in degrees, SMC and MIMO-FSMC overlaid, with the 0.5 deg bound."""
    axes = fig.subplots(2, 2, sharex=True)
    first = next(iter(tables.values()))
    events = _events(first)
    errors = {c: [np.degrees(_col(tab, f"controller.e[{i}]")) for i in range(1, 5)]
              for c, tab in tables.items()}
    peak = max(float(np.nanmax(np.abs(e))) for es in errors.values() for e in es)
    lim = max(1.2 * ERROR_BOUND_DEG, 1.1 * peak)
    # Draw SMC first so the (smaller) MIMO-FSMC error lies on top.
    order = [c for c in ("smc", "fsmc") if c in tables]
    for i, ax in enumerate(axes.flat, start=1):
        maxima = []
        for c in order:
            e = errors[c][i - 1]
            ax.plot(_col(tables[c], "time"), e, color=COLORS[c], lw=1.1,
                    label=LABELS[c] if i == 1 else None)
            maxima.append(f"{LABELS[c]} {np.nanmax(np.abs(e)):.3f}°")
        ax.axhline(ERROR_BOUND_DEG, color="k", ls="--", lw=0.9,
                   label=f"±{ERROR_BOUND_DEG:g}° bound (paper's claim)" if i == 1 else None)
        ax.axhline(-ERROR_BOUND_DEG, color="k", ls="--", lw=0.9)
        _mark_events(ax, events, label=(i == 1))
        ax.set_ylim(-lim, lim)
        ax.set_ylabel(f"$e_{i}$ [deg]")
        ax.set_title(f"joint {i} (arm {1 if i <= 2 else 2}): max |e| " + ", ".join(maxima),
                     fontsize=10)
        _time_axis(ax, first, xlabel=(i > 2))
    fig.legend(loc="outside lower center", ncols=5, fontsize=9)
    who = " and ".join(LABELS[c] for c in order)
    fig.suptitle(f"{PAPER_FIGURE['fig08_tracking_errors']}. Tracking errors of the joint angles "
                 f"({who})", fontsize=13)


def _fig09_forces(fig: Figure, tables: dict[str, Table], p: FigureParameters) -> None:
    """(a) F1, F2, Fs1y = Fs2y; (b) F1 + F2 against m(t) g / mu while the load is held."""
    controller, tab = _only(tables)
    t = _col(tab, "time")
    f1, fs1y, f2, fs2y = (_col(tab, c) for c in _i("plant.F", 4))
    events = _events(tab)
    ax_f, ax_s = fig.subplots(2, 1, sharex=True)

    ax_f.plot(t, f1, color="tab:blue", lw=1.3, label="$F_1$ (tip 1)")
    ax_f.plot(t, f2, color="tab:red", lw=1.3, label="$F_2$ (tip 2)")
    if np.allclose(fs1y, fs2y, rtol=1e-9, atol=1e-9):
        ax_f.plot(t, fs1y, color="tab:green", lw=1.1, label="$F_{s1y} = F_{s2y}$")
    else:
        ax_f.plot(t, fs1y, color="tab:green", lw=1.1, label="$F_{s1y}$")
        ax_f.plot(t, fs2y, color="tab:olive", lw=1.1, ls="--", label="$F_{s2y}$")
    ax_f.axhline(0.0, color="k", lw=0.6)
    _mark_events(ax_f, events, label=True)
    ax_f.set_ylabel("force [N]")
    ax_f.set_title("(a) interaction forces at the contact points", loc="left", fontsize=11)
    _time_axis(ax_f, tab, xlabel=False)
    ax_f.legend(loc="upper right", fontsize=8.5, ncols=3)

    held = _col(tab, "trajectory.grip") > 0.5
    residual = np.where(held, _col(tab, "plant.load_mass") * p.g / p.mu, np.nan)
    ax_s.plot(t, f1 + f2, color="tab:purple", lw=1.3, label="$F_1 + F_2$")
    ax_s.plot(t, residual, color="k", ls="--", lw=1.3,
              label=f"$m(t)\\,g/\\mu$ ($\\mu$ = {p.mu:g}, $g$ = {p.g:g} m/s$^2$)")
    _mark_events(ax_s, events)
    ax_s.set_ylabel("force [N]")
    end = f1[-1] + f2[-1]
    ref = residual[-1]
    note = (f", at $t$ = {t[-1]:g} s: {end:.2f} N vs {ref:.2f} N" if np.isfinite(ref) else "")
    ax_s.set_title(f"(b) sum of the normal forces and the static residual $m g/\\mu${note}",
                   loc="left", fontsize=11)
    _time_axis(ax_s, tab)
    ax_s.legend(loc="upper right", fontsize=8.5)
    _title(fig, "fig09_forces", "Interaction forces", controller)


def _fig10_torques(fig: Figure, tables: dict[str, Table], p: FigureParameters) -> None:
    """Joint torques u with the estimated equivalent control u_eq superimposed."""
    controller, tab = _only(tables)
    t = _col(tab, "time")
    axes = fig.subplots(2, 2, sharex=True)
    events = _events(tab)
    for i, ax in enumerate(axes.flat, start=1):
        u, ueq = _col(tab, f"controller.u[{i}]"), _col(tab, f"controller.u_eq[{i}]")
        ax.plot(t, u, color=JOINT_COLORS[i - 1], lw=2.0, label=f"$u_{i}$ (total)")
        ax.plot(t, ueq, color="k", lw=0.9, ls="--", label=f"$\\hat u_{{eq,{i}}}$ (estimated)")
        _mark_events(ax, events, label=(i == 1))
        ax.set_ylabel(f"$u_{i}$ [N m]")
        rms = float(np.sqrt(np.mean((u - ueq) ** 2)))
        ax.set_title(f"joint {i}: rms($u - \\hat u_{{eq}}$) = {rms:.2f} N m", fontsize=10)
        _time_axis(ax, tab, xlabel=(i > 2))
        ax.legend(loc="best", fontsize=8)
    _title(fig, "fig10_torques", "Joint torques and estimated equivalent control", controller)


def _fig11_lambda_gamma(fig: Figure, tables: dict[str, Table], p: FigureParameters) -> None:
    """Slope parameters lambda_i and control gains Gamma_i of the controller.

    When the MIMO-FSMC is shown and the SMC table is given as well, the SMC's fixed
    lambda and Gamma are drawn for comparison (if they are one constant).
    """
    controller, tab = next(iter(tables.items()))
    fixed = tables.get("smc") if controller == "fsmc" else None
    t = _col(tab, "time")
    events = _events(tab)
    ax_l, ax_g = fig.subplots(2, 1, sharex=True)
    for ax, name, sym, what in ((ax_l, "controller.lambda", "\\lambda", "(a) sliding-surface slopes"),
                                (ax_g, "controller.Gamma", "\\Gamma", "(b) control gains")):
        for i in range(1, 5):
            ax.plot(t, _col(tab, f"{name}[{i}]"), color=JOINT_COLORS[i - 1], lw=0.9,
                    label=f"${sym}_{i}$")
        if fixed is not None:
            values = np.concatenate([_col(fixed, f"{name}[{i}]") for i in range(1, 5)])
            if np.ptp(values) == 0:
                ax.axhline(values[0], color="0.2", ls="--", lw=1.2,
                           label=f"SMC: ${sym}$ = {values[0]:g} (fixed)")
        _mark_events(ax, events, label=(ax is ax_l))
        ax.set_ylabel(f"${sym}_i$ [1/s]")
        ax.set_title(f"{what} ${sym}_i$", loc="left", fontsize=11)
        _time_axis(ax, tab, xlabel=(ax is ax_g))
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi + 0.25 * (hi - lo))  # room for the one-row legend
        ax.legend(loc="upper right", fontsize=8.5, ncols=7)
    _title(fig, "fig11_lambda_gamma", "Slope parameters and control gains", controller)


def _fig12_lyapunov(fig: Figure, tables: dict[str, Table], p: FigureParameters) -> None:
    """V_(1), V_(2) and their derivatives: the whole run, and a zoom after each phase start.

    Left column, the whole run: V on a log scale (it spans orders of magnitude) shows
    it fall from its peaks by decades down to the noise floor; dV/dt is linear. The
    columns to the right zoom (linear scales) into the first ``ZOOM_S`` seconds of each
    phase (t = 0, the approach; the grip, the transport), where the paper's claim
    plays out: V rises for a few milliseconds (dV/dt > 0), then decays towards zero.
    """
    controller, tab = _only(tables)
    t = _col(tab, "time")
    events = _events(tab)
    v = [_col(tab, f"controller.V[{j}]") for j in (1, 2)]
    vdot = [_col(tab, f"controller.Vdot[{j}]") for j in (1, 2)]
    starts = [(float(t[0]), "approach")]
    t_grip = _grip_time(tab)
    if t_grip is not None and t_grip > t[0]:
        starts.append((t_grip, "transport"))
    zoom = min(ZOOM_S, 0.5 * (t[-1] - t[0]))

    axes = fig.subplots(2, 1 + len(starts), sharex="col",
                        width_ratios=(2.2, *([1.0] * len(starts))))
    positive = np.concatenate([x[x > 0] for x in v])
    for col in range(axes.shape[1]):
        ax_v, ax_d = axes[0, col], axes[1, col]
        if col == 0:
            sel = np.ones_like(t, dtype=bool)
        else:
            t0 = starts[col - 1][0]
            sel = (t >= t0 - 1e-9) & (t <= t0 + zoom + 1e-9)
        for j in (1, 2):
            label = f"arm {j}" if col == 0 else None
            ax_v.plot(t[sel], v[j - 1][sel], color=ARM_COLORS[j - 1], lw=0.6 if col == 0 else 1.3,
                      alpha=0.8 if col == 0 else 1.0,
                      label=label and f"{label}: $V_{{({j})}}$, $\\dot V_{{({j})}}$")
            ax_d.plot(t[sel], vdot[j - 1][sel], color=ARM_COLORS[j - 1],
                      lw=0.8 if col == 0 else 1.3)
        ax_d.axhline(0.0, color="k", lw=0.6)
        for ax in (ax_v, ax_d):
            ax.grid(True, alpha=0.4)
        ax_d.set_xlabel("time $t$ [s]")
        if col == 0:
            if positive.size:
                ax_v.set_yscale("log")
                # Six decades below the peak: the floor is noise; deeper dips are zero crossings.
                top = float(positive.max())
                ax_v.set_ylim(max(float(positive.min()), top * 1e-6), top * 3)
            ax_v.set_xlim(t[0], t[-1])
            for ax in (ax_v, ax_d):
                _mark_events(ax, events, label=(ax is ax_v))
                for k, (t0, _) in enumerate(starts):
                    ax.axvspan(t0, t0 + zoom, color="gold", alpha=0.35, lw=0,
                               label="zoomed (right)" if (ax is ax_v and k == 0) else None)
            ax_v.set_ylabel("$V_{(j)}$ [rad$^2$/s$^2$]")
            ax_d.set_ylabel("$\\dot V_{(j)}$ [rad$^2$/s$^3$]")
            ax_v.set_title("whole run ($V$ on a log scale)", fontsize=10)
        else:
            t0, phase = starts[col - 1]
            ax_v.set_xlim(t0, t0 + zoom)
            ax_v.set_ylim(bottom=0.0)
            ax_v.set_title(f"{phase} start: {t0:g}-{t0 + zoom:g} s", fontsize=10)
            ax_v.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
        ax_v.tick_params(labelbottom=False)
    fig.legend(loc="outside lower center", ncols=5, fontsize=9)
    _title(fig, "fig12_lyapunov", "Lyapunov functions and their time derivatives", controller)
