"""The reliability catalogue, part 1: what a foreign FMI host may do to the FMUs, and the answer.

Each case of ``raw_host.py`` runs on an FMU of each runtime (the plant's pythonfmu FMU; a
standalone FMU, C only), extracted into a folder whose path has a space (so every URI is
percent-encoded), in a process of its own: a crash is a failed case, not a crashed test run. A
row (careless_catalogue.Case) gives what the case must observe, the message the FMU must log
(through the host's logger; ``{input}``, ``{integer}``... (careless_catalogue.ROLE) name the
variables raw_host.Host uses, of the FMU at hand), and what the FMU must print on stderr when
there is no instance to log through. Where the standalone FMU answers otherwise by design, the
row's ``c`` says how: it reads nothing from resources/ (any resource location is accepted) and
it can serialize its FMU state. OK = 0, ERROR = 3.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from careless_catalogue import ROLE, RUNTIMES, Case, check, outcomes_of

HOST = Path(__file__).with_name("raw_host.py")
OK, ERROR = 0, 3
URI_ERROR = "is not a local file URI (file:///path, file:/path or file://localhost/path)"
TERMINATED = "after fmi2Terminate: FMI 2.0 allows no set in the Terminated state"
FREED = "called with an instance that was freed (or is no instance of this FMU)"
#: The standalone FMU's answer to a resource location the pythonfmu FMU refuses: it reads none.
ANY_LOCATION = ({"instance": True}, None)


CASES = [
    # fmi2Instantiate: every RFC 8089 form of a local file URI is accepted ...
    Case("uri_triple_slash", {"instance": True}),
    Case("uri_single_slash", {"instance": True}),
    Case("uri_localhost", {"instance": True}),
    Case("uri_upper_case_scheme_and_host", {"instance": True}),
    Case("uri_trailing_slash", {"instance": True}),
    Case("uri_every_octet_encoded", {"instance": True}),
    # ... anything else is refused with NULL and a message
    Case("uri_remote_host", {"instance": False}, f"{URI_ERROR}: it names a remote host", c=ANY_LOCATION),
    Case("uri_plain_path", {"instance": False}, f"{URI_ERROR}: it is not a file: URI", c=ANY_LOCATION),
    Case("uri_http", {"instance": False}, f"{URI_ERROR}: it is not a file: URI", c=ANY_LOCATION),
    Case("uri_relative", {"instance": False}, f"{URI_ERROR}: its path is not absolute", c=ANY_LOCATION),
    Case("uri_null", {"instance": False}, "fmuResourceLocation is NULL", c=ANY_LOCATION),
    Case("uri_empty", {"instance": False}, "fmuResourceLocation is empty", c=ANY_LOCATION),
    Case("uri_bad_percent", {"instance": False}, "malformed percent-encoded octet", c=ANY_LOCATION),
    Case("uri_encoded_nul", {"instance": False}, "malformed percent-encoded octet", c=ANY_LOCATION),
    Case("uri_query", {"instance": False}, "it has a query or a fragment", c=ANY_LOCATION),
    Case("uri_missing_folder", {"instance": False}, "no-such-folder is not a folder", c=ANY_LOCATION),
    Case("uri_a_file", {"instance": False}, "modelDescription.xml is not a folder", c=ANY_LOCATION),
    Case("uri_not_the_resources", {"instance": False},
         "has no slavemodule.txt, so it is not this FMU's resources", c=ANY_LOCATION),
    Case("wrong_guid", {"instance": False}, 'fmuGUID "{00000000-0000-0000-0000-000000000000}" is not this FMU\'s GUID'),
    Case("null_guid", {"instance": False}, 'fmuGUID "(NULL)" is not this FMU\'s GUID'),
    Case("model_exchange", {"instance": False},
         "fmuType 0: this FMU supports co-simulation (fmi2CoSimulation = 1) only"),
    Case("null_instance_name", {"instance": False}, "instanceName is NULL (FMI 2.0 requires it)"),
    Case("null_callbacks", {"instance": False}, stderr="functions is NULL (FMI 2.0 requires it)"),
    Case("two_instances", {"statuses": [OK, OK, OK]}),
    # FMU states
    Case("set_state_null", {"statuses": [ERROR, OK]}, "fmi2SetFMUstate: the FMU state is NULL"),
    Case("set_state_freed", {"statuses": [OK, OK, ERROR, OK], "nulled": True},
         "fmi2SetFMUstate: the FMU state was freed"),
    Case("set_state_foreign_pointer", {"statuses": [ERROR, OK]}, "fmi2SetFMUstate: the FMU state was freed"),
    Case("free_state_twice", {"statuses": [OK, OK, ERROR]}, "fmi2FreeFMUstate: the FMU state was freed"),
    Case("free_state_null", {"statuses": [OK, OK]}),
    Case("get_state_null_pointer", {"statuses": [ERROR]}, "fmi2GetFMUstate: the pointer to the FMU state is NULL"),
    Case("get_state_in_place", {"statuses": [OK] * 6, "same_handle": True}),
    Case("serialize_unsupported", {"statuses": [OK, ERROR, ERROR, ERROR, OK]},
         'fmi2SerializeFMUstate: this FMU does not support it (canSerializeFMUstate is not "true"',
         # the standalone FMU serializes: 16 bytes hold no state, and 16 bytes of zeros are none
         c=({"statuses": [OK, OK, ERROR, ERROR, OK]}, "fmi2SerializeFMUstate: the buffer (16 bytes) cannot hold the "
                                                       "state")),
    Case("serialized_size_of_freed_state", {"statuses": [OK, ERROR]}, "fmi2SerializedFMUstateSize"),
    Case("states_left_at_free_instance", {"statuses": [OK, OK, OK, OK]}),
    # calls after fmi2FreeInstance, or without an instance
    Case("double_free_instance", {"survived": True}, stderr=f"fmi2FreeInstance {FREED}"),
    Case("get_real_after_free", {"statuses": [ERROR]}, stderr=f"fmi2GetReal {FREED}"),
    Case("do_step_after_free", {"statuses": [ERROR]}, stderr=f"fmi2DoStep {FREED}"),
    Case("get_state_after_free", {"statuses": [ERROR]}, stderr=f"fmi2GetFMUstate {FREED}"),
    Case("call_with_null_instance", {"statuses": [ERROR, ERROR, ERROR]},
         stderr="fmi2DoStep called with no instance (NULL)"),
    # the FMI 2.0 state machine after fmi2Terminate
    Case("set_real_after_terminate", {"statuses": [OK, ERROR, OK], "input": 0.0},
         f"setReal of {ROLE['input']} {TERMINATED}"),
    Case("set_integer_after_terminate", {"statuses": [OK, ERROR]}, f"setInteger of {ROLE['integer']} {TERMINATED}"),
    Case("set_boolean_after_terminate", {"statuses": [OK, ERROR]}, f"setBoolean of {ROLE['boolean']} {TERMINATED}"),
    Case("step_after_terminate", {"statuses": [OK, ERROR]}, "not allowed in Terminated Mode"),
    Case("reset_after_terminate_then_set", {"statuses": [OK, OK, OK]}),
    # bad values (handled before this catalogue; kept so that they stay handled)
    Case("set_real_nan_input", {"statuses": [ERROR, ERROR]}, "input {input} = nan rejected: not a finite number"),
    Case("set_fixed_parameter_after_initialization", {"statuses": [ERROR]},
         "fixed parameter {parameter} cannot be changed after initialization"),
    Case("step_at_the_wrong_time", {"statuses": [ERROR]}, "currentCommunicationPoint = 0.5 is not the FMU's time"),
    Case("step_negative", {"statuses": [ERROR]}, "communicationStepSize = -0.1 must be positive and finite"),
]


@pytest.fixture(scope="module")
def outcomes(careless_host_fmu, tmp_path_factory):
    """``outcomes(runtime)``: every case run once on the runtime's FMI 2.0 FMU (outcomes_of)."""
    return outcomes_of(HOST, 2, CASES, careless_host_fmu, tmp_path_factory)


def test_the_catalogue_covers_every_case_of_the_host():
    defined = {line.split("(")[0][4:] for line in HOST.read_text().splitlines()
               if line.startswith("def ") and line.endswith("(host):")}
    assert defined == {case.name for case in CASES}


@pytest.mark.parametrize("runtime", RUNTIMES)
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_a_foreign_host_gets_an_answer_not_a_crash(outcomes, case, runtime):
    check(outcomes, case, runtime)
