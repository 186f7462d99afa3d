"""Benchmark of ``dualarm study`` on Dask: runs/min against the stepping-only bound, set-up per run,
worker RSS over a long study.

    python benchmarks/bench_study.py [--runs 400] [--stop 3] [--workers 2] [--long 3000] [--long-stop 0.05]
                                     [--repeat 3] [--runtime python|c|both]

Builds the FMUs (FMI 2.0, pythonfmu's and the standalone ones), and for each runtime starts the study's LocalCluster of ``--workers`` workers
(:func:`orchestration.dualarm.study.runner.local_cluster`) and warms every worker up with a short
run (its first run loads the FMUs' Python). Then, in this one sitting:

- **the stepping-only bound**: on every worker at once (both cores busy, as in the study), the
  Execution of a run initialized beforehand and timed only while it steps, the median of a few
  runs; the bound is what the workers would do if a run were its steps alone,
  ``sum(60 / t_step)`` runs/min. It is measured before the runs and after each run of them, of
  the whole command and of the command alone (on a cluster of its own): each rate below is taken
  against the faster of the two sittings beside it, so that the machine's speed changing
  meanwhile (it does, by half, from one minute to the next on the 2-core machine) does not
  favour it;
- **the set-up per run**: on every worker, in turns with those runs, a study's run of the same
  (:func:`~orchestration.dualarm.study.execute.execute`: describing the loop, resetting and
  initializing it, the steps, the metrics) minus the steps, medians (target: at most 3 ms);
- **the runs**: a study of ``--runs`` SMC runs of ``--stop`` simulated seconds (a grid of plant.mu)
  through :func:`~orchestration.dualarm.study.runner.run_all`, as ``dualarm study`` runs it:
  runs/min and its ratio to the bound, the best of ``--repeat`` runs;
- **the whole command**: ``dualarm study --workers N --fmus DIR`` with the same runs, end to end
  in this process (its own cluster started and closed, the table and the figure written; the
  interpreter's start and the imports are not in it): runs/min and its ratio to the bound, the
  best of ``--repeat`` runs (issue 21's target: at least 0.7 for 400 runs of 3 s on 2 workers);
  and the same command alone, ``python -m orchestration.dualarm study`` in a process of its own,
  timed from its start to its exit, the best of ``--repeat``;
- **worker RSS over a long study**: ``--long`` runs of ``--long-stop`` simulated seconds on a
  cluster of its own, every worker's resident set sampled as the rows come back: the growth per
  1,000 runs after the first tenth (the workers' loaded loops kept, nothing should grow).

Figures depend on the machine's load: measure on a quiet one.
"""
from __future__ import annotations

import argparse
import contextlib
import functools
import io
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fmus.packaging import build_all  # noqa: E402
from orchestration.dualarm.closed_loop import closed_loop, fmu_paths  # noqa: E402
from orchestration.dualarm.study.design import Run, Study, parse_grid  # noqa: E402
from orchestration.dualarm.study.execute import RECORDED, execute  # noqa: E402
from orchestration.dualarm.study.runner import local_cluster, run_all  # noqa: E402
from orchestration.dualarm.study.shipping import FmuShipment, read_fmus  # noqa: E402
from orchestration.master import Execution, TimeSeriesRecorder  # noqa: E402
from distributed import Client  # noqa: E402


def worker_times(fmu_dir: str, stop: float, runtime: str = "python", repeat: int = 9) -> tuple[float, float]:
    """(steps, run): the seconds a run of ``stop`` s spends stepping (its loop set up beforehand,
    as a study's worker keeps it, timed from its first step to its last) and the wall time of a
    study's run of it (:func:`~orchestration.dualarm.study.execute.execute`, which a worker runs),
    each the median of ``repeat``, taken in turns."""
    system = closed_loop(fmu_dir, "smc", runtime=runtime)
    steps, runs = [], []
    with Execution(system, 0.0, 1e-3, "ordered", [TimeSeriesRecorder(RECORDED)], stop=stop) as execution:
        for i in range(repeat):
            execution.reset()
            execution.initialize()
            started = time.perf_counter()
            execution.run(stop)
            steps.append(time.perf_counter() - started)
            runs.append(execute(Run("smc", (("plant.mu", 0.3 + 1e-3 * i),), i, stop, 1e-3), fmu_dir,
                                runtime=runtime)["wall_time_s"])
    return statistics.median(steps), statistics.median(runs)


def resident_set() -> int:
    """This process's resident set [bytes]."""
    import psutil

    return psutil.Process().memory_info().rss


def study_of(runs: int, stop: float) -> Study:
    return Study(grid=(parse_grid(f"plant.mu=0.2:0.6:{runs}"),), controllers=("smc",), stop=stop)


