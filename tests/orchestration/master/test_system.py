"""System description: names, start values, and connections checked when they are made."""

import logging

import pytest

from orchestration.master import (
    CausalityError,
    Execution,
    InputAlreadyConnectedError,
    InvalidConnectionError,
    StartValueError,
    System,
    SystemDescriptionError,
    TimeSeriesRecorder,
    TypeMismatchError,
    UnknownVariableError,
    VariableRef,
)
from tiny_fmus import build_tiny_fmus


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return build_tiny_fmus(tmp_path_factory.mktemp("tiny_fmus_system"))


@pytest.fixture
def system(fmus):
    system = System()
    system.add_instance("src", fmus["source"])
    system.add_instance("gain", fmus["gain"])
    system.add_instance("int", fmus["integrator"])
    return system


@pytest.mark.parametrize(
    "text, instance, name",
    [("plant.theta[1]", "plant", "theta[1]"), ("a.b.c", "a", "b.c"), ("ctrl.u_eq[4]", "ctrl", "u_eq[4]")],
)
def test_variable_ref_splits_at_the_first_dot(text, instance, name):
    ref = VariableRef.parse(text)
    assert ref == VariableRef(instance, name)
    assert str(ref) == text


@pytest.mark.parametrize("text", ["plant", ".x", "plant.", ""])
def test_variable_ref_rejects_malformed_names(text):
    with pytest.raises(ValueError, match="instance.variable"):
        VariableRef.parse(text)


def test_instance_names_are_unique_and_dot_free(fmus, tmp_path):
    system = System()
    system.add_instance("src", fmus["source"])
    with pytest.raises(SystemDescriptionError, match="already exists"):
        system.add_instance("src", fmus["gain"])
    with pytest.raises(SystemDescriptionError, match="without dots"):
        system.add_instance("a.b", fmus["gain"])
    not_an_fmu = tmp_path / "nothing.fmu"
    not_an_fmu.write_text("not a zip")
    with pytest.raises(SystemDescriptionError, match="instance 'bad': cannot open .*nothing.fmu"):
        system.add_instance("bad", not_an_fmu)
    assert system.instances == ("src",)


def test_a_valid_connection_is_recorded(system):
    connection = system.connect("src.y", "gain.u")
    assert str(connection) == "src.y -> gain.u"
    assert system.source_of("gain.u") == VariableRef("src", "y")
    assert system.connections == (connection,)


def test_a_copy_changes_apart_from_the_original(system):
    system.connect("src.y", "gain.u")
    system.set_start("gain.k", 2.0)
    system.set_feedthrough("int", False)
    copy = system.copy()
    assert (copy.instances, copy.connections, copy.start_values, copy.without_feedthrough) == \
        (system.instances, system.connections, system.start_values, system.without_feedthrough)
    copy.set_start("gain.k", 3.0)
    copy.connect("gain.y", "int.u")
    copy.set_feedthrough("src", False)
    copy.set_dependencies("gain.y", ["gain.u"])
    assert system.start_values == {VariableRef("gain", "k"): 2.0}
    assert system.connections == (system.connections[0],) and system.source_of("int.u") is None
    assert system.without_feedthrough == ("int",) and system.dependencies("gain.y") is None
    assert copy.component("gain") is system.component("gain")   # the parsed FMUs are shared


@pytest.mark.parametrize(
    "source, target, error, words",
    [
        ("nosuch.y", "gain.u", UnknownVariableError, ["no instance 'nosuch'"]),
        ("src.nosuch", "gain.u", UnknownVariableError, ["has no variable 'nosuch'"]),
        ("src.y", "gain.nosuch", UnknownVariableError, ["has no variable 'nosuch'"]),
        ("gain.u", "int.u", CausalityError, ["the source gain.u is an input, not an output"]),
        ("src.offset", "gain.u", CausalityError, ["the source src.offset is a parameter, not an output"]),
        ("src.y", "int.x", CausalityError, ["the target int.x is an output, not an input"]),
        ("src.y", "gain.k", CausalityError, ["the target gain.k is a parameter, not an input"]),
        ("src.n", "gain.u", TypeMismatchError, ["src.n is Integer but gain.u is Real"]),
        ("src.flag", "gain.sign", TypeMismatchError, ["Boolean", "Integer"]),
    ],
)
def test_bad_connections_are_rejected_when_made(system, source, target, error, words):
    with pytest.raises(error) as info:
        system.connect(source, target)
    message = str(info.value)
    assert message.startswith(f"cannot connect {source} -> {target}:")  # names both ends
    for word in words:
        assert word in message
    assert isinstance(info.value, InvalidConnectionError)
    assert info.value.source == VariableRef.parse(source)
    assert info.value.target == VariableRef.parse(target)
    assert system.connections == ()


def test_an_input_cannot_be_driven_twice(system):
    system.connect("src.y", "gain.u")
    with pytest.raises(InputAlreadyConnectedError, match=r"int\.x -> gain\.u: gain\.u is already driven by src\.y"):
        system.connect("int.x", "gain.u")
    assert len(system.connections) == 1


def test_one_output_may_drive_many_inputs(system):
    system.connect("src.y", "gain.u")
    system.connect("src.y", "int.u")
    assert len(system.connections) == 2


def test_unconnected_inputs_are_returned_and_logged(system, caplog):
    system.connect("src.y", "gain.u")
    system.connect("gain.y", "int.u")
    unconnected = [VariableRef("gain", "sign"), VariableRef("gain", "enable"), VariableRef("gain", "tag")]
    assert system.unconnected_inputs() == unconnected
    with caplog.at_level(logging.WARNING, logger="orchestration"):
        Execution(system, step=0.1).close()
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert warnings == ["gain: 3 unconnected input(s) keep their start values (sign, enable, tag)"]


