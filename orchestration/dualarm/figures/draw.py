"""Drawing the paper's Figs. 5-12 from the numbers of :mod:`.data`.

Everything is drawn on :class:`matplotlib.figure.Figure` objects given by the caller (with the
Agg canvas), never through ``pyplot``: no global figure registry, no backend switch for the
caller. Each function places what its data object holds and computes nothing of its own.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator

from .data import (ERROR_BOUND_DEG, LABELS, PAPER_FIGURE, Angles, Forces, Gains, LoadAndNoise, Lyapunov,
                   TipPaths, Torques, TrackingErrors, within)

COLORS = {"fsmc": "tab:blue", "smc": "tab:orange"}
JOINT_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
ARM_COLORS = ("tab:blue", "tab:red")
Events = list[tuple[float, str]]


def _mark_events(ax, events: Events, label: bool = False) -> None:
    """Vertical dotted lines at the phase start (grip) and the load change."""
    styles = {"grip": ("0.35", ":"), "load change": ("0.35", "-.")}
    for t, what in events:
        color, ls = styles[what]
        ax.axvline(t, color=color, ls=ls, lw=1.0, zorder=0, label=f"{what} (t = {t:g} s)" if label else None)


def _time_axis(ax, t: np.ndarray, xlabel: bool = True) -> None:
    ax.set_xlim(t[0], t[-1])
    ax.grid(True, alpha=0.4)
    if xlabel:
        ax.set_xlabel("time $t$ [s]")


def _title(fig: Figure, name: str, text: str, controller: str | None = None) -> None:
    who = f" ({LABELS[controller]})" if controller else ""
    fig.suptitle(f"{PAPER_FIGURE[name]}. {text}{who}", fontsize=13)


def _joint_panels(fig: Figure, t: np.ndarray, events: Events, draw_joint, legend: bool = True) -> None:
    """Four panels, one per joint: ``draw_joint(ax, i)``, the events, the time axis, a legend."""
    axes = fig.subplots(2, 2, sharex=True)
    for i, ax in enumerate(axes.flat, start=1):
        draw_joint(ax, i)
        _mark_events(ax, events, label=(i == 1))
        _time_axis(ax, t, xlabel=(i > 2))
        if legend:
            ax.legend(loc="best", fontsize=8)


def load_and_noise(fig: Figure, d: LoadAndNoise, events: Events, controller: str) -> None:
    """(a) load mass m(t); (b) the four noise torques, and a zoom showing their steps."""
    axd = fig.subplot_mosaic([["m", "m"], ["d", "z"]], height_ratios=(1, 1.6), width_ratios=(2.4, 1))
    ax_m, ax_d, ax_z = axd["m"], axd["d"], axd["z"]
    ax_m.plot(d.t, d.mass, color="k", lw=1.6, drawstyle="steps-post", label="$m(t)$")
    lo, hi = float(d.mass.min()), float(d.mass.max())
    pad = 0.15 * (hi - lo) if hi > lo else 0.5
    ax_m.set_ylim(lo - pad, hi + pad)
    ax_m.set_ylabel("load mass $m$ [kg]")
    ax_m.set_title("(a) change in load mass", loc="left", fontsize=11)
    _time_axis(ax_m, d.t)
    _mark_events(ax_m, [e for e in events if e[1] == "grip"], label=True)
    ax_m.legend(loc="upper left")

    for i, torque in enumerate(d.Td):
        ax_d.plot(d.t, torque, lw=0.4, alpha=0.75, color=JOINT_COLORS[i], drawstyle="steps-post",
                  label=f"$T_{{d{i + 1}}}$")
    ax_d.set_ylim(*d.limits)
    ax_d.set_ylabel("noise torque $T_d$ [N m]")
    ax_d.set_title(f"(b) noise disturbance on the joints (sample std {d.std:.2f} N m)", loc="left", fontsize=11)
    _time_axis(ax_d, d.t)
    ax_d.legend(loc="upper left", ncols=4, fontsize=8.5)

    t0, t1 = d.zoom
    sel = within(d.t, t0, t1 - t0)
    for i, torque in enumerate(d.Td):
        ax_z.plot(d.t[sel], torque[sel], lw=1.0, color=JOINT_COLORS[i], drawstyle="steps-post")
    ax_z.set_xlim(t0, t1)
    ax_z.set_ylim(*d.limits)
    ax_z.xaxis.set_major_locator(MaxNLocator(nbins=3))
    ax_z.grid(True, alpha=0.4)
    ax_z.set_xlabel("time $t$ [s]")
    ax_z.set_title(f"(b') zoom {t0:g}-{t1:g} s", loc="left", fontsize=11)
    ax_d.axvspan(t0, t1, color="gold", alpha=0.5, lw=0, zorder=3)
    _title(fig, "fig05_load_and_noise", "Change in load mass and noise disturbance", controller)


def tip_paths(fig: Figure, d: TipPaths, load_depth: float, controller: str) -> None:
    """Tip paths in the x-y plane, actual vs reference, with bases, load arc and load."""
    ax = fig.subplots()
    for j, (bx, by) in enumerate(d.bases):
        ax.plot(bx, by, marker="^", ms=12, color=ARM_COLORS[j], mec="k", ls="none",
                label=f"base of arm {j + 1} ({bx:+.2f}, {by:.0f}) m", zorder=5)
    if d.held.any():
        lx, ly = d.load_reference
        ax.plot(lx[d.held], ly[d.held], color="0.4", ls="--", lw=1.2, label="load centre reference (transport arc)")
        if d.arc is not None:
            xc, yc, r = d.arc
            ax.plot(xc, yc, marker="+", ms=10, color="0.4", ls="none")
            ax.annotate(f"arc centre ({xc:.2f}, {yc:.2f}) m\n$r$ = {r:.2f} m", (xc, yc), xytext=(0, 7),
                        textcoords="offset points", ha="center", va="bottom", fontsize=8, color="0.3")
        for (t, x, y, d1), what, alpha in zip(d.loads, ("start", "end"), (0.25, 0.5)):
            ax.add_patch(Rectangle((x - d1 / 2, y - load_depth / 2), d1, load_depth, facecolor="tan",
                                   edgecolor="saddlebrown", alpha=alpha, lw=1.2,
                                   label=f"load at transport {what} ($t$ = {t:g} s, $d_1$ = {d1:.2f} m)", zorder=1))
    for j, ((xa, ya), (xr, yr)) in enumerate(zip(d.actual, d.reference), start=1):
        c = ARM_COLORS[j - 1]
        ax.plot(xa, ya, color=c, lw=1.8, label=f"tip {j} actual", zorder=3)
        ax.plot(xr, yr, color="k", lw=0.9, ls="--", label="tip references" if j == 2 else None, zorder=4)
        ax.plot(xa[0], ya[0], marker="o", ms=7, mfc="white", mec=c, ls="none", zorder=6)
        ax.plot(xa[-1], ya[-1], marker="s", ms=6, color=c, ls="none", zorder=6)
        if d.grip_index is not None:
            ax.plot(xa[d.grip_index], ya[d.grip_index], marker="D", ms=5, mfc="white", mec=c, ls="none", zorder=6)
    ax.plot([], [], marker="o", mfc="white", mec="k", ls="none", label="tip at $t$ = 0")
    if d.grip_index is not None:
        ax.plot([], [], marker="D", mfc="white", mec="k", ls="none",
                label=f"tip at grip ($t$ = {d.t[d.grip_index]:g} s)")
    ax.plot([], [], marker="s", color="k", ls="none", label=f"tip at $t$ = {d.t[-1]:g} s")
    ax.margins(0.06)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("$x$ [m]")
    ax.set_ylabel("$y$ [m]")
    ax.grid(True, alpha=0.4)
    ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8.5, frameon=True)
    _title(fig, "fig06_tip_paths", "Trajectories of the arm tips during approach and transport", controller)


def _with_dashed_twin(fig: Figure, t: np.ndarray, events: Events, solid: np.ndarray, dashed: np.ndarray,
                      symbol: str, unit: str, labels: tuple[str, str], title) -> None:
    """One panel per joint i: ``solid[i]`` in the joint's colour, its twin ``dashed[i]`` in black.

    ``symbol`` (the y axis), ``labels`` (the legend) are templates in ``{i}``; ``title(i)`` the
    panel's title.
    """
    def joint(ax, i):
        ax.plot(t, solid[i - 1], color=JOINT_COLORS[i - 1], lw=2.0, label=labels[0].format(i=i))
        ax.plot(t, dashed[i - 1], color="k", lw=0.9, ls="--", label=labels[1].format(i=i))
        ax.set_ylabel(f"${symbol.format(i=i)}$ [{unit}]")
        ax.set_title(title(i), fontsize=10)

    _joint_panels(fig, t, events, joint)


def angles(fig: Figure, d: Angles, events: Events, controller: str) -> None:
    """Reference and actual joint angles, one panel per joint."""
    _with_dashed_twin(fig, d.t, events, d.theta, d.theta_ref, "\\theta_{i}", "rad",
                      ("actual $\\theta_{i}$", "reference $\\theta_{{r{i}}}$"),
                      lambda i: f"joint {i} (arm {1 if i <= 2 else 2})")
    _title(fig, "fig07_angles", "Reference and actual joint angles", controller)


def tracking_errors(fig: Figure, d: TrackingErrors, events: Events) -> None:
    """Tracking errors in degrees, SMC and MIMO-FSMC overlaid, with the 0.5 deg bound."""
    order = [c for c in ("smc", "fsmc") if c in d.errors_deg]  # SMC first: the smaller FSMC error on top

    def joint(ax, i):
        for c in order:
            ax.plot(d.t[c], d.errors_deg[c][i - 1], color=COLORS[c], lw=1.1, label=LABELS[c] if i == 1 else None)
        ax.axhline(ERROR_BOUND_DEG, color="k", ls="--", lw=0.9,
                   label=f"±{ERROR_BOUND_DEG:g}° bound (paper's claim)" if i == 1 else None)
        ax.axhline(-ERROR_BOUND_DEG, color="k", ls="--", lw=0.9)
        ax.set_ylim(-d.limit, d.limit)
        ax.set_ylabel(f"$e_{i}$ [deg]")
        maxima = ", ".join(f"{LABELS[c]} {d.max_deg[c][i - 1]:.3f}°" for c in order)
        ax.set_title(f"joint {i} (arm {1 if i <= 2 else 2}): max |e| {maxima}", fontsize=10)

    _joint_panels(fig, next(iter(d.t.values())), events, joint, legend=False)
    fig.legend(loc="outside lower center", ncols=5, fontsize=9)
    who = " and ".join(LABELS[c] for c in order)
    fig.suptitle(f"{PAPER_FIGURE['fig08_tracking_errors']}. Tracking errors of the joint angles ({who})", fontsize=13)


def forces(fig: Figure, d: Forces, events: Events, controller: str) -> None:
    """(a) F1, F2, Fs1y = Fs2y; (b) F1 + F2 against m(t) g / mu while the load is held."""
    ax_f, ax_s = fig.subplots(2, 1, sharex=True)
    f1, fs1y, f2, fs2y = d.F
    ax_f.plot(d.t, f1, color="tab:blue", lw=1.3, label="$F_1$ (tip 1)")
    ax_f.plot(d.t, f2, color="tab:red", lw=1.3, label="$F_2$ (tip 2)")
    if d.side_forces_equal:
        ax_f.plot(d.t, fs1y, color="tab:green", lw=1.1, label="$F_{s1y} = F_{s2y}$")
    else:
        ax_f.plot(d.t, fs1y, color="tab:green", lw=1.1, label="$F_{s1y}$")
        ax_f.plot(d.t, fs2y, color="tab:olive", lw=1.1, ls="--", label="$F_{s2y}$")
    ax_f.axhline(0.0, color="k", lw=0.6)
    _mark_events(ax_f, events, label=True)
    ax_f.set_ylabel("force [N]")
    ax_f.set_title("(a) interaction forces at the contact points", loc="left", fontsize=11)
    _time_axis(ax_f, d.t, xlabel=False)
    ax_f.legend(loc="upper right", fontsize=8.5, ncols=3)

    ax_s.plot(d.t, d.normal_sum, color="tab:purple", lw=1.3, label="$F_1 + F_2$")
    ax_s.plot(d.t, d.residual, color="k", ls="--", lw=1.3,
              label=f"$m(t)\\,g/\\mu$ ($\\mu$ = {d.mu:g}, $g$ = {d.g:g} m/s$^2$)")
    _mark_events(ax_s, events)
    ax_s.set_ylabel("force [N]")
    end, ref = d.normal_sum[-1], d.residual[-1]
    note = f", at $t$ = {d.t[-1]:g} s: {end:.2f} N vs {ref:.2f} N" if np.isfinite(ref) else ""
    ax_s.set_title(f"(b) sum of the normal forces and the static residual $m g/\\mu${note}", loc="left", fontsize=11)
    _time_axis(ax_s, d.t)
    ax_s.legend(loc="upper right", fontsize=8.5)
    _title(fig, "fig09_forces", "Interaction forces", controller)


def torques(fig: Figure, d: Torques, events: Events, controller: str) -> None:
    """Joint torques u with the estimated equivalent control u_eq superimposed."""
    _with_dashed_twin(fig, d.t, events, d.u, d.u_eq, "u_{i}", "N m",
                      ("$u_{i}$ (total)", "$\\hat u_{{eq,{i}}}$ (estimated)"),
                      lambda i: f"joint {i}: rms($u - \\hat u_{{eq}}$) = {d.rms[i - 1]:.2f} N m")
    _title(fig, "fig10_torques", "Joint torques and estimated equivalent control", controller)


def gains(fig: Figure, d: Gains, events: Events, controller: str) -> None:
    """Slope parameters lambda_i and control gains Gamma_i, with the SMC's fixed values if given."""
    ax_l, ax_g = fig.subplots(2, 1, sharex=True)
    for ax, values, fixed, sym, what in ((ax_l, d.lam, d.fixed_lambda, "\\lambda", "(a) sliding-surface slopes"),
                                         (ax_g, d.gamma, d.fixed_gamma, "\\Gamma", "(b) control gains")):
        for i in range(1, 5):
            ax.plot(d.t, values[i - 1], color=JOINT_COLORS[i - 1], lw=0.9, label=f"${sym}_{i}$")
        if fixed is not None:
            ax.axhline(fixed, color="0.2", ls="--", lw=1.2, label=f"SMC: ${sym}$ = {fixed:g} (fixed)")
        _mark_events(ax, events, label=(ax is ax_l))
        ax.set_ylabel(f"${sym}_i$ [1/s]")
        ax.set_title(f"{what} ${sym}_i$", loc="left", fontsize=11)
        _time_axis(ax, d.t, xlabel=(ax is ax_g))
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi + 0.25 * (hi - lo))  # room for the one-row legend
        ax.legend(loc="upper right", fontsize=8.5, ncols=7)
    _title(fig, "fig11_lambda_gamma", "Slope parameters and control gains", controller)


