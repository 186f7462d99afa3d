"""What the suite did not check (issue 20, item 8): the step schedule is built from the steps'
dependencies (ModelStructure/Outputs), not from the initialization's (InitialUnknowns), and the
timing report takes the timing's own cost out of the master's time."""
from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestration.master import Execution, TimeSeriesRecorder, TimingReport
from orchestration.master import compiled as compiled_module
from orchestration.master import execution as execution_module
from orchestration.master.timing import cost_per_call
from tiny_fmus import build_tiny_fmus, chain

H = 0.1


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return build_tiny_fmus(tmp_path_factory.mktemp("tiny_fmus_schedules"))


def gain_without_initial_feedthrough(gain: Path, dest: Path) -> Path:
    """TinyGain whose InitialUnknowns say y depends on no input (its Outputs: y on u, sign, enable),
    so the two schedules differ: in steps g.y is read after g.u is set, in initialization before."""
    with zipfile.ZipFile(gain) as source:
        entries = {info.filename: source.read(info) for info in source.infolist()}
    xml = entries["modelDescription.xml"].decode()
    head, initial, tail = re.split(r"(<InitialUnknowns>.*?</InitialUnknowns>)", xml, flags=re.S)
    y = re.search(r'<ScalarVariable name="y"', xml)
    index = xml[:y.start()].count("<ScalarVariable") + 1
    initial = re.sub(rf'(<Unknown index="{index}") dependencies="[^"]*"', r'\1 dependencies=""', initial)
    assert f'<Unknown index="{index}" dependencies=""' in initial
    entries["modelDescription.xml"] = (head + initial + tail).encode()
    dest.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as target:
        for name, data in entries.items():
            target.writestr(name, data)
    return dest


def test_the_step_schedule_follows_the_steps_dependencies_not_the_initializations(fmus, tmp_path):
    gain = gain_without_initial_feedthrough(fmus["gain"], tmp_path / "TinyGain.fmu")
    system = chain({**fmus, "gain": gain})
    recorder = TimeSeriesRecorder(["src.y", "g1.y", "g2.y"])
    with Execution(system, 0.0, H, observers=[recorder], stop=1.0) as execution:   # the default algorithm
        execution.run(1.0)
    result = recorder.result()
    # in steps the gains have feedthrough: the value crosses both within the communication point
    # (from the initialization's schedule, g1.y and g2.y would lag src.y by one and two steps)
    np.testing.assert_array_equal(result["g1.y"][1:], 2.0 * result["src.y"][1:])
    np.testing.assert_array_equal(result["g2.y"][1:], 6.0 * result["src.y"][1:])


def test_the_master_time_of_the_report_is_the_rest_less_the_timings_own_cost():
    report = TimingReport(steps=10, wall=1.0, fmu={"a": 0.25, "b": 0.25}, calls={"a": 100, "b": 100},
                          instrumentation=0.125)
    assert report.master == pytest.approx(0.375)
    assert re.search(r"master \(own time\)\s+0\.3750\s+37\.5%", str(report))
    assert re.search(r"timing \(its own cost\)\s*0\.1250\s+12\.5%", str(report))


@pytest.mark.parametrize("loop", ["python", "compiled"])
def test_an_execution_reports_the_timings_own_cost_as_its_calls_times_the_cost_per_call(fmus, monkeypatch, loop):
    """Either loop's timing cost (the Python wrapper's, or the compiled loop's clock reads) is
    taken off the master's time, call by call."""
    monkeypatch.setattr(execution_module, "cost_per_call", lambda: 1e-3)
    monkeypatch.setattr(compiled_module, "_timing_cost", lambda: 1e-3)
    with Execution(chain(fmus), 0.0, H, stop=1.0, timing=True, loop=loop) as execution:
        execution.run(1.0)
    report = execution.timing()
    calls = sum(report.calls.values())
    assert calls > 0 and report.instrumentation == pytest.approx(calls * 1e-3)
    assert report.master == pytest.approx(report.wall - sum(report.fmu.values()) - calls * 1e-3)


def test_the_cost_per_call_is_measured_and_plausible():
    assert 0.0 <= cost_per_call() < 1e-4   # measured: at best a few clock reads, never negative
