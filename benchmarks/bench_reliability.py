"""Reliability at scale: repeated CLI runs, many Executions in one process, a long run's memory,
the result files' write throughput and the cost of FMUs out of process (prints its figures).

    python benchmarks/bench_reliability.py [--cli-runs 300] [--jobs 2] [--executions 3000]
        [--long-steps 1000000] [--long-runtime c] [--write-rows 200000]
        [--isolate-steps 5000] [--repeat 3]

Builds the three FMUs once into a temporary folder, then

1. runs ``dualarm simulate --controller both --stop 2 --fmus DIR`` ``--cli-runs`` times (``--jobs``
   at a time), each a fresh process that writes its CSVs and figures and exits, and counts the exit
   statuses: an abort at exit (glibc's heap checks, exit status 134) or any other failure is listed
   with the end of its stderr;
2. runs ``--executions`` Executions of the closed loop (MIMO-FSMC, 10 communication steps each: load,
   instantiate, initialize, step, close) one after the other in this process, as a study's worker
   does, and prints at checkpoints the resident memory, the number of memory mappings, the length
   of ``sys.path`` and the failures so far;
3. runs ``dualarm cosim`` on the closed loop exported as SSP (``--long-runtime`` FMUs, every output
   recorded: 68 columns) for ``--long-steps`` communication steps in a fresh process, as CSV and as
   Parquet, and prints each one's peak resident memory (``getrusage`` of that process), beside a
   run of 10 steps: the memory of the result streamed to its file does not grow with the run;
4. writes a result of 68 columns and ``--write-rows`` rows as the recorder streams it (chunks of
   10,000 rows), CSV and Parquet, and prints the throughput;
5. steps the closed loop ``--isolate-steps`` communication steps with its FMUs in this process and
   with each in a process of its own (``Execution(isolate=True)``, ``--isolate``), for both
   runtimes (the pythonfmu FMUs and the standalone C ones), the kinds taking turns ``--repeat``
   times (the best kept), and prints the time per step of each, the cost of isolation per step
   and per FMI call (the calls counted in a short run with ``timing=True``), and the set-up (load
   to exitInitializationMode) of each.

Each part is skipped with a count of 0. Exit status 1 if a run failed, an Execution raised, the
number of mappings grew by more than ``MAPPINGS_SLACK`` (a library mapped again per Execution
adds dozens each time; the allocator's arenas add a few once), the resident memory grew by
more than ``--max-rss-growth`` MiB, or the long run's peak exceeded ``--max-long-rss`` MiB.
"""
from __future__ import annotations

import argparse
import collections
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout, installed or not

from fmus.packaging import build_all  # noqa: E402
from orchestration.dualarm.closed_loop import closed_loop  # noqa: E402
from orchestration.dualarm.export import export_ssp  # noqa: E402
from orchestration.master import Execution  # noqa: E402
from orchestration.master.formats import open_stream  # noqa: E402
from orchestration.master.recorders import CHUNK_ROWS  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: Memory mappings the Executions may add after the first one (the leak added 39 per Execution).
MAPPINGS_SLACK = 10
DUALARM = [sys.executable, "-m", "orchestration.dualarm.cli"]   # run in ROOT: this checkout's code


def cli_runs(fmu_dir: Path, runs: int, jobs: int, work: Path) -> bool:
    """Part 1; True if every run exited 0."""
    print(f"\n{runs} runs of `dualarm simulate --controller both --stop 2` ({jobs} at a time)")

    started = time.perf_counter()
    done = collections.Counter()

    def one(i: int) -> tuple[int, str]:
        out = work / f"run{i}"
        process = subprocess.run([*DUALARM, "simulate", "--controller", "both", "--stop", "2",
                                  "--fmus", str(fmu_dir), "--out", str(out)],
                                 capture_output=True, text=True, cwd=ROOT)
        shutil.rmtree(out, ignore_errors=True)
        done[process.returncode] += 1
        if sum(done.values()) % 25 == 0:   # a figure so far, should the benchmark be stopped
            print(f"  {sum(done.values())} runs, exit statuses so far {dict(sorted(done.items()))}, "
                  f"{time.perf_counter() - started:.0f} s", flush=True)
        return process.returncode, process.stderr

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        results = list(pool.map(one, range(runs)))
    statuses = collections.Counter(status for status, _ in results)
    aborts = sum(1 for status, _ in results if status in (134, -6))
    print(f"  exit statuses: {dict(sorted(statuses.items()))}; aborts at exit: {aborts}; "
          f"{time.perf_counter() - started:.0f} s")
    for i, (status, stderr) in enumerate(results):
        if status != 0:
            print(f"  run {i}: exit status {status}; stderr ends:\n    "
                  + "\n    ".join(stderr.strip().splitlines()[-5:]))
    return statuses == collections.Counter({0: runs})


