"""Fixtures of the standalone runtime's tests: the test lag's FMUs of both runtimes and both FMI
versions, built once per session, and wine with a prefix of its own."""
from __future__ import annotations

import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from ctools import HERE, Wine

#: The test adapters (lag_fmu.py) and the FMI versions their FMUs are built for.
ADAPTERS = {"TinyLag": (2, 3), "TinyHeld": (2, 3), "TinySource": (2, 3)}


@pytest.fixture(scope="session")
def wine(tmp_path_factory) -> Wine:
    """wine64 with a temporary prefix (created at its first run) for the whole session."""
    return Wine(tmp_path_factory.mktemp("wineprefix"))


@pytest.fixture(scope="session")
def lag_fmus(tmp_path_factory) -> dict[tuple[str, str, int], Path]:
    """(adapter, runtime, fmi) -> the .fmu of every test adapter in both runtimes and versions."""
    from fmus.packaging.builder import build_fmu
    from fmus.packaging.standalone import build_standalone_fmu

    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    import lag_fmu

    out = tmp_path_factory.mktemp("lag_fmus")
    jobs = [(name, fmi) for name, versions in ADAPTERS.items() for fmi in versions]
    # the standalone builds two at a time (their compilers), before the pythonfmu builds: those
    # import the library in isolation, from staged copies in sys.modules, which the standalone
    # build reads (the rules' checks)
    with ThreadPoolExecutor(max_workers=2) as pool:
        built = dict(zip([(name, "c", fmi) for name, fmi in jobs],
                         pool.map(lambda job: build_standalone_fmu(getattr(lag_fmu, job[0]), out, job[1]), jobs)))
    built.update({(name, "python", fmi): build_fmu(getattr(lag_fmu, name), out, packages=[HERE / "lagmodel"], fmi=fmi)
                  for name, fmi in jobs})
    return built
