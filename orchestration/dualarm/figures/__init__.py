"""The paper's result figures (Figs. 5-12) as PNG files: the numbers from :mod:`.data`, the
drawing in :mod:`.draw`.

:func:`write_figures` takes one result per controller (``"fsmc"``, ``"smc"``). Figures that show
one controller use the MIMO-FSMC result if there is one, else the SMC's; Fig. 8 overlays both
when both are given, and Fig. 11 adds the SMC's fixed lambda and Gamma.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from . import data, draw
from .data import REQUIRED, FigureParameters

__all__ = ["write_figures", "FigureParameters", "FIGSIZE", "DPI", "NAMES"]

FIGSIZE = (10.0, 6.0)  # inches
DPI = 120
NAMES = tuple(REQUIRED)


def write_figures(results: Mapping[str, np.ndarray], out_dir: str | Path, prefix: str = "", *,
                  params: FigureParameters = FigureParameters()) -> list[Path]:
    """Write the paper's Figs. 5-12 as PNG files.

    Parameters
    ----------
    results
        ``{"fsmc": result, "smc": result}`` (structured arrays); either or both may be given.
    out_dir
        Folder for the PNG files (created if missing).
    prefix
        Put in front of every file name, e.g. ``"cosim-"``.
    params
        The run's constants the results do not carry (:meth:`FigureParameters.from_plant`).

    Returns
    -------
    list of Path
        The written files, in figure order (``fig05_load_and_noise.png`` ... ``fig12_lyapunov.png``).

    Raises
    ------
    ValueError
        No result, an unknown controller name, a missing column (the message names the column,
        the controller and the figure) or fewer than two rows. Everything is checked before any
        file is written.
    """
    results = data.check_results(results)
    main = "fsmc" if "fsmc" in results else "smc"
    used = {name: {main: results[main]} for name in NAMES}
    used["fig08_tracking_errors"] = dict(results)
    smc = results.get("smc") if main == "fsmc" else None
    if smc is not None and all(c in smc.dtype.names for c in REQUIRED["fig11_lambda_gamma"]):
        used["fig11_lambda_gamma"]["smc"] = smc
    for name, by_controller in used.items():
        for controller, result in by_controller.items():
            data.check_columns(result, REQUIRED[name], name, controller)

    result = results[main]
    events = data.events(result)
    drawings = {
        "fig05_load_and_noise": lambda fig: draw.load_and_noise(fig, data.load_and_noise(result), events, main),
        "fig06_tip_paths": lambda fig: draw.tip_paths(fig, data.tip_paths(result, params), params.load_depth, main),
        "fig07_angles": lambda fig: draw.angles(fig, data.angles(result), events, main),
        "fig08_tracking_errors": lambda fig: draw.tracking_errors(fig, data.tracking_errors(results), events),
        "fig09_forces": lambda fig: draw.forces(fig, data.forces(result, params), events, main),
        "fig10_torques": lambda fig: draw.torques(fig, data.torques(result), events, main),
        "fig11_lambda_gamma": lambda fig: draw.gains(fig, data.gains(result, used["fig11_lambda_gamma"].get("smc")),
                                                     events, main),
        "fig12_lyapunov": lambda fig: draw.lyapunov(fig, data.lyapunov(result), events, main),
    }
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name in NAMES:
        fig = Figure(figsize=FIGSIZE, dpi=DPI, layout="constrained")
        FigureCanvasAgg(fig)
        drawings[name](fig)
        path = out_dir / f"{prefix}{name}.png"
        fig.savefig(path, dpi=DPI)
        fig.clear()  # the figure is not registered anywhere; drop its artists now
        written.append(path)
    return written