def _memory() -> tuple[float, int]:
    """Resident memory [MiB] and the number of memory mappings of this process (Linux)."""
    with open("/proc/self/status") as status:
        rss = next(int(line.split()[1]) for line in status if line.startswith("VmRSS:")) / 1024
    with open("/proc/self/maps") as maps:
        return rss, sum(1 for _ in maps)


def executions(fmu_dir: Path, count: int, max_rss_growth: float) -> bool:
    """Part 2; True if no Execution failed and neither memory nor mappings grew beyond their limits."""
    print(f"\n{count} Executions of the closed loop (MIMO-FSMC, 10 steps of 1 ms each) in this process")
    print("  " + " ".join(f"{title:>10s}" for title in
                          ("executions", "RSS [MiB]", "mappings", "sys.path", "failures", "ms each")))
    checkpoints = sorted({1, 10, 100, 1000, count, *range(500, count + 1, 500)} & set(range(1, count + 1)))
    failures, first, previous, last = 0, None, 0, time.perf_counter()
    for checkpoint in checkpoints:
        for n in range(previous + 1, checkpoint + 1):
            try:
                with Execution(closed_loop(fmu_dir, "fsmc"), step=1e-3) as execution:
                    execution.run(0.01)
            except Exception as exc:
                failures += 1
                print(f"  execution {n} failed: {exc}")
        now = time.perf_counter()
        rss, mappings = _memory()
        first = first or (rss, mappings)
        each = 1e3 * (now - last) / (checkpoint - previous)
        previous, last = checkpoint, now
        print(f"  {checkpoint:10d} {rss:10.1f} {mappings:10d} {len(sys.path):10d} {failures:10d} {each:10.1f}")
    rss, mappings = _memory()
    print(f"  growth after the first Execution: RSS {rss - first[0]:+.1f} MiB (at most {max_rss_growth:g} "
          f"allowed), mappings {mappings - first[1]:+d} (at most {MAPPINGS_SLACK})")
    return failures == 0 and rss - first[0] <= max_rss_growth and mappings - first[1] <= MAPPINGS_SLACK


def _peak_rss(argv: list[str]) -> tuple[int, float, float]:
    """Run ``argv``; its exit status, peak resident memory [MiB] (its own rusage from ``os.wait4``, Linux:
    KiB) and wall time [s]."""
    started = time.perf_counter()
    process = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    process.stderr.close()
    return process.returncode, usage.ru_maxrss / 1024, time.perf_counter() - started


def long_run(work: Path, steps: int, runtime: str, max_rss: float) -> bool:
    """Part 3; True if each long run exited 0 with a peak below ``max_rss`` MiB."""
    fmus = work / f"fmus-{runtime}"
    build_all(fmus, runtime=runtime)
    ssp = export_ssp(work / "loop.ssp", fmus, "fsmc", runtime=runtime)
    print(f"\n`dualarm cosim` of the closed loop ({runtime} FMUs, every output), peak resident memory")
    print("  " + " ".join(f"{title:>12s}" for title in ("steps", "format", "peak [MiB]", "wall [s]", "file [MB]")))
    ok = True
    for count in (10, steps):
        for fmt in ("csv", "parquet"):
            out = work / f"long.{fmt}"
            status, peak, wall = _peak_rss([*DUALARM, "cosim", str(ssp), "--stop", repr(count * 1e-3), "--step", "1e-3",
                                            "--out", str(out)])
            size = out.stat().st_size / 1e6 if out.exists() else float("nan")
            print(f"  {count:12d} {fmt:>12s} {peak:12.1f} {wall:12.1f} {size:12.1f}"
                  + ("" if status == 0 else f"  exit status {status}"), flush=True)
            ok &= status == 0 and (count != steps or peak < max_rss)
            out.unlink(missing_ok=True)
    return ok


def write_throughput(work: Path, rows: int) -> None:
    """Part 4: a 68-column result (66 Reals, a Boolean, time) written a chunk at a time."""
    dtype = np.dtype([("time", np.float64)] + [(f"plant.x[{j}]", np.float64) for j in range(66)]
                     + [("trajectory.grip", np.bool_)])
    rng = np.random.default_rng(0)
    data = np.empty(rows, dtype=dtype)
    data["time"] = np.arange(rows) * 1e-3
    for name in dtype.names[1:-1]:
        data[name] = rng.standard_normal(rows)
    data["trajectory.grip"] = data["time"] > 2.0
    print(f"\nwriting {rows} rows of 68 columns in chunks of {CHUNK_ROWS} rows")
    print("  " + " ".join(f"{title:>12s}" for title in ("format", "s", "rows/s", "MB/s", "file [MB]")))
    for fmt in ("csv", "parquet"):
        path = work / f"write.{fmt}"
        started = time.perf_counter()
        stream = open_stream(path, dtype, fmt)
        for start in range(0, rows, CHUNK_ROWS):
            stream.append(data[start:start + CHUNK_ROWS])
        stream.finish(complete=True)
        wall = time.perf_counter() - started
        size = path.stat().st_size / 1e6
        print(f"  {fmt:>12s} {wall:12.2f} {rows / wall:12.0f} {size / wall:12.1f} {size:12.1f}")
        path.unlink()


