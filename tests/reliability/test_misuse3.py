"""The reliability catalogue against the FMI 3.0 FMUs, part 1: a careless FMI 3.0 host.

test_foreign_host.py for FMI 3.0: each case of ``raw_host3.py`` (raw_host.py's cases on the FMI
3.0 API, and FMI 3.0's own) runs on an FMI 3.0 FMU of each runtime (the plant's pythonfmu FMU, a
standalone FMU), extracted into a folder whose path has a space, in a process of its own: a crash
is a failed case, not a crashed test run. A row (careless_catalogue.Case) gives what the case
must observe, the message the FMU must log (through the host's logMessage; careless_catalogue.ROLE
names the variables of the FMU at hand), and what the FMU must print on stderr when there is no
instance to log through. Where FMI 3.0's answer differs from FMI 2.0's (a plain resource path is
FMI 3.0's form; logMessage may be NULL), the row says so; where the standalone FMU's does (it
reads nothing from resources/, it can serialize its FMU state), the row's ``c``. OK = 0, ERROR = 3.
"""
from __future__ import annotations

from pathlib import Path

import pytest

import raw_host3
from careless_catalogue import ROLE, RUNTIMES, Case, check, outcomes_of

HOST = Path(__file__).with_name("raw_host3.py")
OK, ERROR = 0, 3
INSTANTIATE = "fmi3InstantiateCoSimulation of 'raw': resourcePath"
PATH_ERROR = ("is not the absolute path of a folder (nor a local file URI: file:///path, file:/path or "
              "file://localhost/path)")
TERMINATED = "after fmi3Terminate: FMI 3.0 allows no set in the Terminated state (fmi3Reset first)"
FREED = "called with an instance that was freed (or is no instance of this FMU)"
TOKEN = "is not this FMU's instantiationToken \"{"
SCALAR = "every variable of this FMU is a scalar (nValues must be nValueReferences)"
NO_EVENT_MODE = "the instance was created with eventModeUsed false (FMI 3.0 allows event mode only"
FALSE3 = [False] * 3


#: The standalone FMU's answer to a resource path the pythonfmu FMU refuses: it reads none.
ANY_LOCATION = ({"instance": True}, None)


