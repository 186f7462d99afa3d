"""The FMUs the standalone runtime's tests hold to the pythonfmu FMUs: the test adapters and the
project's, and the FMI versions of each (a module, not the conftest: test modules import it)."""

#: The test adapters (lag_fmu.py) and the FMI versions their FMUs are built for.
ADAPTERS = {"TinyLag": (2, 3), "TinyHeld": (2, 3), "TinySource": (2, 3)}
#: The project's FMUs (fmus.packaging.project.FMUS), both versions.
PROJECT = {"DualArmPlant": (2, 3), "MimoFsmcController": (2, 3), "LoadTrajectory": (2, 3)}
#: Every (FMU, FMI version) the tests hold both runtimes to.
CASES = [(name, fmi) for adapters in (ADAPTERS, PROJECT) for name, versions in adapters.items() for fmi in versions]