def lyapunov(fig: Figure, d: Lyapunov, events: Events, controller: str) -> None:
    """V_(1), V_(2) and their derivatives: the whole run (V on a log scale, which shows it fall
    by decades to the noise floor), and a zoom (linear) into the first moments of each phase,
    where the paper's claim plays out: V rises for a few milliseconds, then decays."""
    axes = fig.subplots(2, 1 + len(d.starts), sharex="col", width_ratios=(2.2, *([1.0] * len(d.starts))))
    for col in range(axes.shape[1]):
        ax_v, ax_d = axes[0, col], axes[1, col]
        sel = np.ones_like(d.t, dtype=bool) if col == 0 else within(d.t, d.starts[col - 1][0], d.zoom)
        for j in (1, 2):
            label = f"arm {j}: $V_{{({j})}}$, $\\dot V_{{({j})}}$" if col == 0 else None
            ax_v.plot(d.t[sel], d.V[j - 1][sel], color=ARM_COLORS[j - 1], lw=0.6 if col == 0 else 1.3,
                      alpha=0.8 if col == 0 else 1.0, label=label)
            ax_d.plot(d.t[sel], d.Vdot[j - 1][sel], color=ARM_COLORS[j - 1], lw=0.8 if col == 0 else 1.3)
        ax_d.axhline(0.0, color="k", lw=0.6)
        for ax in (ax_v, ax_d):
            ax.grid(True, alpha=0.4)
        ax_d.set_xlabel("time $t$ [s]")
        if col == 0:
            if d.log_limits is not None:
                ax_v.set_yscale("log")
                ax_v.set_ylim(*d.log_limits)
            ax_v.set_xlim(d.t[0], d.t[-1])
            for ax in (ax_v, ax_d):
                _mark_events(ax, events, label=(ax is ax_v))
                for k, (t0, _) in enumerate(d.starts):
                    ax.axvspan(t0, t0 + d.zoom, color="gold", alpha=0.35, lw=0,
                               label="zoomed (right)" if (ax is ax_v and k == 0) else None)
            ax_v.set_ylabel("$V_{(j)}$ [rad$^2$/s$^2$]")
            ax_d.set_ylabel("$\\dot V_{(j)}$ [rad$^2$/s$^3$]")
            ax_v.set_title("whole run ($V$ on a log scale)", fontsize=10)
        else:
            t0, phase = d.starts[col - 1]
            ax_v.set_xlim(t0, t0 + d.zoom)
            ax_v.set_ylim(bottom=0.0)
            ax_v.set_title(f"{phase} start: {t0:g}-{t0 + d.zoom:g} s", fontsize=10)
            ax_v.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
        ax_v.tick_params(labelbottom=False)
    fig.legend(loc="outside lower center", ncols=5, fontsize=9)
    _title(fig, "fig12_lyapunov", "Lyapunov functions and their time derivatives", controller)
