"""The summary table printed after a run: tracking errors, grip forces, speed."""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np


def summarize(table: Mapping[str, np.ndarray], wall_time: float | None = None,
              mu: float = 0.35, g: float = 9.81) -> dict:
    """Max and RMS |e| per joint [deg], final F1 + F2 against m g / mu, speed.

    ``table`` maps result columns (``controller.e[i]``, ``plant.F[1]``, ...) to arrays.
    """
    out: dict = {"max_error_deg": [], "rms_error_deg": []}
    for i in range(1, 5):
        e = np.abs(np.asarray(table[f"controller.e[{i}]"], dtype=float))
        out["max_error_deg"].append(math.degrees(float(e.max())))
        out["rms_error_deg"].append(math.degrees(float(np.sqrt(np.mean(e ** 2)))))
    out["final_grip_force"] = float(table["plant.F[1]"][-1] + table["plant.F[3]"][-1])
    out["final_weight_over_mu"] = float(table["plant.load_mass"][-1]) * g / mu
    t = np.asarray(table["time"], dtype=float)
    out["simulated_time"] = float(t[-1] - t[0])
    if wall_time is not None:
        out["wall_time"] = wall_time
        out["real_time_factor"] = out["simulated_time"] / wall_time if wall_time > 0 else math.inf
    return out


def format_summary(name: str, s: dict) -> str:
    lines = [f"{name}:",
             "  joint            " + "".join(f"{i:>9d}" for i in range(1, 5)),
             "  max |e| [deg]    " + "".join(f"{v:9.4f}" for v in s["max_error_deg"]),
             "  RMS |e| [deg]    " + "".join(f"{v:9.4f}" for v in s["rms_error_deg"]),
             f"  F1 + F2 at end   {s['final_grip_force']:.4f} N   (m g / mu = {s['final_weight_over_mu']:.4f} N, "
             f"{100 * (s['final_grip_force'] / s['final_weight_over_mu'] - 1):+.3f} %)"]
    if "wall_time" in s:
        lines.append(f"  wall time        {s['wall_time']:.2f} s for {s['simulated_time']:g} s simulated "
                     f"(real-time factor {s['real_time_factor']:.2f}; loading, initializing and "
                     f"stepping the FMUs)")
    return "\n".join(lines)