def check(rows: list[dict]) -> None:
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        raise RuntimeError(f"{len(bad)} runs failed: {bad[0]['message']}")


def sitting(client, fmu_dir: str, stop: float, runtime: str) -> dict:
    """Every worker's (steps, run) of :func:`worker_times`, measured on all of them at once."""
    return client.run(worker_times, fmu_dir, stop, runtime)


def bound(*sittings: dict) -> tuple[float, float, float]:
    """(runs/min, seconds of steps a run, set-up a run) of the workers in the faster of the
    ``sittings`` each (the machine's load may change from one to the next): the bound is what the
    workers would do if a run were its steps alone, ``sum(60 / t_step)``."""
    times = [min((s[worker] for s in sittings if worker in s), key=lambda t: t[0]) for worker in sittings[0]]
    return (sum(60.0 / step for step, _ in times), statistics.mean(step for step, _ in times),
            statistics.mean(run - step for step, run in times))


def runs_rate(client, shipment: FmuShipment, runs: int, stop: float, runtime: str) -> tuple[float, int]:
    """(runs/min, workers) of a study's runs through run_all."""
    rows: list[dict] = []
    outcome = run_all(client, study_of(runs, stop).runs(), shipment, rows.append,
                      task=functools.partial(execute, runtime=runtime))
    check(rows)
    return 60.0 * len(rows) / outcome.elapsed, outcome.workers


def whole_command(fmu_dir: str, workers: int, runs: int, stop: float, runtime: str) -> float:
    """runs/min of ``dualarm study`` end to end (its cluster, its table and figure included), in
    this process with the command's modules imported before the clock starts, for either runtime
    alike (:func:`fresh_command` counts the imports)."""
    # imported here: the workers of the clusters this script starts run its top level again (on Python 3.11
    # multiprocessing imports the main module in every process it starts), which then imports only what
    # their fork server has imported already, as the dualarm command's does
    from orchestration.dualarm import cli
    from orchestration.dualarm.study import figures, report, scheduler, table  # noqa: F401
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            code = cli.main(["study", "--workers", str(workers), "--fmus", fmu_dir, "--runtime", runtime,
                             "--controller", "smc",
                             "--grid", f"plant.mu=0.2:0.6:{runs}", "--stop", repr(stop), "--out", out])
        elapsed = time.perf_counter() - started
    if code != 0:
        raise RuntimeError(f"dualarm study exited {code}")
    return 60.0 * runs / elapsed


