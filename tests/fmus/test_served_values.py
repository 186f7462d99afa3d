"""The shim answers getters and free inputs' setters from the slave's values, without Python."""
from __future__ import annotations

import functools
import math

import pytest

from fmi_harness import ERROR, HERE, OK, Instance, status_of, temporary_folder
from external import skip_without_compiler
from fmus.packaging.builder import build_fmu
from fmus.packaging.native import compiler, native_supported


@functools.lru_cache(maxsize=None)
def probe(status_shim: bool):
    return build_fmu(HERE / "probe_slave.py", temporary_folder("fmus_probe_"), status_shim=status_shim)


def _counts(fmu: Instance) -> tuple[int, int]:
    return fmu.get("python_gets"), fmu.get("python_sets")


@pytest.fixture
def shim_fmu():
    if not native_supported() or compiler() is None:
        skip_without_compiler("no C compiler: no shim, every call goes to Python")
    fmu = Instance(probe(True)).start()
    yield fmu
    fmu.close()


def test_fresh_outputs_and_free_inputs_never_enter_python(shim_fmu):
    fmu = shim_fmu
    for _ in range(5):
        assert fmu.get("y") == 0.0
    assert _counts(fmu) == (0, 0)
    fmu.set("u", 3.0)                 # a free input: stored by the shim, the outputs now stale
    assert fmu.get("y") == 6.0        # stale: Python computes it (a first read of the counters
    assert fmu.get("y") == 6.0        # would have done it, uncounted) ... once
    assert _counts(fmu) == (1, 0)
    fmu.step(1e-3)
    assert fmu.get("y") == 6.0 and _counts(fmu) == (1, 0)


def test_what_needs_a_check_still_goes_to_python_and_fails_as_before(shim_fmu):
    fmu = shim_fmu
    assert status_of(fmu.fmu.setReal, [fmu.vr("u")], [math.nan]) == ERROR
    assert "u" in fmu.log_text() and _counts(fmu) == (0, 1)
    assert status_of(fmu.fmu.getReal, [999]) == ERROR          # no such variable: Python says so
    assert "999" in fmu.log_text() and _counts(fmu)[0] == 1
    assert status_of(fmu.fmu.setReal, [fmu.vr("y")], [1.0]) == ERROR   # an output is no input
    assert fmu.get("y") == 0.0        # the refused values changed nothing


def test_after_terminate_a_set_is_refused_by_python(shim_fmu):
    fmu = shim_fmu
    fmu.fmu.terminate()
    assert status_of(fmu.fmu.setReal, [fmu.vr("u")], [1.0]) == ERROR
    assert "after fmi2Terminate" in fmu.log_text()
    fmu.fmu.reset()                   # a new Python slave: its values are served again
    fmu.start()
    fmu.set("u", 2.0)
    assert fmu.get("y") == 4.0 and fmu.get("y") == 4.0
    assert _counts(fmu) == (1, 0)


def test_without_the_shim_every_call_goes_to_python():
    fmu = Instance(probe(False)).start()
    fmu.set("u", 3.0)
    assert fmu.get("y") == 6.0 and fmu.get("y") == 6.0
    assert _counts(fmu) == (2, 1)
    assert status_of(fmu.fmu.setReal, [fmu.vr("u")], [1.0]) == OK
    fmu.close()
