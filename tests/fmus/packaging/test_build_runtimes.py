"""build_all's runtimes and ``dualarm build --runtime``: which FMUs are built, and the refusals.

The builds themselves are tested where their FMUs are (tests/fmus/standalone for the standalone
runtime); here the command line's choices reach build_all, and a build that cannot be made says
why before anything is written.
"""
from __future__ import annotations

import pytest

from fmus.packaging import build_all, project
from fmus.packaging import standalone as standalone_build
from fmus.packaging.native import WINDOWS
from orchestration.dualarm import cli


@pytest.mark.parametrize("runtime,fmi,expected", [
    ("python", "2", [("python", 2)]), ("c", "3", [("c", 3)]),
    ("both", "both", [("python", 2), ("python", 3), ("c", 2), ("c", 3)]),
])
def test_dualarm_build_builds_the_runtimes_and_versions_asked_for(runtime, fmi, expected, monkeypatch, tmp_path,
                                                                  capsys):
    calls = []

    def recorded(out, names=None, native=True, fmi=2, runtime="python"):
        calls.append((runtime, fmi))
        return {"DualArmPlant": tmp_path / f"{runtime}{fmi}.fmu"}

    monkeypatch.setattr(cli, "build_all", recorded)
    assert cli.main(["build", "--runtime", runtime, "--fmi", fmi, "--out", str(tmp_path)]) == 0
    assert calls == expected
    assert capsys.readouterr().out.count("built ") == len(expected)


def test_the_default_runtime_is_python():
    assert cli.build_parser().parse_args(["build"]).runtime == "python"


def test_build_all_refuses_an_unknown_runtime(tmp_path):
    with pytest.raises(ValueError, match="runtime must be one of \\('python', 'c'\\), got 'java'"):
        build_all(tmp_path, runtime="java")


def test_build_all_builds_the_standalone_fmus_of_the_adapter_classes(monkeypatch, tmp_path):
    built = []
    monkeypatch.setattr(project, "build_standalone_fmu",
                        lambda cls, out, fmi: built.append((cls.__name__, cls.__module__, fmi)) or tmp_path)
    build_all(tmp_path, runtime="c", fmi=3)
    assert built == [(name, module, 3) for name, module in project.FMUS.items()]


def test_without_the_windows_compiler_dualarm_build_runtime_c_says_which_package_to_install(monkeypatch, tmp_path,
                                                                                            capsys):
    original = type(WINDOWS).compiler
    monkeypatch.setattr(type(WINDOWS), "compiler", lambda self: None if self is WINDOWS else original(self))
    assert cli.main(["build", "--runtime", "c", "--out", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err
    assert "dualarm build: error:" in error and standalone_build.COMPILER_PACKAGES["windows"] in error
    assert not list((tmp_path / "out").glob("*.fmu"))