CASES = [
    # fmi3InstantiateCoSimulation: FMI 3.0's plain absolute path, and every local file URI ...
    Case("path_plain", {"instance": True}),
    Case("uri_plain_path", {"instance": True}),                 # FMI 2.0: refused (not a URI)
    Case("path_doubled_trailing_separator", {"instance": True}),
    Case("uri_triple_slash", {"instance": True}),
    Case("uri_single_slash", {"instance": True}),
    Case("uri_localhost", {"instance": True}),
    Case("uri_upper_case_scheme_and_host", {"instance": True}),
    Case("uri_trailing_slash", {"instance": True}),
    Case("uri_every_octet_encoded", {"instance": True}),
    # ... anything else is refused with NULL and a message
    Case("path_relative", {"instance": False}, f"{PATH_ERROR}: it is neither an absolute path nor a file: URI",
         c=ANY_LOCATION),
    Case("path_missing_folder", {"instance": False}, "no-such-folder is not a folder", c=ANY_LOCATION),
    Case("path_a_file", {"instance": False}, "modelDescription.xml is not a folder", c=ANY_LOCATION),
    Case("path_not_the_resources", {"instance": False}, "has no slavemodule.txt, so it is not this FMU's resources",
         c=ANY_LOCATION),
    Case("path_with_percent_20", {"instance": False}, "its path contains \"%20\" or \"file://\", which pythonfmu",
         c=ANY_LOCATION),
    Case("uri_remote_host", {"instance": False}, f"{PATH_ERROR}: it names a remote host", c=ANY_LOCATION),
    Case("uri_http", {"instance": False}, f"{PATH_ERROR}: it is neither an absolute path nor a file: URI",
         c=ANY_LOCATION),
    Case("uri_relative", {"instance": False}, f"{PATH_ERROR}: its path is not absolute", c=ANY_LOCATION),
    Case("uri_null", {"instance": False}, f"{INSTANTIATE} is NULL: this FMU needs the path of its resources",
         c=ANY_LOCATION),
    Case("uri_empty", {"instance": False}, f"{INSTANTIATE} is empty", c=ANY_LOCATION),
    Case("uri_bad_percent", {"instance": False}, "malformed percent-encoded octet", c=ANY_LOCATION),
    Case("uri_encoded_nul", {"instance": False}, "malformed percent-encoded octet", c=ANY_LOCATION),
    Case("uri_query", {"instance": False}, "it has a query or a fragment", c=ANY_LOCATION),
    Case("uri_missing_folder", {"instance": False}, "no-such-folder is not a folder", c=ANY_LOCATION),
    Case("uri_a_file", {"instance": False}, "modelDescription.xml is not a folder", c=ANY_LOCATION),
    Case("uri_not_the_resources", {"instance": False}, "has no slavemodule.txt, so it is not this FMU's resources",
         c=ANY_LOCATION),
    Case("wrong_guid", {"instance": False}, f'instantiationToken "{{00000000-0000-0000-0000-000000000000}}" {TOKEN}'),
    Case("null_guid", {"instance": False}, f'instantiationToken "(NULL)" {TOKEN}'),
    Case("model_exchange", {"instance": False}, "fmi3InstantiateModelExchange: this FMU supports co-simulation only"),
    Case("scheduled_execution", {"instance": False},
         "fmi3InstantiateScheduledExecution: this FMU supports co-simulation only"),
    Case("event_mode_used", {"instance": False}, "eventModeUsed is true, but this FMU has no event mode"),
    Case("null_instance_name", {"instance": False}, "instanceName is NULL (FMI 3.0 requires it)"),
    # FMI 2.0's NULL callbacks: FMI 3.0 has only logMessage, which may be NULL (nothing is logged)
    Case("null_callbacks", {"instance": True}),
    Case("no_logger_and_an_error", {"statuses": [ERROR, ERROR]}),
    Case("two_instances", {"statuses": [OK, OK, OK]}),
    # FMU states
    Case("set_state_null", {"statuses": [ERROR, OK]}, "fmi3SetFMUState: the FMU state is NULL"),
    Case("set_state_freed", {"statuses": [OK, OK, ERROR, OK], "nulled": True},
         "fmi3SetFMUState: the FMU state was freed"),
    Case("set_state_foreign_pointer", {"statuses": [ERROR, OK]}, "fmi3SetFMUState: the FMU state was freed"),
    Case("free_state_twice", {"statuses": [OK, OK, ERROR]}, "fmi3FreeFMUState: the FMU state was freed"),
    Case("free_state_null", {"statuses": [OK, OK]}),
    Case("get_state_null_pointer", {"statuses": [ERROR]}, "fmi3GetFMUState: the pointer to the FMU state is NULL"),
    Case("get_state_in_place", {"statuses": [OK] * 6, "same_handle": True}),
    Case("serialize_unsupported", {"statuses": [OK, ERROR, ERROR, ERROR, OK]},
         'fmi3SerializeFMUState: this FMU does not support it (canSerializeFMUState is not "true"',
         # the standalone FMU serializes: 16 bytes hold no state, and 16 bytes of zeros are none
         c=({"statuses": [OK, OK, ERROR, ERROR, OK]}, "fmi3SerializeFMUState: the buffer (16 bytes) cannot hold the "
                                                       "state")),
    Case("serialized_size_of_freed_state", {"statuses": [OK, ERROR]}, "fmi3SerializedFMUStateSize"),
    Case("states_left_at_free_instance", {"statuses": [OK, OK, OK, OK]}),
    # calls after fmi3FreeInstance, or without an instance
    Case("double_free_instance", {"survived": True}, stderr=f"fmi3FreeInstance {FREED}"),
    Case("get_real_after_free", {"statuses": [ERROR]}, stderr=f"fmi3GetFloat64 {FREED}"),
    Case("do_step_after_free", {"statuses": [ERROR]}, stderr=f"fmi3DoStep {FREED}"),
    Case("get_state_after_free", {"statuses": [ERROR]}, stderr=f"fmi3GetFMUState {FREED}"),
    Case("call_with_null_instance", {"statuses": [ERROR, ERROR, ERROR]},
         stderr="fmi3DoStep called with no instance (NULL)"),
    # the state machine after fmi3Terminate
    Case("set_real_after_terminate", {"statuses": [OK, ERROR, OK], "input": 0.0},
         f"setFloat64 of {ROLE['input']} {TERMINATED}"),
    Case("set_integer_after_terminate", {"statuses": [OK, ERROR]}, f"setInt32 of {ROLE['integer']} {TERMINATED}"),
    Case("set_boolean_after_terminate", {"statuses": [OK, ERROR]}, f"setBoolean of {ROLE['boolean']} {TERMINATED}"),
    Case("step_after_terminate", {"statuses": [OK, ERROR]}, "not allowed in Terminated Mode"),
    Case("reset_after_terminate_then_set", {"statuses": [OK, OK, OK]}),
    Case("terminate_twice", {"statuses": [OK, OK]}),                  # as fmi2Terminate: nothing happens
    # bad values
    Case("set_real_nan_input", {"statuses": [ERROR, ERROR]}, "setFloat64 at t=0.0: input {input} = nan rejected: not a "
                                                             "finite number"),
    Case("set_fixed_parameter_after_initialization", {"statuses": [ERROR]},
         "setFloat64 at t=0.0: fixed parameter {parameter} cannot be changed after initialization"),
    Case("step_at_the_wrong_time", {"statuses": [ERROR]}, "currentCommunicationPoint = 0.5 is not the FMU's time"),
    Case("step_negative", {"statuses": [ERROR]}, "communicationStepSize = -0.1 must be positive and finite"),
    Case("start_time_not_finite", {"statuses": [ERROR, ERROR]},
         "enterInitializationMode: startTime = nan is not finite"),
    # fmi3DoStep's outputs
    Case("step_outputs_set", {"statuses": [OK, ERROR], "flags": FALSE3, "last": 0.1,
                              "failed": {"flags": FALSE3, "last": 0.5}}, "is not the FMU's time t=0.1"),
    Case("step_null_output", {"statuses": [ERROR] * 4 + [OK]},
         "fmi3DoStep: lastSuccessfulTime is NULL (FMI 3.0 requires the four output pointers)"),
    # the independent variable time
    Case("get_time", {"statuses": [OK, OK], "time": 0.25}),
    Case("set_time", {"statuses": [ERROR, ERROR]},
         "setFloat64 at t=0.0: value reference {time_vr} is time, the independent variable: it cannot be set"),
    Case("time_of_another_type", {"statuses": [ERROR, ERROR]},
         "setInt32 at t=0.0: value reference {time_vr} is time, the independent variable: it is Float64, not Int32"),
    # nValues: all variables of these FMUs are scalars
    Case("get_float64_more_values_than_references", {"statuses": [ERROR, OK]},
         f"fmi3GetFloat64: nValues = 2 for nValueReferences = 1: {SCALAR}"),
    Case("get_int32_more_values_than_references", {"statuses": [ERROR, OK]}, "fmi3GetInt32: nValues = 2"),
    Case("get_boolean_more_values_than_references", {"statuses": [ERROR, OK]}, "fmi3GetBoolean: nValues = 2"),
    Case("get_string_more_values_than_references", {"statuses": [ERROR, OK]}, "fmi3GetString: nValues = 2"),
    Case("get_float64_fewer_values_than_references", {"statuses": [OK], "untouched": True}),
    Case("set_float64_fewer_values_than_references", {"statuses": [ERROR, OK], "input": 0.0},
         f"fmi3SetFloat64: nValues = 1 for nValueReferences = 2: {SCALAR}"),
    Case("set_float64_more_values_than_references", {"statuses": [ERROR, OK], "input": 0.0},
         "fmi3SetFloat64: nValues = 2 for nValueReferences = 1"),
    Case("get_float64_null_arrays", {"statuses": [ERROR] * 3}, "fmi3SetFloat64: values is NULL"),
    Case("types_without_variables", {"statuses": [ERROR, OK, ERROR, ERROR, ERROR, ERROR]},
         "getString: value references [{output_vr}] at t=0.0: this FMU has no String variables"),
    # what FMI 3.0 has and these FMUs do not use
    Case("event_mode", {"statuses": [ERROR, ERROR, OK]}, f"fmi3UpdateDiscreteStates: {NO_EVENT_MODE}"),
    Case("enter_step_mode_in_step_mode", {"statuses": [ERROR, OK]},
         "fmi3EnterStepMode: the instance was created with eventModeUsed false"),
    Case("configuration_mode_without_structural_parameters", {"statuses": [ERROR, ERROR, OK]},
         "fmi3EnterConfigurationMode: this FMU has no structural parameters"),
    Case("model_exchange_and_clock_functions", {"statuses": [ERROR] * 4 + [OK]},
         "fmi3SetTime: model exchange only: this FMU supports co-simulation only"),
    Case("dependencies_and_derivatives", {"statuses": [ERROR, ERROR, OK]},
         "fmi3GetDirectionalDerivative: this FMU provides no derivatives"),
    Case("debug_logging_null_category", {"statuses": [ERROR, ERROR, OK]},
         "fmi3SetDebugLogging: categories (or one of them) is NULL"),
]


@pytest.fixture(scope="module")
def outcomes(careless_host_fmu, tmp_path_factory):
    """``outcomes(runtime)``: every case run once on the runtime's FMI 3.0 FMU (outcomes_of)."""
    return outcomes_of(HOST, 3, CASES, careless_host_fmu, tmp_path_factory)


def test_the_catalogue_covers_every_case_of_both_hosts():
    assert sorted(raw_host3.CASES) == sorted(case.name for case in CASES)


@pytest.mark.parametrize("runtime", RUNTIMES)
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_a_careless_fmi3_host_gets_an_answer_not_a_crash(outcomes, case, runtime):
    check(outcomes, case, runtime)
