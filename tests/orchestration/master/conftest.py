"""Fixtures of the master's tests: the C FMU, compiled once per session."""

import pytest
from external import require_or_skip
from tiny_fmus.c_fmu import build_c_fmu, c_compiler


@pytest.fixture(scope="session")
def c_fmus(tmp_path_factory):
    """TinyLinear (tests/tiny_fmus/c) with its dependencies declared ("deps") and without ("no_deps")."""
    if c_compiler() is None:
        require_or_skip("no C compiler found (install gcc or set CC) to build the C FMU")
    dest = tmp_path_factory.mktemp("c_fmus")
    return {"deps": build_c_fmu(dest), "no_deps": build_c_fmu(dest, "TinyLinearNoDeps", declare_dependencies=False)}