def fresh_command(fmu_dir: str, workers: int, runs: int, stop: float, runtime: str) -> float:
    """runs/min of ``python -m orchestration.dualarm study`` in a process of its own, from its
    start to its exit (the interpreter's start and the imports included)."""
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        subprocess.run([sys.executable, "-m", "orchestration.dualarm", "study", "--workers", str(workers),
                        "--fmus", fmu_dir, "--runtime", runtime, "--controller", "smc",
                        "--grid", f"plant.mu=0.2:0.6:{runs}", "--stop", repr(stop), "--out", out],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return 60.0 * runs / (time.perf_counter() - started)


def long_study(client, shipment: FmuShipment, runs: int, stop: float, runtime: str) -> dict:
    """Every worker's RSS as the rows of ``runs`` short runs come back: (rows done, MiB) samples."""
    samples: list[tuple[int, float]] = []
    rows: list[dict] = []
    every = max(runs // 20, 1)

    def on_row(row):
        rows.append(row)
        if len(rows) % every == 0:
            samples.append((len(rows), max(client.run(resident_set).values()) / 2**20))

    outcome = run_all(client, study_of(runs, stop).runs(), shipment, on_row, task=functools.partial(execute, runtime=runtime))
    check(rows)
    start = next((s for s in samples if s[0] >= runs // 10), samples[0])
    end = samples[-1]
    slope = (end[1] - start[1]) * 2**10 / max(end[0] - start[0], 1) * 1000   # kB a 1,000 runs
    return {"samples": samples, "slope_kb": slope, "first": samples[0][1], "last": end[1],
            "rate": 60.0 * runs / outcome.elapsed}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=400, help="runs of the timed study (default 400)")
    parser.add_argument("--stop", type=float, default=3.0, help="simulated seconds a run (default 3)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--long", type=int, default=3000, help="runs of the long study (default 3000; 0: none)")
    parser.add_argument("--long-stop", type=float, default=0.05, help="simulated seconds a long-study run")
    parser.add_argument("--repeat", type=int, default=3,
                        help="runs of each rate (run_all, the whole command, the command alone), the best kept (default 3)")
    parser.add_argument("--runtime", choices=("python", "c", "both"), default="both",
                        help="the FMUs' runtime: pythonfmu's, the standalone ones, or both in turn (default both)")
    args = parser.parse_args(argv)
    print(f"study benchmark: {args.runs} SMC runs of {args.stop:g} s at h = 1 ms on {args.workers} workers; "
          f"Python {platform.python_version()}, {len(os.sched_getaffinity(0))} CPU(s)")
    runtimes = ("python", "c") if args.runtime == "both" else (args.runtime,)
    with tempfile.TemporaryDirectory() as tmp:
        for runtime in runtimes:
            build_all(Path(tmp), runtime=runtime)
        for runtime in runtimes:
            measure(tmp, runtime, args)


def warm(client, shipment: FmuShipment, workers: int, runtime: str) -> None:
    """A short run on every worker: its first loads the FMUs' Python."""
    run_all(client, study_of(2 * workers, 0.01).runs(), shipment, lambda row: None, batch=1,
            task=functools.partial(execute, runtime=runtime))


def fresh_sitting(shipment: FmuShipment, tmp: str, args, runtime: str) -> dict:
    """A sitting of the bound on a cluster of its own, warmed up first."""
    with local_cluster(args.workers) as cluster, Client(cluster) as client:
        warm(client, shipment, args.workers, runtime)
        return sitting(client, tmp, args.stop, runtime)


def best_between(rate: Callable[[], tuple], sit: Callable[[], dict], last: dict, repeat: int) -> tuple[tuple, dict]:
    """The best of ``repeat`` calls of ``rate`` (runs/min, then anything else it gives), each
    between two sittings of the bound (``last``, then ``sit()`` after it) and taken against the
    faster of them: ((fraction of the bound, runs/min, ...), the last sitting)."""
    best = None
    for _ in range(repeat):
        runs_per_minute, *other = rate()
        sat = sit()
        taken = (runs_per_minute / bound(last, sat)[0], runs_per_minute, *other)
        best = taken if best is None or taken[0] > best[0] else best
        last = sat
    return best, last


def measure(tmp: str, runtime: str, args) -> None:
    """One runtime's figures: the study through run_all, the whole command and the command alone,
    each the best of ``--repeat`` runs, each run between two sittings of the bound (the whole
    command's and the command alone's on clusters of their own) and taken against the faster of
    them; then the long study. The bound printed is the faster of the first and the last sitting
    beside the runs."""
    shipment = FmuShipment(read_fmus(fmu_paths(tmp, runtime=runtime)))
    with local_cluster(args.workers) as cluster, Client(cluster) as client:
        warm(client, shipment, args.workers, runtime)
        first = sitting(client, tmp, args.stop, runtime)
        (ratio, rate, workers), last = best_between(
            lambda: runs_rate(client, shipment, args.runs, args.stop, runtime),
            lambda: sitting(client, tmp, args.stop, runtime), first, args.repeat)
    runs_bound, step, set_up = bound(first, last)
    sit = functools.partial(fresh_sitting, shipment, tmp, args, runtime)
    (command_ratio, command), last = best_between(
        lambda: (whole_command(tmp, args.workers, args.runs, args.stop, runtime),), sit, last, args.repeat)
    (fresh_ratio, fresh), _ = best_between(
        lambda: (fresh_command(tmp, args.workers, args.runs, args.stop, runtime),), sit, last, args.repeat)
    print(f"{runtime} runtime ({'pythonfmu' if runtime == 'python' else 'standalone'} FMUs):")
    print(f"  stepping-only bound: {runs_bound:7.1f} runs/min ({1e3 * step:.1f} ms of steps a run, "
          f"{1e6 * step / (args.stop / 1e-3):.1f} us a step, every worker at once)")
    print(f"  the runs (run_all): {rate:7.1f} runs/min = {ratio:.2f} of the bound beside it, on {workers} workers")
    print(f"  the whole command:  {command:7.1f} runs/min = {command_ratio:.2f} of the bound beside it "
          f"(its cluster, table and figure included; target >= 0.7)")
    print(f"  the command alone:  {fresh:7.1f} runs/min = {fresh_ratio:.2f} of the bound beside it "
          f"(a process of its own: Python's start and the imports too)")
    print(f"  set-up per run: {1e3 * set_up:.2f} ms (a study's run in a worker minus its steps, "
          f"medians taken in turns; target <= 3 ms)")
    if args.long:
        with local_cluster(args.workers) as cluster, Client(cluster) as client:
            warm(client, shipment, args.workers, runtime)
            long = long_study(client, shipment, args.long, args.long_stop, runtime)
        print(f"  worker RSS over {args.long} runs of {args.long_stop:g} s ({long['rate']:.0f} runs/min): "
              f"{long['first']:.1f} MiB -> {long['last']:.1f} MiB, {long['slope_kb']:+.1f} kB a 1,000 runs "
              f"after the first tenth")


if __name__ == "__main__":
    main()
