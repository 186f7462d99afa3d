"""The standalone FMUs' serialized FMU states (canSerializeFMUstate="true"), the test lag's and the
project's: the bytes restore the state exactly, in the same instance, in a fresh one and in
another process; bytes that are not a state of this FMU are refused with a message saying why,
and nothing is restored."""
from __future__ import annotations

import json
import struct
import subprocess
import sys

import fmpy
import pytest

from standalone_cases import ADAPTERS, CASES
from ctools import HERE
from differential import Driver

H = 0.05


@pytest.fixture(scope="module")
def folders(fmus_of_both_runtimes, tmp_path_factory):
    """(name, fmi) -> the standalone FMU, extracted once."""

    class Folders(dict):
        def __missing__(self, key):
            folder = self[key] = tmp_path_factory.mktemp(f"{key[0]}{key[1]}")
            fmpy.extract(str(fmus_of_both_runtimes(*key)[1]), unzipdir=str(folder))
            return folder

    return Folders()


def _run(d: Driver, c, t: float, n: int) -> list:
    """n steps from t, every Real output after each (exact hex)."""
    names = [name for name, v in d.variables.items() if v.causality == "output" and d.kind(name) == "Real"]
    rows = []
    for k in range(n):
        assert d.step(c, t + k * H, H) == 0, d.records[-1]
        rows.append(d.get(c, names)[1])
    return rows


def _started(d: Driver, values=None):
    """An instance in Step Mode with ``values`` ((name, value) pairs; default: its first input 1.0
    and the lag's u_bias 0.5) set in Initialization Mode."""
    if values is None:
        values = [(name, value) for name, value in ((d.role("input"), 1.0), ("u_bias", 0.5)) if name in d.variables]
    c = d.instantiate()
    d.enter(c)
    for name, value in values:
        d.set(c, [name], [value])
    d.simple(c, "ExitInitializationMode")
    return c


@pytest.mark.parametrize("name,fmi", CASES, ids=[f"{n}-fmi{v}" for n, v in CASES])
def test_the_bytes_restore_the_state_exactly_here_in_a_fresh_instance_and_in_another_process(folders, name, fmi,
                                                                                              tmp_path):
    d = Driver(str(folders[name, fmi]), fmi)
    c = _started(d)
    _run(d, c, 0.0, 5)
    _, state = d.get_state(c)
    status, data = d.serialize(c, state)
    assert status == 0 and data[:8] == b"FMUSTATE"
    assert d.serialize(c, state)[1] == data                     # one state, one text
    expected = _run(d, c, 5 * H, 10)
    _, restored = d.deserialize(c, data)
    assert d.set_state(c, restored) == 0
    assert _run(d, c, 5 * H, 10) == expected
    other = [(d.role("input"), 3.0)] if d.role("input") else []
    fresh = _started(d, other + ([("k", 7.0)] if name in ADAPTERS else []))   # other inputs (and parameters)
    _, there = d.deserialize(fresh, data)
    assert d.set_state(fresh, there) == 0
    assert _run(d, fresh, 5 * H, 10) == expected
    (tmp_path / "state").write_bytes(data)
    elsewhere = subprocess.run([sys.executable, "-c", ELSEWHERE, str(HERE), str(folders[name, fmi]), str(fmi),
                                str(tmp_path / "state")], capture_output=True, text=True, timeout=300)
    assert elsewhere.returncode == 0, elsewhere.stderr
    assert json.loads(elsewhere.stdout) == expected


#: A process of its own: a fresh instance there, the bytes of argv[4] set, _run's 10 steps printed.
ELSEWHERE = f"""
import json, sys
sys.path.insert(0, sys.argv[1])
from differential import Driver
d = Driver(sys.argv[2], int(sys.argv[3]))
c = d.instantiate()
d.enter(c)
d.simple(c, "ExitInitializationMode")
status, state = d.deserialize(c, open(sys.argv[4], "rb").read())
assert status == 0 and d.set_state(c, state) == 0, d.records
names = [name for name, v in d.variables.items() if v.causality == "output" and d.kind(name) == "Real"]
rows = []
for k in range(10):
    assert d.step(c, 5 * {H!r} + k * {H!r}, {H!r}) == 0
    rows.append(d.get(c, names)[1])
print(json.dumps(rows))
"""


def test_a_state_keeps_the_error_state_and_the_phase_stays_the_instances(folders):
    d = Driver(str(folders["TinyLag", 2]), 2)
    c = _started(d)
    d.set(c, ["x"], [1.0])                                     # an output: the error state
    _, state = d.get_state(c)
    _, data = d.serialize(c, state)
    fresh = _started(d)
    _, there = d.deserialize(fresh, data)
    d.set_state(fresh, there)
    assert d.step(fresh, 0.0, H) == 3
    assert "the instance is in the error state (setReal at t=0.0: output x cannot be set" in d.records[-1]["log"][0][2]


def _corrupt(data: bytes, at: int, value: bytes) -> bytes:
    return data[:at] + value + data[at + len(value):]


def test_bytes_that_are_no_state_of_this_fmu_are_refused_with_a_message(folders):
    other = Driver(str(folders["TinyHeld", 2]), 2)   # first: fmpy's logger proxy is the last Driver's
    _, foreign = other.serialize(o := _started(other), other.get_state(o)[1])
    d = Driver(str(folders["TinyLag", 2]), 2)
    c = _started(d)
    _, state = d.get_state(c)
    _, data = d.serialize(c, state)
    token = len(d.token)
    flags = 16 + token + 12 + 40
    cases = {
        "too few for its header": data[:10],
        'they do not begin with "FMUSTATE"': b"X" + data[1:],
        "the serialization format 7; this FMU reads format 1": _corrupt(data, 8, struct.pack("<I", 7)),
        "is one of another FMU or build": foreign,
        "truncated or corrupt": data[:-1],
        "a flag is neither 0 nor 1": _corrupt(data, flags, b"\x02"),
        "its layout is not this FMU's": _corrupt(data, 16 + token, struct.pack("<I", 3)),
    }
    for why, bytes_ in cases.items():
        status, handle = d.deserialize(c, bytes_)
        message = d.records[-1]["log"]
        assert status == 3 and handle is None and len(message) == 1, (why, d.records[-1])
        assert message[0][2].startswith("fmi2DeSerializeFMUstate: ") and why in message[0][2], (why, message)
    _, kept = d.get_state(c)
    assert d.deserialize(c, b"X" + data[1:], kept)[0] == 3        # a state given is left as it was
    assert d.set_state(c, kept) == 0 and d.step(c, 0.0, H) == 0


@pytest.mark.parametrize("fmi", [2, 3])
def test_a_buffer_too_small_is_refused_and_a_state_given_is_overwritten(folders, fmi):
    d = Driver(str(folders["TinyLag", fmi]), fmi)
    c = _started(d)
    _, state = d.get_state(c)
    status, data = d.serialize(c, state)
    assert d.serialize(c, state, size=len(data) - 1)[0] == 3
    assert f"cannot hold the state ({len(data)} bytes" in d.records[-1]["log"][0][2]
    _run(d, c, 0.0, 3)
    _, later = d.get_state(c)
    assert d.deserialize(c, data, later) == (0, later)            # into the state given, in place
    assert d.set_state(c, later) == 0 and d.step(c, 0.0, H) == 0  # the FMU is at t = 0 again
