"""Benchmark of ``dualarm study`` on Dask: throughput with 1 and 2 workers, scheduler overhead.

    python benchmarks/bench_study.py [--runs 16] [--stop 3] [--noop 200]

Builds the FMUs, then for 1 and for 2 workers starts the study's LocalCluster
(:func:`orchestration.dualarm.study.runner.local_cluster`), warms every worker up with one
short run (the first Execution of a process loads the FMUs' Python), and runs a study of
``--runs`` SMC runs of ``--stop`` simulated seconds (a grid of plant.mu) through the same code
as ``dualarm study`` (:func:`~orchestration.dualarm.study.runner.run_all`). It prints

- the throughput in runs per minute with 1 and with 2 workers and their ratio (target >= 1.7
  on a 2-core machine: the client, the scheduler and the nannies share the cores with the
  workers);
- the same ratio for two plain processes running the same runs side by side, without Dask
  (``concurrent.futures`` with spawned processes): what the machine itself allows. A machine
  whose two CPUs are busy elsewhere, or share one core, cannot give Dask more; the ratio of the
  two ratios is Dask's parallel efficiency;
- the scheduler overhead per run: (a) ``--noop`` tasks that return a row at once, on 1 worker,
  i.e. submission, scheduling, the result's way back and the client's bookkeeping; (b) with
  1 worker, the study's wall time per run minus the mean wall time the runs measured themselves.
  Both against a run of 1 s (target under 5 %, 50 ms).
"""
from __future__ import annotations

import argparse
import multiprocessing
import platform
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fmus.packaging import build_all  # noqa: E402
from orchestration.dualarm.closed_loop import fmu_paths  # noqa: E402
from orchestration.dualarm.study import rows  # noqa: E402
from orchestration.dualarm.study.design import Run, Study, parse_grid  # noqa: E402
from orchestration.dualarm.study.execute import execute  # noqa: E402
from orchestration.dualarm.study.runner import local_cluster, run_all  # noqa: E402
from orchestration.dualarm.study.shipping import FmuShipment, read_fmus  # noqa: E402


def noop(run, fmu_dir, worker=""):
    """A task that runs nothing: its row at once."""
    return rows.row(run, "ok", worker=worker)


def sequential(fmu_dir: str, runs: int, stop: float) -> float:
    """Seconds for ``runs`` runs one after the other in this process, after a warm-up run."""
    study = Study(grid=(parse_grid(f"plant.mu=0.2:0.6:{runs}"),), controllers=("smc",), stop=stop)
    execute(Run("smc", (), 0, 0.01, 1e-3), fmu_dir)
    started = time.perf_counter()
    for run in study.runs():
        execute(run, fmu_dir)
    return time.perf_counter() - started


def machine_ratio(fmu_dir: str, runs: int, stop: float) -> float:
    """Throughput of two processes side by side over one alone, without Dask."""
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=2, mp_context=context) as pool:
        alone = pool.submit(sequential, fmu_dir, runs, stop).result()
        both = [f.result() for f in [pool.submit(sequential, fmu_dir, runs, stop) for _ in range(2)]]
    return (2 * runs / max(both)) / (runs / alone)


def measure(workers: int, shipment: FmuShipment, runs: int, stop: float, noops: int) -> dict:
    from distributed import Client

    started = time.perf_counter()
    cluster = local_cluster(workers)
    client = Client(cluster)
    up = time.perf_counter() - started
    try:
        warm = Study(grid=(parse_grid(f"plant.mu=0.3:0.4:{workers}"),) if workers > 1 else (), controllers=("smc",),
                     stop=0.01)
        run_all(client, warm.runs(), shipment, lambda row: None)
        study = Study(grid=(parse_grid(f"plant.mu=0.2:0.6:{runs}"),), controllers=("smc",), stop=stop)
        done: list[dict] = []
        outcome = run_all(client, study.runs(), shipment, done.append)
        result = {"up": up, "elapsed": outcome.elapsed, "runs": len(done),
                  "run_wall": statistics.mean(r["wall_time_s"] for r in done)}
        if noops:
            empty = Study(grid=(parse_grid(f"plant.mu=0.1:0.9:{noops}"),), controllers=("smc",), stop=stop)
            nothing: list[dict] = []
            result["noop"] = run_all(client, empty.runs(), shipment, nothing.append, task=noop).elapsed / noops
            done += nothing
        bad = [r for r in done if r["status"] != "ok"]
        if bad:
            raise RuntimeError(f"{len(bad)} runs failed: {bad[0]['message']}")
        return result
    finally:
        client.close()
        cluster.close()


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=16, help="runs of the timed study (default 16)")
    parser.add_argument("--stop", type=float, default=3.0,
                        help="simulated seconds per run (default 3: about 1 s of wall time a run)")
    parser.add_argument("--noop", type=int, default=200, help="no-op tasks for the overhead (default 200)")
    args = parser.parse_args(argv)
    print(f"study benchmark: {args.runs} SMC runs of {args.stop:g} s at h = 1 ms; Python "
          f"{platform.python_version()}, {len(__import__('os').sched_getaffinity(0))} CPU(s)")
    with tempfile.TemporaryDirectory() as tmp:
        build_all(Path(tmp))
        shipment = FmuShipment(read_fmus(fmu_paths(tmp)))
        one = measure(1, shipment, args.runs, args.stop, args.noop)
        two = measure(2, shipment, args.runs, args.stop, 0)
        machine = machine_ratio(tmp, max(args.runs // 4, 2), args.stop)
    for n, m in ((1, one), (2, two)):
        print(f"  {n} worker{'s' * (n > 1)}: {60 * m['runs'] / m['elapsed']:6.1f} runs/min ({m['runs']} runs in "
              f"{m['elapsed']:.2f} s; a run {m['run_wall']:.3f} s in its worker; cluster up in {m['up']:.2f} s)")
    ratio = (one["elapsed"] / one["runs"]) / (two["elapsed"] / two["runs"])
    print(f"  ratio 2 workers / 1 worker: {ratio:.2f} (target >= 1.7)")
    print(f"  the machine: 2 plain processes side by side / 1 alone, no Dask: {machine:.2f}; "
          f"Dask's parallel efficiency {ratio / machine:.0%}")
    per_run = one["elapsed"] / one["runs"] - one["run_wall"]
    if "noop" in one:
        print(f"  scheduler overhead per run, no-op tasks: {1e3 * one['noop']:.1f} ms "
              f"({100 * one['noop'] / 1.0:.2f} % of a 1 s run; target < 5 %)")
    print(f"  study wall time per run beyond the run's own (1 worker): {1e3 * per_run:.1f} ms "
          f"({100 * per_run / 1.0:.2f} % of a 1 s run)")


if __name__ == "__main__":
    main()