def _stepping(system, steps: int, isolate: bool) -> tuple[float, float]:
    """(seconds to initialize, seconds per step) of one run of ``steps`` steps (untimed: an
    isolated FMU's gets are then pipelined)."""
    started = time.perf_counter()
    with Execution(system, step=1e-3, isolate=isolate) as execution:
        execution.initialize()
        initialized = time.perf_counter()
        execution.run(steps * 1e-3)
        stepped = time.perf_counter()
    return initialized - started, (stepped - initialized) / steps


def _calls_per_step(system, steps: int = 10) -> int:
    with Execution(system, step=1e-3, timing=True) as execution:
        execution.run(steps * 1e-3)
        return round(sum(execution.timing().calls.values()) / steps)


def isolation_cost(fmu_dir: Path, steps: int, repeat: int) -> None:
    """Part 5: the closed loop's steps in this process and out of it, both runtimes."""
    print(f"\nthe cost of --isolate: {steps} steps of the closed loop (MIMO-FSMC, h = 1 ms), best of {repeat}")
    kinds = [(runtime, isolate) for runtime in ("python", "c") for isolate in (False, True)]
    best: dict = {}
    for _ in range(repeat):   # the kinds take turns: the machine's speed drifts within a run
        for runtime, isolate in kinds:
            figures = _stepping(closed_loop(fmu_dir, "fsmc", runtime=runtime), steps, isolate)
            best[runtime, isolate] = tuple(map(min, zip(best.get((runtime, isolate), figures), figures)))
    print("  " + " ".join(f"{title:>14s}" for title in ("runtime", "in-process", "isolated", "cost/step",
                                                        "calls/step", "cost/call", "set-up in", "set-up iso")))
    for runtime in ("python", "c"):
        (setup, inside), (setup_isolated, isolated) = best[runtime, False], best[runtime, True]
        cost, calls = isolated - inside, _calls_per_step(closed_loop(fmu_dir, "fsmc", runtime=runtime))
        print(f"  {runtime:>14s} {inside * 1e6:11.1f} us {isolated * 1e6:11.1f} us {cost * 1e6:11.1f} us "
              f"{calls:14d} {cost / calls * 1e6:11.2f} us {setup * 1e3:11.0f} ms {setup_isolated * 1e3:11.0f} ms")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cli-runs", type=int, default=300, help="CLI runs (default 300; 0 skips)")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="CLI runs at a time (default: cores)")
    parser.add_argument("--executions", type=int, default=3000,
                        help="Executions in this process (default 3000; 0 skips)")
    parser.add_argument("--max-rss-growth", type=float, default=100.0, metavar="MIB",
                        help="resident memory the Executions may add after the first one (default 100 MiB)")
    parser.add_argument("--long-steps", type=int, default=1_000_000,
                        help="communication steps of the long run (default 1e6; 0 skips)")
    parser.add_argument("--long-runtime", choices=("c", "python"), default="c",
                        help="the FMUs of the long run (default c: the standalone ones, the faster)")
    parser.add_argument("--max-long-rss", type=float, default=400.0, metavar="MIB",
                        help="the long run's peak resident memory allowed (default 400 MiB)")
    parser.add_argument("--write-rows", type=int, default=200_000,
                        help="rows of the write-throughput part (default 200000; 0 skips)")
    parser.add_argument("--isolate-steps", type=int, default=5000,
                        help="steps of the closed loop in and out of process (default 5000; 0 skips)")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each kind in part 3, the best kept (default 3)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_reliability_") as tmp:
        fmu_dir = Path(tmp, "fmus")
        build_all(fmu_dir)
        ok = True
        if args.cli_runs > 0:
            ok &= cli_runs(fmu_dir, args.cli_runs, max(args.jobs, 1), Path(tmp))
        if args.executions > 0:
            ok &= executions(fmu_dir, args.executions, args.max_rss_growth)
        if args.long_steps > 0:
            ok &= long_run(Path(tmp), args.long_steps, args.long_runtime, args.max_long_rss)
        if args.write_rows > 0:
            write_throughput(Path(tmp), args.write_rows)
        if args.isolate_steps > 0:
            build_all(fmu_dir, runtime="c")
            isolation_cost(fmu_dir, args.isolate_steps, max(args.repeat, 1))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
