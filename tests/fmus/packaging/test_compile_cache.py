"""fmus.packaging.compile_cache: a library compiled before is taken from the cache, byte for byte,
and anything that could change its bytes compiles it again."""
import subprocess

import pytest

from external import skip_without_compiler
from fmus.packaging import native

SOURCE = b"int answer(void) { return 42; }\n"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    if native.LINUX.compiler() is None:
        skip_without_compiler("no C compiler found (install gcc or set CC)")
    folder = tmp_path / "cache"
    monkeypatch.setenv("FMUS_BUILD_CACHE", str(folder))
    return folder


@pytest.fixture
def compiler_runs(monkeypatch):
    """The compilations subprocess.run started (not the cache's ``--version`` questions)."""
    runs, real = [], subprocess.run

    def counting(command, *args, **kwargs):
        if "-o" in command:
            runs.append(command)
        return real(command, *args, **kwargs)

    monkeypatch.setattr(native.subprocess, "run", counting)
    return runs


def test_a_library_compiled_before_is_taken_from_the_cache_byte_for_byte(cache, compiler_runs):
    first = native.compile_library({"a.c": SOURCE})
    again = native.compile_library({"a.c": SOURCE})
    assert first == again and len(compiler_runs) == 1
    assert [p.read_bytes() for p in cache.iterdir()] == [first]


@pytest.mark.parametrize("change", ["source", "name", "define", "target"])
def test_what_could_change_the_bytes_compiles_again(cache, compiler_runs, change):
    native.compile_library({"a.c": SOURCE})
    files = {"a.c": SOURCE + b"int other(void) { return 1; }\n"} if change == "source" else \
        {"b.c": SOURCE} if change == "name" else {"a.c": SOURCE}
    defines = ("-DX=1",) if change == "define" else ()
    target = native.WINDOWS if change == "target" else native.LINUX
    if target.compiler() is None:
        skip_without_compiler("no mingw-w64 compiler (scripts/system-deps.sh installs it)")
    native.compile_library(files, defines=defines, target=target)
    assert len(compiler_runs) == 2


def test_off_compiles_every_time_and_keeps_nothing(tmp_path, monkeypatch, compiler_runs):
    if native.LINUX.compiler() is None:
        skip_without_compiler("no C compiler found (install gcc or set CC)")
    monkeypatch.setenv("FMUS_BUILD_CACHE", "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert native.compile_library({"a.c": SOURCE}) == native.compile_library({"a.c": SOURCE})
    assert len(compiler_runs) == 2 and list(tmp_path.iterdir()) == []


def test_a_failed_compilation_is_not_kept(cache, compiler_runs):
    with pytest.raises(RuntimeError, match="failed"):
        native.compile_library({"a.c": b"this is not C\n"})
    assert not cache.exists() or list(cache.iterdir()) == []


def test_an_unwritable_cache_is_passed_over(tmp_path, monkeypatch, compiler_runs):
    if native.LINUX.compiler() is None:
        skip_without_compiler("no C compiler found (install gcc or set CC)")
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("FMUS_BUILD_CACHE", str(blocker / "cache"))
    assert native.compile_library({"a.c": SOURCE}) == native.compile_library({"a.c": SOURCE})
    assert len(compiler_runs) == 2
