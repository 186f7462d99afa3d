"""Benchmark of the co-simulation master: prints its figures (no assertions).

    python benchmarks/bench_cosim.py [--stop 6] [--step 0.001] [--repeat 3]

Builds the three FMUs into a temporary folder, then co-simulates the closed loop (the paper's
default scenario, noise on) with Gauss-Seidel and the default recorder (every output of every
FMU, as ``dualarm simulate`` records them), for MIMO-FSMC and SMC. For each controller it prints

- the wall time split into set-up (extract + load + instantiate + initialize, i.e.
  ``Execution.initialize``), stepping (``Execution.run``), and close (terminate + free);
- the real-time factor (simulated seconds / wall seconds) of the stepping and end to end
  (system description + set-up + stepping + close), with timing instrumentation off: the
  headline figures, best of ``--repeat`` runs, the first of them in brackets (the very first
  run of the process, MIMO-FSMC's, also pays for the first imports inside the FMUs);
- what writing the CSV result file costs on top (``dualarm simulate`` writes it);
- one more run with ``Execution(timing=True)``: the time spent inside each FMU's FMI calls
  (doStep, get, set) against the master's own time (exchange bookkeeping, observers).
"""
from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fmus.build import build_all  # noqa: E402
from orchestration.dualarm.closed_loop import closed_loop  # noqa: E402
from orchestration.master import Execution, TimeSeriesRecorder  # noqa: E402

CONTROLLERS = ("fsmc", "smc")


def run_once(fmu_dir: Path, controller: str, stop: float, step: float, timing: bool = False) -> dict:
    """One co-simulation, timed phase by phase."""
    clock = time.perf_counter
    started = clock()
    system = closed_loop(fmu_dir, controller)
    recorder = TimeSeriesRecorder()  # all outputs, like `dualarm simulate`
    execution = Execution(system, 0.0, step, "gauss-seidel", [recorder], stop=stop, timing=timing)
    described = clock()
    try:
        execution.initialize()
        initialized = clock()
        execution.run(stop)
        stepped = clock()
        report = execution.timing() if timing else None
    finally:
        execution.close()
    closed = clock()
    result = recorder.result()
    with tempfile.TemporaryDirectory() as tmp:
        before = clock()
        recorder.write_csv(Path(tmp) / f"{controller}.csv")
        csv = clock() - before
    simulated = float(result["time"][-1] - result["time"][0])
    return {
        "describe": described - started, "setup": initialized - described,
        "step": stepped - initialized, "close": closed - stepped, "total": closed - started,
        "csv": csv, "simulated": simulated, "rows": len(result),
        "columns": len(result.dtype.names) - 1, "timing": report,
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=6.0, help="stop time [s] (default 6)")
    parser.add_argument("--step", type=float, default=1e-3, help="communication step [s] (default 0.001)")
    parser.add_argument("--repeat", type=int, default=3, help="untimed runs per controller, best kept (default 3)")
    args = parser.parse_args(argv)

    print(f"co-simulation benchmark: {args.stop:g} s at h = {args.step * 1e3:g} ms, gauss-seidel, "
          f"noise on, all outputs recorded")
    print(f"  Python {platform.python_version()} on {platform.machine()}, "
          f"{len(__import__('os').sched_getaffinity(0))} CPU(s)")
    with tempfile.TemporaryDirectory() as tmp:
        before = time.perf_counter()
        fmu_dir = Path(tmp)
        build_all(fmu_dir)
        print(f"  building the three FMUs: {time.perf_counter() - before:.2f} s")
        for controller in CONTROLLERS:
            runs = [run_once(fmu_dir, controller, args.stop, args.step) for _ in range(max(args.repeat, 1))]
            best = min(runs, key=lambda r: r["total"])
            sim = best["simulated"]
            print(f"\n{controller}: {best['rows']} rows x {best['columns']} columns; "
                  f"timing instrumentation off; best of {len(runs)} runs [first run]")
            first = runs[0]
            for label, key, note in (
                ("system description", "describe", "(read the modelDescriptions, connect, check)"),
                ("set-up", "setup", "(extract, load, instantiate, initialize)"),
                ("stepping", "step", f"({1e6 * best['step'] / (best['rows'] - 1):.0f} us/step)"),
                ("close", "close", "(terminate, free)"),
                ("end to end", "total", ""),
            ):
                print(f"  {label:20s} {best[key]:7.3f} s  [{first[key]:7.3f} s]   {note}")
            print(f"  real-time factor     stepping {sim / best['step']:5.2f} [{sim / first['step']:5.2f}]   "
                  f"end to end {sim / best['total']:5.2f} [{sim / first['total']:5.2f}]")
            print(f"  CSV result file      {best['csv']:7.3f} s more; end to end with it: real-time factor "
                  f"{sim / (best['total'] + best['csv']):5.2f} [{sim / (first['total'] + first['csv']):5.2f}]")
            timed = run_once(fmu_dir, controller, args.stop, args.step, timing=True)
            print(f"  with timing=True: stepping {timed['step']:.3f} s "
                  f"(real-time factor {sim / timed['step']:.2f}); where the stepping time went:")
            print("    " + str(timed["timing"]).replace("\n", "\n    "))


if __name__ == "__main__":
    main()
