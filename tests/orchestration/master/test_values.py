"""FMI values in one place (conversion to and from text), the result file format, and how an
observer reads the exchanged values."""
import numpy as np
import pytest

from orchestration.master import Execution, Observer, RunInfo, TimeSeriesRecorder, read_csv, write_csv
from orchestration.master.values import coerce_value, format_text, parse_text
from tiny_fmus import build_tiny_fmus, chain


class _Variable:
    def __init__(self, type_, declared=None):
        self.type, self.declaredType = type_, declared


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return build_tiny_fmus(tmp_path_factory.mktemp("tiny_fmus_values"))


@pytest.mark.parametrize("kind, value", [("Real", 1 / 3), ("Real", -0.0), ("Real", 1e-300), ("Integer", -7),
                                         ("Boolean", True), ("Boolean", False), ("String", "a b"),
                                         ("Enumeration", 3)])
def test_text_reads_back_as_the_value(kind, value):
    text = format_text(kind, value)
    assert parse_text(kind, text) == value and type(parse_text(kind, text)) is type(value)


def test_parsing_names_what_is_wrong():
    assert parse_text("Boolean", "TRUE") is True and parse_text("Boolean", "0") is False
    assert parse_text("Enumeration", "Fast") == "Fast"   # an item name, resolved by coerce_value
    for kind, text, message in (("Real", "x", "expected a number"), ("Integer", "1.5", "expected an integer"),
                                ("Boolean", "yes", "expected a Boolean")):
        with pytest.raises(ValueError, match=message):
            parse_text(kind, text)


def test_coercion_to_the_variables_type():
    assert coerce_value(_Variable("Real"), 2) == 2.0 and coerce_value(_Variable("Integer"), 3.0) == 3
    assert coerce_value(_Variable("Boolean"), "true") is True and coerce_value(_Variable("Boolean"), 0) is False
    for kind, value in (("Real", True), ("Integer", 2.5), ("Boolean", 2), ("String", 1)):
        with pytest.raises(TypeError):
            coerce_value(_Variable(kind), value)


def test_a_result_file_reads_back_as_the_result(tmp_path):
    data = np.zeros(3, dtype=[("time", float), ("a.x", float), ("a.flag", bool), ("a.n", np.int32), ("a.s", object)])
    data["time"], data["a.x"] = [0.0, 0.1, 0.2], [1 / 3, -2e-17, 5.0]
    data["a.flag"], data["a.n"], data["a.s"] = [True, False, True], [1, -2, 3], ["x", "y, z", ""]
    write_csv(tmp_path / "r.csv", data)
    back = read_csv(tmp_path / "r.csv")
    assert back.dtype.names == data.dtype.names
    for name in ("time", "a.x", "a.flag", "a.n"):
        np.testing.assert_array_equal(back[name], data[name].astype(float))   # every float64 exactly
    assert list(back["a.s"]) == ["x", "y, z", ""]
    with pytest.raises(ValueError, match="first result column must be 'time'"):
        write_csv(tmp_path / "bad.csv", data[["a.x", "time"]])


def test_observers_read_values_through_the_signals_not_the_execution(fmus):
    class Watcher(Observer):
        def variables(self, system):
            return ["g2.y", "src.flag"]

        def simulation_initialized(self, values):
            self.values, self.reader = values, values.reader(["g2.y", "src.flag"])
            self.buffers, self.seen = self.reader.allocate(20), []

        def run_started(self, run):
            self.run = run

        def communication_point(self, step, time):
            self.reader.read_into(self.buffers, step)
            self.seen.append(self.values.value("g2.y"))

        def run_finished(self, step, time, error):
            self.end = (step, time, error)

    watcher, recorder = Watcher(), TimeSeriesRecorder(["g2.y"])
    with Execution(chain(fmus), step=0.1, observers=[watcher, recorder]) as execution:
        execution.run(1.0)
    assert watcher.run == RunInfo(start=0.0, step_size=0.1, first_step=0, stop_step=10, first_time=0.0, stop_time=1.0)
    assert watcher.end == (10, pytest.approx(1.0), None)
    assert watcher.reader.types == ("Real", "Boolean")
    np.testing.assert_array_equal(watcher.reader.column(watcher.buffers, 0, 11), recorder.result()["g2.y"])
    assert watcher.seen == list(recorder.result()["g2.y"])
    assert watcher.reader.column(watcher.buffers, 1, 11).dtype == np.bool_


class _Bounded:
    """A modelDescription variable's attributes as fmpy gives them (bounds as text)."""

    def __init__(self, type_, min=None, max=None, declared=None):
        self.type, self.min, self.max, self.declaredType = type_, min, max, declared


class _Type:
    def __init__(self, name, min=None, max=None, items=()):
        self.name, self.min, self.max = name, min, max
        self.items = [type("Item", (), {"name": n, "value": str(v)})() for n, v in items]


def test_values_are_checked_against_bounds_and_items():
    from orchestration.master.values import check_value, item_name

    count = _Bounded("Integer", declared=_Type("Count", min="0", max="9"))
    assert coerce_value(count, 9.0) == 9
    with pytest.raises(ValueError, match=r"10 is outside the allowed range \[0, 9\]"):
        coerce_value(count, 10)
    check_value(_Bounded("Integer", min="-3", declared=_Type("Count", min="0", max="9")), -3)  # own min wins
    with pytest.raises(ValueError, match=r"outside the allowed range \[-inf, 1\.5\]"):
        check_value(_Bounded("Real", max="1.5"), 2.0)
    check_value(_Bounded("Real"), float("nan"))  # no bounds declared: anything goes
    mode = _Bounded("Enumeration", declared=_Type("Mode", items=[("slow", 1), ("fast", 3)]))
    assert coerce_value(mode, "fast") == 3 and item_name(mode, 3) == "fast" and item_name(mode, 2) is None
    with pytest.raises(ValueError, match=r"2 is the value of no item of the enumeration Mode \(items: slow=1, fast=3"):
        coerce_value(mode, 2)
    with pytest.raises(ValueError, match="'medium' is no item of the enumeration Mode"):
        coerce_value(mode, "medium")


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_recorded_input_is_the_value_set_at_this_or_the_previous_exchange(fmus, algorithm):
    """docs/master.md, "What a recorded value at t_k means"."""
    recorder = TimeSeriesRecorder(["g1.y", "g2.u"])
    with Execution(chain(fmus), step=0.1, algorithm=algorithm, observers=[recorder]) as execution:
        execution.run(0.5)
    source, recorded = recorder.result()["g1.y"], recorder.result()["g2.u"]
    if algorithm == "gauss-seidel":
        np.testing.assert_array_equal(recorded, source)            # set at t_k
    else:
        np.testing.assert_array_equal(recorded[1:], source[:-1])   # set at t_{k-1}
        assert recorded[0] == source[0] == 2.0                      # t0: set in initialization mode
