"""The noise definition (plant/noise.py, docs/model.md): Philox4x64-10 as numpy has it, Box-Muller
with the module's own log, sin and cos, the same bits in Python, in the C twin on Linux and in the
C built for Windows (mingw-w64, run under wine), and rows that are a sane normal sample."""
from __future__ import annotations

import math
import os
import random
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from external import require_or_skip
from plant import noise
from plant.noise import NoiseTorque

ROOT = Path(__file__).resolve().parents[2]
HOST = Path(__file__).resolve().parent / "c" / "noise_rows.c"
STRICT = ("-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2", "-ffp-contract=off")
_M64 = (1 << 64) - 1

#: (seed, row) pairs: small and large rows, row 0, the edges of a chunk and of the first counter
#: word (rows as the plant takes them: the floor of a double, so doubles' values).
CASES = [(seed, j) for seed in (0, 1, 2, 12345, 2 ** 31 - 1) for j in (0, 1, 4095, 4096, 6000, 10 ** 6)]
CASES += [(1, 2 ** 53), (1, 2 ** 60 + 4096), (3, 2 ** 64 - 2 ** 11), (3, 2 ** 64), (5, 7 * 2 ** 64 + 3 * 2 ** 14),
          (9, int(1e300))]
assert all(float(j) == j for _, j in CASES)


def _python_row(seed: int, j: int) -> tuple[float, ...]:
    return tuple(noise.rows(seed, 1.0, j, 1)[0].tolist())


@pytest.mark.parametrize("key", [0, 1, 2 ** 31 - 1, 2 ** 64 - 1, 12345678901234567890123])
def test_philox_is_numpys_bit_generator(key):
    """numpy's Philox increments its counter before each block: block j is the first of a
    generator started at counter j - 1."""
    js = [0, 1, 2, 1000, 2 ** 40, _M64, 2 ** 64, 2 ** 200 + 5]
    counters = np.array([[(j >> s) & _M64 for s in (0, 64, 128, 192)] for j in js], dtype=np.uint64)
    ours = noise.philox(counters, (key & _M64, key >> 64))
    for j, block in zip(js, ours):
        reference = np.random.Philox(key=key, counter=(j - 1) % 2 ** 256).random_raw(4)
        assert list(block) == list(reference), j


def test_rows_are_computed_alone_in_any_order():
    """Random access: a row does not depend on which rows were asked for before."""
    rng = random.Random(4)
    js = [rng.randrange(0, 50_000) for _ in range(300)] + [0, 4095, 4096, 4097, 2 ** 40]
    torque = NoiseTorque(2.5, 1e-3, 7)
    for j in js:
        assert torque.row(j) == tuple((noise.rows(7, 1.0, j, 1)[0] * 2.5).tolist())
    block = noise.rows(7, 2.5, 4000, 200)
    assert [torque.row(j) for j in range(4000, 4200)] == list(map(tuple, block.tolist()))


def test_the_torque_over_time():
    torque = NoiseTorque(1.0, 1e-3, 1)
    assert torque.at(0.003) == torque.row(3) == torque.at(0.0030000000000000001)
    assert torque.at(2.9999999999999996e-3) == torque.row(3)   # the index's tolerance
    assert torque.on_piece(0.001, 0.002) == torque.row(1)
    with pytest.raises(ValueError, match=r"noise interval index must be non-negative, got -1 \(time before 0\?\)"):
        torque.at(-1e-3)
    assert NoiseTorque(0.0, 1e-3, 1).at(-5.0) == (0.0, 0.0, 0.0, 0.0)


def test_the_rows_are_standard_normal_and_independent():
    sample = noise.rows(1, 1.0, 0, 250_000)
    assert np.all(np.abs(sample.mean(axis=0)) < 0.01) and np.all(np.abs(sample.std(axis=0) - 1.0) < 0.01)
    correlation = np.corrcoef(sample.T)
    assert np.max(np.abs(correlation - np.eye(4))) < 0.01
    lagged = np.corrcoef(sample[:-1, 0], sample[1:, 0])[0, 1]
    assert abs(lagged) < 0.01
    for column in sample.T:
        assert stats.kstest(column, "norm").pvalue > 1e-4
    assert abs(np.mean(np.abs(sample) < 3.0) - 0.9973) < 0.001
    other = noise.rows(2, 1.0, 0, 1000)
    assert not np.any(other == sample[:1000])


