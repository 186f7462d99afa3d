"""The guards of CI (issue 20, item 8): where no C compiler is found a test skips, but fails in CI,
as the tests of other external tools do; .ci/run sets CI itself."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

import twins
from external import skip_without_compiler

ROOT = Path(__file__).resolve().parents[2]
TESTS = ROOT / "tests"


@pytest.mark.parametrize("ci, outcome", [("1", pytest.fail.Exception), ("", pytest.skip.Exception)],
                         ids=["CI set: fails", "CI unset: skips"])
def test_a_missing_compiler_skips_but_fails_in_ci(ci, outcome, monkeypatch, tmp_path_factory):
    monkeypatch.setenv("CI", ci)
    monkeypatch.setattr("fmus.packaging.native.native_supported", lambda: True)
    with pytest.raises(outcome):
        skip_without_compiler("no C compiler here")
    monkeypatch.setattr(twins, "compile_twin", lambda source: None)   # the twins' compiler finds none
    import plant.native
    with pytest.raises(outcome):
        twins.compiled_twin(plant.native, tmp_path_factory)


def test_a_platform_that_builds_no_native_code_only_skips(monkeypatch):
    monkeypatch.setenv("CI", "1")
    monkeypatch.setattr("fmus.packaging.native.native_supported", lambda: False)
    with pytest.raises(pytest.skip.Exception):
        skip_without_compiler("not 64-bit Linux or Windows")


def test_no_test_skips_for_a_missing_compiler_without_failing_in_ci():
    """Every skip whose reason is a missing compiler goes through the CI-aware helpers."""
    bare = []
    for path in TESTS.rglob("*.py"):
        text = path.read_text()
        for match in re.finditer(r"pytest\.(skip|mark\.skipif)\((?:[^()]|\([^()]*\))*\)", text, re.S):
            if re.search(r"compiler", match.group(0), re.I):
                bare.append(f"{path.relative_to(ROOT)}: {match.group(0)[:80]}")
    assert bare == []


def test_ci_run_sets_ci_before_the_tests():
    script = (ROOT / ".ci" / "run").read_text()
    assert re.search(r'^export CI="\$\{CI:-[^}]+\}"$', script, re.M)
    assert script.index("export CI=") < re.search(r"^make test$", script, re.M).start()
    out = subprocess.run(["bash", "-c", re.sub(r"^make test$", 'echo "CI=$CI"', script, flags=re.M)],
                         capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"}, cwd=ROOT / ".ci", check=True)
    assert out.stdout.strip() == "CI=true"
