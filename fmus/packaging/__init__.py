"""The build side of ``fmus`` (never embedded into an FMU).

======================  =====================================================================
``builder``             :func:`build_fmu`: one FMU from an adapter class, with exactly the modules
                        it imports
``project``             :func:`build_all`: the project's three FMUs
``loader``              the FMU's loader module, copied verbatim into each FMU
``archive``             the reproducible zip writer
``shim``                the native entry point of each FMU (its C: fmus/c/shim/), compiled at build
``docs``                the generated part of docs/fmus.md
======================  =====================================================================
"""
from .builder import build_fmu
from .project import FMUS, build_all

__all__ = ["build_fmu", "build_all", "FMUS"]
