"""The study's figures, from its rows.

- ``heatmap_max_error.png`` (two or more grid factors of several values): the worst max |e|
  over the four joints, over the first two grid factors, one panel per controller on one
  colour scale, and MIMO-FSMC minus SMC; a cell that holds several runs (more grid factors,
  Monte Carlo samples) shows the worst of them, a cell with a run that did not end ok is
  crossed out and says how many did not.
- ``line_max_error.png`` (one grid factor): the same number against that factor, both
  controllers.
- ``distribution_max_error.png`` (two or more Monte Carlo samples): the distribution of max |e|
  per joint over the samples, both controllers on the same bins.

Each is titled with what the study varied. Drawn as the paper's figures are
(:mod:`orchestration.dualarm.figures`): on a Figure with the Agg canvas, never through pyplot.
"""
from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator

from ..figures import DPI, FIGSIZE
from ..figures.data import LABELS
from ..figures.draw import COLORS
from .design import Study
from .rows import JOINTS, max_error

__all__ = ["HEATMAP", "LINE", "DISTRIBUTION", "write_study_figures", "cells"]

HEATMAP, LINE, DISTRIBUTION = "heatmap_max_error.png", "line_max_error.png", "distribution_max_error.png"
_WORST = "worst max |e| over the four joints [deg]"


def _varied(study: Study) -> list:
    return [g for g in study.grid if len(g.values) > 1]


def _window(study: Study) -> str:
    return f", t >= {study.errors_from:g} s" if study.errors_from else ""


def _subtitle(study: Study) -> str:
    text = f"varied: {study.describe()}; stop {study.stop:g} s, step {study.step:g} s"
    return "\n".join(textwrap.wrap(text, 130))


def cells(rows: Sequence[Mapping], controller: str, axes: Sequence) -> tuple[np.ndarray, np.ndarray, int]:
    """Per cell of the grid factors ``axes`` (Grid objects; the last varies along the columns):
    the worst max |e| of the controller's ok runs (NaN where a run was not ok or none is),
    the number of runs that were not ok, and the most runs a cell holds."""
    shape = tuple(len(g.values) for g in axes)
    worst, bad, count = np.full(shape, np.nan), np.zeros(shape, dtype=int), np.zeros(shape, dtype=int)
    index = [{v: i for i, v in enumerate(g.values)} for g in axes]
    for row in rows:
        if row["controller"] != controller:
            continue
        try:
            at = tuple(ix[row[g.key]] for ix, g in zip(index, axes))
        except KeyError:  # a value of no grid point (a row of another study)
            continue
        count[at] += 1
        value = max_error(row)
        if row["status"] != "ok" or value is None:
            bad[at] += 1
        elif not bad[at]:
            worst[at] = value if np.isnan(worst[at]) else max(worst[at], value)
    worst[bad > 0] = np.nan
    return worst, bad, int(count.max(initial=0))


def _annotate(ax, image, values: np.ndarray, bad: np.ndarray, fmt: str) -> None:
    """Each cell's value (dark or light text, whichever reads on its colour); a cell with runs not
    ok is hatched with their count."""
    for (r, c), v in np.ndenumerate(values):
        if bad[r, c]:
            ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, fill=False, hatch="xx", edgecolor="0.6", lw=0,
                                   in_layout=False))
            ax.text(c, r, f"{bad[r, c]} not ok", ha="center", va="center", fontsize=8, color="0.1", in_layout=False,
                    bbox={"facecolor": "0.9", "edgecolor": "none", "pad": 1.5})
        elif np.isfinite(v) and values.size <= 144:
            red, green, blue, _ = image.cmap(image.norm(v))
            dark = 0.299 * red + 0.587 * green + 0.114 * blue > 0.55
            ax.text(c, r, format(v, fmt), ha="center", va="center", fontsize=8, color="k" if dark else "w",
                    in_layout=False)


def _heat_panel(ax, values, x, y, title, **imshow):
    image = ax.imshow(values, origin="lower", aspect="auto", **imshow)
    ax.set_xticks(range(len(x.values)), [f"{v:g}" for v in x.values])
    ax.set_yticks(range(len(y.values)), [f"{v:g}" for v in y.values])
    ax.set_xlabel(x.key)
    ax.set_ylabel(y.key)
    ax.set_title(title, fontsize=11)
    ax.set_facecolor("0.9")
    return image


