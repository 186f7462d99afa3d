"""Fixtures of the standalone runtime's tests: the FMUs of both runtimes and both FMI versions (the
test lag's and the project's), built once per session, and wine with a prefix of its own."""
from __future__ import annotations

import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from ctools import HERE, Wine
from standalone_cases import ADAPTERS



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


@pytest.fixture(scope="session")
def fmus_of_both_runtimes(request):
    """``pair(name, fmi)``: (the pythonfmu FMU, the standalone FMU) of a test adapter or a project FMU."""

    def pair(name: str, fmi: int) -> tuple[Path, Path]:
        if name in ADAPTERS:
            built = request.getfixturevalue("lag_fmus")
            return built[name, "python", fmi], built[name, "c", fmi]
        python = (Path(request.getfixturevalue("fmu_dir")) / f"{name}.fmu" if fmi == 2 else
                  request.getfixturevalue("fmi3_fmus")[name])
        return python, request.getfixturevalue("standalone_fmus")[name, fmi]

    return pair
