"""Error-controlled communication steps against fixed ones (prints its table).

The test system: two FMUs written in C (tests/tiny_fmus/c), coupled through their states, with
a fast and a slow mode and the analytic solution x(t) = expm(M t) x0 (``coupled_pair``). For
each tolerance: the steps accepted and rejected, the steps of the whole system taken (three per
attempt), the largest error against the analytic solution; then the fixed steps and their
errors, to read off how many fixed steps the same accuracy needs.

    python benchmarks/bench_stepping.py [--stop 5]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]   # this checkout, and the test FMUs' builder

from tiny_fmus.c_fmu import build_c_fmu, coupled_pair  # noqa: E402

from orchestration.master import Execution, TimeSeriesRecorder  # noqa: E402


def run(fmu: Path, stop: float, **options):
    system, M, x0 = coupled_pair(fmu)
    recorder = TimeSeriesRecorder(["p.x", "q.x"])
    started = time.perf_counter()
    with Execution(system, observers=[recorder], **options) as execution:
        execution.run(stop)
    wall = time.perf_counter() - started
    result = recorder.result()
    rates, vectors = np.linalg.eigh(M)
    exact = (np.exp(np.outer(result["time"], rates)) * (vectors.T @ x0)) @ vectors.T
    error = float(np.max(np.abs(np.c_[result["p.x"], result["q.x"]] - exact)))
    return execution, error, wall


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=5.0, help="simulated seconds (default 5)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_c_fmu(Path(tmp))
        print(f"coupled pair, {args.stop:g} s; error = max |x - expm(M t) x0|")
        print(f"{'tolerance':>10s} {'accepted':>9s} {'rejected':>9s} {'system steps':>13s} {'error':>10s} {'wall [s]':>9s}")
        for tolerance in (1e-2, 1e-3, 1e-4, 1e-5):
            execution, error, wall = run(fmu, args.stop, step=1e-3, tolerance=tolerance)
            s = execution.stepper
            print(f"{tolerance:10.0e} {s.accepted:9d} {s.rejected:9d} {s.system_steps:13d} {error:10.3g} {wall:9.2f}")
        print(f"\n{'fixed step':>10s} {'steps':>9s} {'error':>10s} {'wall [s]':>9s}")
        for h in (1e-2, 2e-3, 1e-3, 2e-4, 1e-4, 2e-5):   # each a divisor of the default stop
            execution, error, wall = run(fmu, args.stop, step=h)
            print(f"{h:10.0e} {execution.step_count:9d} {error:10.3g} {wall:9.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