def test_start_values_are_checked_and_converted(system):
    system.set_start("gain.k", 2)  # an int for a Real
    system.set_start("gain.enable", "false")
    system.set_start("gain.sign", -1.0)  # an integral float for an Integer
    system.set_start("int.u", 3.5)  # an input
    assert system.start_values == {
        VariableRef("gain", "k"): 2.0,
        VariableRef("gain", "enable"): False,
        VariableRef("gain", "sign"): -1,
        VariableRef("int", "u"): 3.5,
    }
    assert type(system.start_values[VariableRef("gain", "k")]) is float


@pytest.mark.parametrize(
    "ref, value, words",
    [
        ("gain.nosuch", 1.0, "has no variable 'nosuch'"),
        ("nosuch.k", 1.0, "no instance 'nosuch'"),
        ("int.x", 1.0, "may not be set"),  # an output, initial="calculated"
        ("gain.k", "two", "expected a real number"),
        ("gain.k", True, "expected a real number"),
        ("gain.sign", 1.5, "expected an integer"),
        ("gain.enable", 2, "expected a boolean"),
        ("gain", 1.0, "instance.variable"),
    ],
)
def test_bad_start_values_are_rejected(system, ref, value, words):
    with pytest.raises(StartValueError, match=words):
        system.set_start(ref, value)
    assert system.start_values == {}


def test_an_observer_of_an_unknown_variable_is_rejected(system):
    with pytest.raises(SystemDescriptionError, match="no variable 'nosuch'"):
        Execution(system, observers=[TimeSeriesRecorder(["gain.nosuch"])])


def test_bad_step_and_algorithm_are_rejected(system):
    with pytest.raises(ValueError, match="step"):
        Execution(system, step=0.0)
    with pytest.raises(ValueError, match="unknown algorithm"):
        Execution(system, algorithm="newton")


def test_a_name_without_an_instance_part_raises_the_masters_error(system):
    with pytest.raises(UnknownVariableError, match=r"cannot connect y -> gain\.u: 'y' is not of the form") as info:
        system.connect("y", "gain.u")
    assert info.value.source == "y" and info.value.target == "gain.u"
    with pytest.raises(UnknownVariableError, match="'u' is not of the form 'instance.variable'"):
        system.connect("src.y", "u")
    calls = [(StartValueError, lambda: system.set_start("k", 1.0)),
             (SystemDescriptionError, lambda: system.variable("y")),
             (SystemDescriptionError, lambda: system.find_variable("y")),
             (SystemDescriptionError, lambda: system.source_of("u")),
             (SystemDescriptionError, lambda: system.set_dependencies("y", []))]
    for error, call in calls:
        with pytest.raises(error, match="is not of the form 'instance.variable'") as info:
            call()
        assert type(info.value) is not ValueError  # the master's own type (still a ValueError subclass)
    assert system.connections == () and system.start_values == {}


@pytest.fixture(scope="module")
def typed(fmus, tmp_path_factory):
    """TinyGain whose modelDescription declares sign an Enumeration and k a Gain in [-10, 10], max 5."""
    from tiny_fmus.typed import typed_gain

    return typed_gain(fmus["gain"], tmp_path_factory.mktemp("typed_gain"))


def test_start_values_are_checked_against_min_max_and_enumeration_items(system, typed):
    system.add_instance("g", typed)
    system.set_start("g.k", -10)        # the declared type's min
    system.set_start("g.k", 5.0)        # the variable's own max, which overrides the type's 10
    system.set_start("g.sign", "off")   # an item name
    system.set_start("g.sign", -1)      # an item value
    system.set_start("gain.k", 1e6)     # no bounds declared
    assert system.start_values == {VariableRef("g", "k"): 5.0, VariableRef("g", "sign"): -1,
                                   VariableRef("gain", "k"): 1e6}
    items = r"Sign \(items: negative=-1, off=0, positive=1\)"
    for ref, value, words in (
        ("g.k", 5.5, r"cannot set g\.k \(Real\) to 5\.5: 5\.5 is outside the allowed range \[-10\.0, 5\.0\]"),
        ("g.k", -10.5, r"-10\.5 is outside the allowed range \[-10\.0, 5\.0\]"),
        ("g.k", float("nan"), "nan is outside the allowed range"),
        ("g.sign", 2, rf"cannot set g\.sign \(Enumeration\) to 2: 2 is the value of no item of the enumeration "
                      rf"{items}"),
        ("g.sign", "sideways", rf"'sideways' is no item of the enumeration {items}"),
        ("g.sign", 0.5, "expected an integer"),
    ):
        with pytest.raises(StartValueError, match=words):
            system.set_start(ref, value)
    assert system.start_values[VariableRef("g", "k")] == 5.0  # a rejected value changes nothing


def test_an_enumeration_start_value_reaches_the_fmu_as_its_items_value(fmus, typed):
    from orchestration.master import simulate

    system = System()
    system.add_instance("src", fmus["source"])
    system.add_instance("g", typed)
    system.set_start("g.k", 2.0)
    system.set_start("g.sign", "negative")
    system.connect("src.y", "g.u")
    result = simulate(system, 0.5, step=0.1, progress=False)
    assert list(result["g.y"]) == [-2.0 * y for y in result["src.y"]]
