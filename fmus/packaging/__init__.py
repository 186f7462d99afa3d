"""The build side of ``fmus`` (never embedded into an FMU).

======================  =====================================================================
``builder``             :func:`build_fmu`: one pythonfmu FMU from an adapter class, with exactly
                        the modules it imports
``standalone``          :func:`build_standalone_fmu`: one standalone FMU (C only, Linux and
                        Windows binaries, its sources) from an adapter class with a C model
``c_table``             a standalone FMU's FmuTable, generated from the adapter class
``project``             :func:`build_all`: the project's three FMUs, either runtime
``names``               :func:`fmu_file_name`: the file names of the four kinds
``native``              the compile helpers (the twins, the shim, the standalone binaries)
``loader``              the FMU's loader module, copied verbatim into each FMU
``archive``             the reproducible zip writer
``shim``                the native entry point of each FMU (its C: fmus/c/shim/), compiled at build
``docs``                the generated part of docs/fmus.md
======================  =====================================================================
"""
from .builder import build_fmu
from .project import FMUS, build_all

__all__ = ["build_fmu", "build_all", "FMUS"]
