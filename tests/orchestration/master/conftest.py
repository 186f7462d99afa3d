"""Fixtures of the master's tests: the C FMU, compiled once per session."""

import os

import pytest
from tiny_fmus.c_fmu import build_c_fmu, c_compiler


@pytest.fixture(scope="session")
def c_fmus(tmp_path_factory):
    """TinyLinear (tests/tiny_fmus/c) with its dependencies declared ("deps") and without ("no_deps")."""
    if c_compiler() is None:
        if os.environ.get("CI"):
            pytest.fail("no C compiler found, and CI is set: install gcc (or set CC) to test the C FMU")
        pytest.skip("no C compiler found (install gcc or set CC) to build the C FMU")
    dest = tmp_path_factory.mktemp("c_fmus")
    return {"deps": build_c_fmu(dest), "no_deps": build_c_fmu(dest, "TinyLinearNoDeps", declare_dependencies=False)}
