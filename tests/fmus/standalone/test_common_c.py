"""fmus/c/common: the registry of handles and the platform layer, on Linux and (mingw, wine) Windows."""
from __future__ import annotations

import pytest

from ctools import HERE, ROOT, compile_c, run, tool

COMMON = ROOT / "fmus" / "c" / "common"


@pytest.fixture(scope="module")
def registry_check(tmp_path_factory):
    out = tmp_path_factory.mktemp("registry")
    return out, [HERE / "c" / "registry_check.c", COMMON / "registry.c"]


def test_handles_are_checked_reused_and_thread_safe_on_linux(registry_check):
    out, sources = registry_check
    program = compile_c(out / "registry_check", sources, libraries=["-lpthread"])
    result = run([program])
    assert result.returncode == 0 and result.stdout == "ok\n", result.stdout + result.stderr


def test_handles_are_checked_reused_and_thread_safe_on_windows_without_winpthread(registry_check, wine):
    out, sources = registry_check
    program = compile_c(out / "registry_check.exe", sources, windows=True)
    imports = run([tool("x86_64-w64-mingw32-objdump"), "-p", program]).stdout
    dlls = sorted({line.split()[-1].lower() for line in imports.splitlines() if "DLL Name" in line})
    assert dlls == ["kernel32.dll", "msvcrt.dll"]   # the SRWLOCK, no winpthread
    result = wine.run([program])
    assert result.returncode == 0 and result.stdout.replace("\r\n", "\n") == "ok\n", result.stdout + result.stderr
