"""Build the project's three FMUs: DualArmPlant, MimoFsmcController, LoadTrajectory."""
from __future__ import annotations

import importlib.metadata
import logging
from pathlib import Path

from .builder import build_fmu

log = logging.getLogger(__name__)

_ROOT = Path(__file__).resolve().parents[1]
#: The FMUs, as (module of the adapter, project packages it embeds).
FMUS = {
    "DualArmPlant": ("fmus.plant_fmu", ("plant",)),
    "MimoFsmcController": ("fmus.controller_fmu", ("plant", "controller")),
    "LoadTrajectory": ("fmus.trajectory_fmu", ("plant", "controller")),
}


def runtime_requirements() -> list[str]:
    """What the embedded code imports at run time (numpy), pinned to the build's version."""
    return [f"numpy=={importlib.metadata.version('numpy')}"]


def build_all(out_dir: str | Path, names=None) -> dict[str, Path]:
    """Build the FMUs (all, or those in ``names``) into ``out_dir``; returns name -> path."""
    out_dir = Path(out_dir)
    names = list(FMUS) if names is None else list(names)
    unknown = [n for n in names if n not in FMUS]
    if unknown:
        raise ValueError(f"unknown FMU(s) {unknown}; the project builds {list(FMUS)}")
    built = {}
    for name in names:
        module, packages = FMUS[name]
        slave = _ROOT / (module.replace(".", "/") + ".py")
        built[name] = build_fmu(slave, out_dir, packages=[_ROOT / p for p in packages],
                                requirements=runtime_requirements())
        log.info("built %s", built[name])
    return built