def test_the_rows_scale_with_the_std():
    assert np.array_equal(noise.rows(3, 0.5, 100, 50), noise.rows(3, 1.0, 100, 50) * 0.5)


def _lines(cases) -> str:
    return "".join(" ".join(struct.pack(">d", float(v)).hex() for v in (seed, 1.0, j)) + "\n"
                   for seed, j in cases)


def _bits(rows) -> list[list[str]]:
    return [[struct.pack(">d", x).hex() for x in row] for row in rows]


def _host_output(command, text: str, **kwargs) -> list[list[str]]:
    result = subprocess.run(command, input=text, capture_output=True, text=True, timeout=600, **kwargs)
    assert result.returncode == 0, result.stderr
    return [line.split() for line in result.stdout.replace("\r\n", "\n").splitlines()]


def _compile(cc: str, out: Path, *flags: str) -> Path:
    command = [cc, *STRICT, *flags, "-o", str(out), str(HOST), str(ROOT / "plant" / "noise.c"), "-lm"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return out


def _tool(name: str) -> str:
    path = shutil.which(name) or (name if os.access(name, os.X_OK) else None)
    if path is None:
        require_or_skip(f"{name} is not installed (scripts/system-deps.sh installs it)")
    return path


def _random_cases(n: int) -> list[tuple[int, int]]:
    rng = random.Random(11)
    return [(rng.randrange(0, 2 ** 31), rng.choice([rng.randrange(0, 10 ** 7), rng.randrange(0, 2 ** 53)]))
            for _ in range(n)]


def test_the_c_rows_are_pythons_bit_for_bit(tmp_path):
    """The C twin, compiled as C99 with every warning an error, on this machine."""
    cases = CASES + _random_cases(500)
    host = _compile(_tool("gcc"), tmp_path / "noise_rows")
    assert _host_output([str(host)], _lines(cases)) == _bits(_python_row(seed, j) for seed, j in cases)


def test_the_c_rows_are_pythons_bit_for_bit_on_windows(tmp_path):
    """mingw-w64's build under wine: another C library, the same bits (nothing of libm but sqrt
    and exact operations enters a row)."""
    wine = _tool("/usr/lib/wine/wine64")
    host = _compile(_tool("x86_64-w64-mingw32-gcc"), tmp_path / "noise_rows.exe", "-static-libgcc",
                    "-D__USE_MINGW_ANSI_STDIO=1")
    env = {**os.environ, "WINEPREFIX": str(tmp_path / "wine"), "WINEDEBUG": "-all",
           "WINEDLLOVERRIDES": "mscoree,mshtml="}
    cases = CASES + _random_cases(200)
    assert _host_output([wine, str(host)], _lines(cases), env=env) == _bits(_python_row(seed, j) for seed, j in cases)


def test_log_sin_and_cos_are_accurate():
    """The definition's own functions against libm's (they need not be equal, only close)."""
    u = np.random.default_rng(3).uniform(1e-300, 1.0, 20_000)
    assert np.max(np.abs(noise._log(u) - np.log(u)) / np.abs(np.log(u))) < 2e-15
    a = np.random.default_rng(3).integers(0, 2 ** 53, 20_000, dtype=np.uint64)
    sin, cos = noise._sin_cos_turn(a)
    angle = a.astype(np.float64) * 2.0 ** -53 * 2.0 * math.pi
    assert np.max(np.abs(sin - np.sin(angle))) < 2e-15 and np.max(np.abs(cos - np.cos(angle))) < 2e-15
    assert noise._log(np.array([1.0]))[0] == 0.0
