"""The file names of the FMUs, in one place: the four kinds of one model sit in one folder.

================================  ==========  ===========================================
file                              FMI         runtime
================================  ==========  ===========================================
``NAME.fmu``                      2.0         python (pythonfmu: the build's Python runs it)
``NAME-fmi3.fmu``                 3.0         python
``NAME-c.fmu``                    2.0         c (standalone: C only, Linux and Windows)
``NAME-c-fmi3.fmu``               3.0         c
================================  ==========  ===========================================

The modelIdentifier stays NAME in all four (the binaries are ``NAME.so`` and ``NAME.dll``).
"""
from __future__ import annotations

__all__ = ["RUNTIMES", "FMI_VERSIONS", "fmu_file_name"]

#: The runtimes an FMU is built for: pythonfmu's ("python") and the standalone C layer's ("c").
RUNTIMES = ("python", "c")
FMI_VERSIONS = (2, 3)


def fmu_file_name(model_identifier: str, fmi: int = 2, runtime: str = "python") -> str:
    """The file name of the FMU of ``model_identifier`` for FMI ``fmi`` and ``runtime`` (see the table)."""
    if fmi not in FMI_VERSIONS:
        raise ValueError(f"fmi must be 2 or 3, got {fmi!r}")
    if runtime not in RUNTIMES:
        raise ValueError(f"runtime must be one of {RUNTIMES}, got {runtime!r}")
    return f"{model_identifier}{'-c' if runtime == 'c' else ''}{'-fmi3' if fmi == 3 else ''}.fmu"