def _heatmap(fig: Figure, rows, study: Study) -> None:
    y, x = _varied(study)[1], _varied(study)[0]
    data = {c: cells(rows, c, (y, x)) for c in study.controllers}
    most = max(n for _, _, n in data.values())
    finite = np.concatenate([v[np.isfinite(v)] for v, _, _ in data.values()])
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    panels = list(study.controllers) + (["diff"] if len(study.controllers) == 2 else [])
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    image = None
    for ax, controller in zip(axes, study.controllers):
        values, bad, _ = data[controller]
        image = _heat_panel(ax, values, x, y, LABELS[controller], cmap="viridis", vmin=lo, vmax=hi)
        _annotate(ax, image, values, bad, ".3g")
    fig.colorbar(image, ax=list(axes[:len(study.controllers)]), label=_WORST, shrink=0.9)
    if "diff" in panels:
        diff = data["fsmc"][0] - data["smc"][0]
        bad = data["fsmc"][1] + data["smc"][1]
        span = float(np.nanmax(np.abs(diff))) if np.isfinite(diff).any() else 1.0
        norm = TwoSlopeNorm(0.0, -span or -1.0, span or 1.0)
        image = _heat_panel(axes[-1], diff, x, y, "MIMO-FSMC minus SMC", cmap="RdBu_r", norm=norm)
        _annotate(axes[-1], image, diff, bad, "+.3g")
        fig.colorbar(image, ax=axes[-1], label="difference [deg] (< 0: MIMO-FSMC better)", shrink=0.9)
    worst_of = f"; a cell: the worst of its {most} runs" if most > 1 else ""
    fig.suptitle(f"{_WORST.capitalize()}{_window(study)}{worst_of}\n{_subtitle(study)}", fontsize=11)


def _line(fig: Figure, rows, study: Study) -> None:
    x = _varied(study)[0]
    ax = fig.subplots()
    for controller in study.controllers:
        values, bad, _ = cells(rows, controller, (x,))
        ax.plot(x.values, values, "o-", color=COLORS[controller], label=LABELS[controller])
        for v, n in zip(x.values, bad):
            if n:
                ax.axvline(v, color=COLORS[controller], ls=":", lw=1)
    ax.set_xlabel(x.key)
    ax.set_ylabel(_WORST)
    ax.grid(True, alpha=0.4)
    ax.legend(title="dotted: a run not ok")
    fig.suptitle(f"{_WORST.capitalize()}{_window(study)}\n{_subtitle(study)}", fontsize=11)


def _distribution(fig: Figure, rows, study: Study) -> None:
    ok = [r for r in rows if r["status"] == "ok" and max_error(r) is not None]
    axes = fig.subplots(2, 2)
    for i, ax in zip(JOINTS, axes.flat):
        column = f"max_e{i}_deg"
        every = np.array([r[column] for r in ok], dtype=float)
        bins = np.histogram_bin_edges(every, bins=min(40, max(10, 2 * int(np.sqrt(every.size))))) if every.size else 10
        for controller in study.controllers:
            values = np.array([r[column] for r in ok if r["controller"] == controller], dtype=float)
            if not values.size:
                continue
            label = (f"{LABELS[controller]}: median {np.median(values):.3g}, "
                     f"95th percentile {np.percentile(values, 95):.3g}")
            ax.hist(values, bins=bins, histtype="stepfilled", alpha=0.45, color=COLORS[controller], label=label)
        ax.set_xlabel(f"max |e{i}| [deg]")
        ax.xaxis.set_major_locator(MaxNLocator(6))
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylabel("runs")
        ax.set_title(f"joint {i}", fontsize=10)
        ax.grid(True, alpha=0.4)
        ax.legend(fontsize=8)
    not_ok = len(rows) - len(ok)
    dropped = f" ({not_ok} runs not ok left out)" if not_ok else ""
    fig.suptitle(f"Max |e| per joint over {study.samples} Monte Carlo samples{_window(study)}{dropped}\n"
                 f"{_subtitle(study)}",
                 fontsize=11)


def write_study_figures(rows: Sequence[Mapping], study: Study, out_dir: str | Path) -> list[Path]:
    """Draw the figures the study's design allows (module doc) from its ``rows``; the paths written."""
    drawings = []
    if len(_varied(study)) >= 2:
        drawings.append((HEATMAP, _heatmap, (6.0 * (len(study.controllers) + (len(study.controllers) == 2)), 5.0)))
    elif len(_varied(study)) == 1:
        drawings.append((LINE, _line, FIGSIZE))
    if study.samples >= 2:
        drawings.append((DISTRIBUTION, _distribution, FIGSIZE))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, draw, size in drawings:
        fig = Figure(figsize=size, dpi=DPI, layout="constrained")
        FigureCanvasAgg(fig)
        draw(fig, rows, study)
        path = out_dir / name
        fig.savefig(path, dpi=DPI)
        fig.clear()
        written.append(path)
    return written
