"""The project's three FMUs: DualArmPlant, MimoFsmcController, LoadTrajectory.

Each is an adapter module of ``fmus`` over the libraries ``plant`` and ``controller``; the
pythonfmu builder embeds, of those, exactly the modules the adapter imports, the standalone
builder compiles the model's C the adapter declares (``c_model``). The adapters are named here,
not imported: the build side never imports the physics or the control law itself (a standalone
build reads the adapter class by its module's name, as fmus.packaging.docs does).
"""
from __future__ import annotations

import importlib
import logging
from pathlib import Path

from .builder import build_fmu
from .names import RUNTIMES
from .standalone import build_standalone_fmu

__all__ = ["FMUS", "LIBRARIES", "adapter_path", "adapter_class", "build_all"]

log = logging.getLogger(__name__)

_ROOT = Path(__file__).resolve().parents[2]
#: Model identifier -> the module of its adapter.
FMUS = {
    "DualArmPlant": "fmus.plant_fmu",
    "MimoFsmcController": "fmus.controller_fmu",
    "LoadTrajectory": "fmus.trajectory_fmu",
}
#: The packages the adapters may import from (besides ``fmus`` itself).
LIBRARIES = ("plant", "controller")


def adapter_path(name: str) -> Path:
    """The source file of the adapter of the FMU ``name``."""
    return _ROOT / (FMUS[name].replace(".", "/") + ".py")


def adapter_class(name: str) -> type:
    """The adapter class of the FMU ``name``, imported by its module's name."""
    return getattr(importlib.import_module(FMUS[name]), name)


def build_all(out_dir: str | Path, names=None, native: bool = True, fmi: int = 2,
              runtime: str = "python") -> dict[str, Path]:
    """Build the FMUs (all, or those in ``names``) into ``out_dir``; returns name -> path.

    ``runtime="python"`` (default): the pythonfmu FMUs; ``native=False`` builds them without their
    compiled twins (pure Python, see :mod:`fmus.packaging.native`). ``runtime="c"``: the standalone
    FMUs (:mod:`fmus.packaging.standalone`; ``native`` does not apply). ``fmi=3`` builds the FMI 3.0
    FMUs. The file names: :func:`~fmus.packaging.names.fmu_file_name`."""
    out_dir = Path(out_dir)
    names = list(FMUS) if names is None else list(names)
    unknown = [n for n in names if n not in FMUS]
    if unknown:
        raise ValueError(f"unknown FMU(s) {unknown}; the project builds {list(FMUS)}")
    if runtime not in RUNTIMES:
        raise ValueError(f"runtime must be one of {RUNTIMES}, got {runtime!r}")
    built = {}
    for name in names:
        if runtime == "c":
            built[name] = build_standalone_fmu(adapter_class(name), out_dir, fmi=fmi)
        else:
            built[name] = build_fmu(adapter_path(name), out_dir, packages=[_ROOT / p for p in LIBRARIES],
                                     native=native, fmi=fmi)
        log.debug("built %s", built[name])   # the command line says it (dualarm build)
    return built
