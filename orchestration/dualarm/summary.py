"""The summary printed after a run: tracking errors, the grip force balance, speed."""
from __future__ import annotations

import math

import numpy as np

from plant.parameters import PlantParameters

__all__ = ["summarize", "format_summary", "grip_failure"]


def summarize(result: np.ndarray, plant: PlantParameters, wall_time: float | None = None,
              stopped_before: float | None = None) -> dict:
    """Max and RMS |e| per joint [deg], the final F1 + F2 against m g / mu, speed.

    ``result`` is a run's structured array (``controller.e[i]``, ``plant.F[1]``, ...); ``plant``
    the parameters the run used (mu and g of m g / mu). The force balance is compared only if
    the load is held at the end (``final_grip_force`` is None otherwise). ``stopped_before``: the
    stop time of a run that failed or was interrupted before it (its result is partial).
    """
    out: dict = {"max_error_deg": [], "rms_error_deg": []}
    for i in range(1, 5):
        e = np.abs(np.asarray(result[f"controller.e[{i}]"], dtype=float))
        out["max_error_deg"].append(math.degrees(float(e.max())))
        out["rms_error_deg"].append(math.degrees(float(np.sqrt(np.mean(e ** 2)))))
    held = bool(result["trajectory.grip"][-1])
    out["final_grip_force"] = float(result["plant.F[1]"][-1] + result["plant.F[3]"][-1]) if held else None
    out["final_weight_over_mu"] = float(result["plant.load_mass"][-1]) * plant.g / plant.mu if held else None
    out["mu"], out["g"] = plant.mu, plant.g
    t = np.asarray(result["time"], dtype=float)
    out["simulated_time"] = float(t[-1] - t[0])
    out["end_time"] = float(t[-1])
    out["stopped_before"] = stopped_before
    if wall_time is not None:
        out["wall_time"] = wall_time
        out["real_time_factor"] = out["simulated_time"] / wall_time if wall_time > 0 else math.inf
    return out


def format_summary(name: str, s: dict) -> str:
    partial = s.get("stopped_before") is not None
    lines = [f"{name}:" + (f" PARTIAL: the run ended at t = {s['end_time']:g} s, before its stop at "
                           f"{s['stopped_before']:g} s" if partial else ""),
             "  joint            " + "".join(f"{i:>9d}" for i in range(1, 5)),
             "  max |e| [deg]    " + "".join(f"{v:9.4f}" for v in s["max_error_deg"]),
             "  RMS |e| [deg]    " + "".join(f"{v:9.4f}" for v in s["rms_error_deg"])]
    if s["final_grip_force"] is None:
        lines.append(f"  F1 + F2 at end   the load is not held at t = {s['end_time']:g} s "
                     f"(no force balance to compare with m g / mu)")
    else:
        force, weight = s["final_grip_force"], s["final_weight_over_mu"]
        lines.append(f"  F1 + F2 at end   {force:.4f} N   (m g / mu = {weight:.4f} N with mu = {s['mu']:g}, "
                     f"g = {s['g']:g} m/s2, {100 * (force / weight - 1):+.3f} %)")
    if "wall_time" in s:
        lines.append(f"  wall time        {s['wall_time']:.2f} s for {s['simulated_time']:g} s simulated "
                     f"(real-time factor {s['real_time_factor']:.2f}; loading, initializing and "
                     f"stepping the FMUs)")
    return "\n".join(lines)


def grip_failure(exc: BaseException, plant: PlantParameters, t: float) -> str | None:
    """The physical reading of a run that failed as the plant's force solve did not converge
    (``ForceSolveError``, in the plant's message or the FMU's): the grip cannot hold the load,
    and the friction force that holding it takes, m g / mu; None for any other failure."""
    if "ForceSolveError" not in str(exc) and type(exc).__name__ != "ForceSolveError":
        return None
    mass = plant.load_mass(t)
    return (f"the grip cannot hold the load: holding m = {mass:g} kg by friction with mu = {plant.mu:g} takes a grip "
            f"force F1 + F2 >= m g / mu = {mass * plant.g / plant.mu:.1f} N (more while the load accelerates), "
            f"and at t = {t:g} s the arms reach no force balance that gives it (the plant's interaction-force "
            "equations have no solution)")
