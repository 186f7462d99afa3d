"""Command-line options that several ``dualarm`` commands share (``simulate``, ``export-ssp``,
``study``): which of the four kinds of FMUs they run."""
from __future__ import annotations

import argparse

from fmus.packaging.names import RUNTIMES

__all__ = ["add_fmu_kind_arguments"]


def add_fmu_kind_arguments(p: argparse.ArgumentParser) -> None:
    """``--fmi 2|3`` and ``--runtime python|c``: the FMUs a command builds or takes from ``--fmus``."""
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="the FMI 2.0 FMUs (the default) or the FMI 3.0 ones")
    p.add_argument("--runtime", choices=RUNTIMES, default="python",
                   help="python: the pythonfmu FMUs (NAME.fmu, NAME-fmi3.fmu; the default); c: the standalone "
                        "FMUs, C only (NAME-c.fmu, NAME-c-fmi3.fmu); both give the same numbers")
