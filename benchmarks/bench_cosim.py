"""Benchmark of the co-simulation master and of the FMUs' two runtimes: prints its figures (no assertions).

    python benchmarks/bench_cosim.py [--stop 6] [--step 0.001] [--repeat 3]

Builds the three FMUs into a temporary folder in both runtimes, pythonfmu's (``NAME.fmu``,
``NAME-fmi3.fmu``) and the standalone C (``NAME-c.fmu``, ``NAME-c-fmi3.fmu``), and prints the
figures of the two side by side (the runs of the two interleaved, the best of ``--repeat`` kept):

- the closed loop (the paper's default scenario, noise on) with the ordered exchange (formerly gauss-seidel) and the default
  recorder (every output of every FMU, as ``dualarm simulate`` records them), for MIMO-FSMC and
  SMC, FMI 2.0. For each controller and runtime:

  - the wall time split into system description, set-up (extract + load + instantiate +
    initialize, i.e. ``Execution.initialize``), stepping (``Execution.run``) and close (terminate
    + free), and the stepping per communication step;
  - the real-time factor (simulated seconds / wall seconds) of the stepping and end to end
    (system description + set-up + stepping + close), with timing instrumentation off: the
    headline figures, best of ``--repeat`` runs, the first of them in brackets (the very first
    run of the process, MIMO-FSMC's, also pays for the first imports inside the FMUs and, of each
    runtime, for loading its binaries);
  - what writing the CSV result file costs on top (``dualarm simulate`` writes it);
  - ``--repeat`` more runs with ``Execution(timing=True)``, the fastest shown: the time spent
    inside each FMU's FMI calls (doStep, get, set) against the master's own time (exchange
    bookkeeping, observers) and the timing's own cost, per communication step;
  - the same FMUs stepped by ecos (the ecospy engine, if installed) in this process, MIMO-FSMC,
    recording nothing: the ratio of its stepping wall time to ours (which records everything);

- the same closed loop of the FMI 3.0 builds: its stepping per step and real-time factor beside
  the FMI 2.0 one, both runtimes, best of ``--repeat`` runs each;
- setting up the three FMUs (each kind: pythonfmu and standalone, FMI 2.0 and 3.0), the FMUs
  extracted and their modelDescriptions read beforehand, in two parts summed over the three:
  *load* (the binary loaded) and *set-up* (instantiate through exitInitializationMode: FMI 2.0
  fmi2Instantiate, fmi2SetupExperiment, fmi2EnterInitializationMode, fmi2ExitInitializationMode;
  FMI 3.0 fmi3InstantiateCoSimulation, fmi3EnterInitializationMode, fmi3ExitInitializationMode;
  the inputs at their start values), measured by two hosts:

  - fmpy (``fmpy_set_up.py``), whose load is ``FMU2Slave(...)``/``FMU3Slave(...)``: dlopen and
    fmpy's binding of every FMI function, mostly fmpy's own Python; in this process (after the
    runs above: best of ``--repeat`` rounds) and in fresh processes that import only fmpy before
    (``--repeat`` of them: the best and the median);
  - a small C host (``c/host.c``, compiled here), whose load is dlopen and dlsym of the functions
    it calls: each run a fresh process with no Python of its own (a pythonfmu FMU starts the
    build's), ``--repeat`` of them (the best and the median); in each, 20 rounds more of freeing
    and setting up the three again (the median), then 2000 doSteps of each FMU alone (the median
    of one: the FMU's own doStep, no Python host in the way);

- one MIMO-FSMC run end to end in a fresh process (``--fresh``) of each runtime, the fastest of
  ``--repeat`` processes each;
- ``dualarm simulate --controller both`` with the built FMUs, figures included, each run in a
  fresh process (``--repeat`` of them, the runtimes interleaved): the best and the median wall time;
- the floor: the cost of one call into an FMU that computes nothing (``trivial_slave.py``,
  built like the project's pythonfmu FMUs, its doStep taken by its entry point; and once built
  without its C twin, its doStep entering Python), called as the master calls, so the report
  shows how close to the limit the FMUs are;
- ours (ordered and Jacobi, the compiled loop and the Python loop), ecos and libcosim on the
  same FMUs side by side, both runtimes, the best of ``--repeat`` fresh processes each: wall and
  CPU time per step, the FMUs' share, the master's own time, the FMI call floor, and the ratios
  ecos/ours and libcosim/ours (``race.py``, which also runs alone).

The files are read from the page cache: a fresh process loads no file from disk.

``--fresh`` instead prints only the end-to-end figure of one MIMO-FSMC run in a fresh process
(the figure that counts a first run's imports and library loads), of the FMUs in ``--fmus``
(``--runtime``; without ``--fmus`` it builds them first, in that process).
"""
from __future__ import annotations

import argparse
import ctypes
import os
import platform
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fmus.packaging import build_all, build_fmu  # noqa: E402
import race  # noqa: E402
from orchestration.dualarm.closed_loop import closed_loop  # noqa: E402
from orchestration.master import Execution, TimeSeriesRecorder  # noqa: E402
from set_up_kinds import LABELS, RUNTIMES, report_set_up  # noqa: E402

CONTROLLERS = ("fsmc", "smc")
HERE = Path(__file__).resolve().parent


def run_once(fmu_dir: Path, controller: str, stop: float, step: float, timing: bool = False,
             fmi: int = 2, runtime: str = "python") -> dict:
    """One co-simulation of the FMI ``fmi`` FMUs of ``runtime``, timed phase by phase."""
    clock = time.perf_counter
    started = clock()
    system = closed_loop(fmu_dir, controller, fmi=fmi, runtime=runtime)
    recorder = TimeSeriesRecorder()  # all outputs, like `dualarm simulate`
    execution = Execution(system, 0.0, step, "ordered", [recorder], stop=stop, timing=timing)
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


def interleaved(repeat: int, run, runtimes=RUNTIMES) -> dict[str, list]:
    """``run(runtime)`` ``repeat`` times for each runtime, the runtimes taking turns (so that a
    change of the machine's load falls on both): runtime -> the results in order."""
    runs = {runtime: [] for runtime in runtimes}
    for _ in range(max(repeat, 1)):
        for runtime in runtimes:
            runs[runtime].append(run(runtime))
    return runs


def ecos_stepping(fmu_dir: Path, stop: float, step: float, runtime: str = "python") -> float | None:
    """Wall time of ecos stepping the MIMO-FSMC closed loop of ``runtime``'s FMUs (nothing
    recorded), or None without ecospy (the project's [test] extra; its library needs Debian's libtbb12)."""
    try:
        import ecospy
    except (ImportError, OSError):
        return None
    with ecospy.EcosSimulation(step_size=step, structure=race.ecos_structure(fmu_dir, runtime)) as simulation:
        if simulation.init() is False:
            raise RuntimeError(f"ecos init failed: {ecospy.EcosLib.get_last_error()}")
        started = time.perf_counter()
        simulation.step(round(stop / step))
        wall = time.perf_counter() - started
        simulation.terminate()
    return wall


def call_floor(out: Path, calls: int = 20000) -> dict[str, float]:
    """Microseconds per call into the trivial FMU, as the master calls (ctypes function pointers
    of fmpy's loaded library, C-typed arguments): doStep taken by the FMU's entry point, doStep
    that enters Python (the FMU built without its C twin), getReal of 8 values, setReal of 4."""
    native = _calls_into(build_fmu(HERE / "trivial_slave.py", out / "native", packages=[HERE / "nothing"]), calls)
    python = _calls_into(build_fmu(HERE / "trivial_slave.py", out / "python", packages=[HERE / "nothing"],
                                   native=False), calls)
    return {**native, "doStep into Python": python["doStep"]}


def _calls_into(path: Path, calls: int) -> dict[str, float]:
    """Microseconds per doStep, getReal of 8 values and setReal of 4 into the trivial FMU ``path``."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="floor")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    refs = {v.name: v.valueReference for v in md.modelVariables}
    outs = (ctypes.c_uint * 8)(*(refs[f"y[{i}]"] for i in range(1, 9)))
    ins = (ctypes.c_uint * 4)(*(refs[f"u[{i}]"] for i in range(1, 5)))
    buffer = (ctypes.c_double * 8)()
    c, eight, four = ctypes.c_void_p(fmu.component), ctypes.c_size_t(8), ctypes.c_size_t(4)
    do_step, get, set_ = (fmu.dll._FuncPtr((name, fmu.dll)) for name in ("fmi2DoStep", "fmi2GetReal", "fmi2SetReal"))
    point, size = ctypes.c_double(), ctypes.c_double(1e-3)
    steps = iter(range(10 ** 9))   # the FMU's time goes on across the repetitions
    clock = time.perf_counter

    def step():
        point.value = next(steps) * 1e-3
        if do_step(c, point, size, 1):
            raise RuntimeError("the trivial FMU's doStep failed")

    def per_call(action) -> float:
        best = float("inf")
        for _ in range(3):
            started = clock()
            for _ in range(calls):
                action()
            best = min(best, (clock() - started) / calls)
        return 1e6 * best

    times = {"doStep": per_call(step), "getReal x8": per_call(lambda: get(c, outs, eight, buffer)),
             "setReal x4": per_call(lambda: set_(c, ins, four, buffer))}
    fmu.terminate()
    fmu.freeInstance()
    return times


# ------------------------------------------------------------------ the closed loop

def timing_rows(report) -> dict[str, tuple[float, float, float | None]]:
    """A timing report's rows: name -> (us/step, share of the stepping, calls/step or None)."""
    rows = {name: (report.per_step_us(seconds), seconds / report.wall, report.calls[name] / report.steps)
            for name, seconds in report.fmu.items()}
    for name, seconds in (("master (own time)", report.master), ("timing (its own cost)", report.instrumentation),
                          ("total", report.wall)):
        rows[name] = (report.per_step_us(seconds), seconds / report.wall, None)
    return rows


def report_loop(fmu_dir: Path, controller: str, args) -> dict[str, float]:
    """The closed loop of ``controller`` in both runtimes (FMI 2.0), side by side; returns runtime
    -> the best stepping wall time."""
    runs = interleaved(args.repeat, lambda r: run_once(fmu_dir, controller, args.stop, args.step, runtime=r))
    best = {r: min(runs[r], key=lambda run: run["total"]) for r in RUNTIMES}
    first = {r: runs[r][0] for r in RUNTIMES}
    stepping = {r: min(run["step"] for run in runs[r]) for r in RUNTIMES}
    any_run = best["python"]
    sim, steps = any_run["simulated"], any_run["rows"] - 1
    print(f"\n{controller}: {any_run['rows']} rows x {any_run['columns']} columns; timing instrumentation off; "
          f"best of {len(runs['python'])} runs (the fastest end to end) [the first run], the runtimes' runs "
          f"interleaved")
    print(f"  {'':20s}{LABELS['python'] + ' (NAME.fmu)':>25s}{LABELS['c'] + ' (NAME-c.fmu)':>25s}")

    def line(label, value, note=""):
        cells = "".join(f" {value(best[r]):>12s} [{value(first[r]):>9s}]" for r in RUNTIMES)
        print(f"  {label:20s}{cells}   {note}".rstrip())

    for label, key, note in (
        ("system description", "describe", "(read the modelDescriptions, connect, check)"),
        ("set-up", "setup", "(extract, load, instantiate, initialize)"),
        ("stepping", "step", ""),
        ("close", "close", "(terminate, free)"),
        ("end to end", "total", ""),
    ):
        line(label, lambda run, key=key: f"{run[key]:.3f} s", note)
    line("stepping per step", lambda run: f"{1e6 * run['step'] / steps:.1f} us")
    line("real-time factor", lambda run: f"{sim / run['step']:.2f}", "stepping")
    line("", lambda run: f"{sim / run['total']:.2f}", "end to end")
    line("CSV result file", lambda run: f"{run['csv']:.3f} s", "more")
    line("", lambda run: f"{sim / (run['total'] + run['csv']):.2f}", "real-time factor, end to end with it")
    timed_runs = interleaved(args.repeat, lambda r: run_once(fmu_dir, controller, args.stop, args.step, timing=True,
                                                             runtime=r))
    timed = {r: min(timed_runs[r], key=lambda run: run["step"]) for r in RUNTIMES}
    print(f"  with timing=True (best of {len(timed_runs['python'])} each): stepping "
          + ", ".join(f"{LABELS[r]} {timed[r]['step']:.3f} s (real-time factor {sim / timed[r]['step']:.2f})"
                      for r in RUNTIMES) + "; where the stepping time went:")
    rows = {r: timing_rows(timed[r]["timing"]) for r in RUNTIMES}
    print(f"    {'':22s}" + "".join(f" {LABELS[r]:>29s}" for r in RUNTIMES))
    print(f"    {'':22s}" + "".join(f" {'us/step':>10s} {'share':>7s} {'calls/step':>10s}" for _ in RUNTIMES))
    for name in rows["python"]:
        cells = ""
        for r in RUNTIMES:
            us, share, calls = rows[r][name]
            cells += f" {us:10.2f} {100 * share:6.1f}% {'' if calls is None else f'{calls:.1f}':>10s}"
        print(f"    {name:22s}{cells}".rstrip())
    for r in RUNTIMES:
        for name, (solves, mean, most) in timed[r]["timing"].loops.items():
            print(f"    {LABELS[r]}: algebraic loop {name}: {solves} solves, iterations {mean:.2f} on average, "
                  f"{most} at most")
    if controller == "fsmc":
        ecos = interleaved(args.repeat, lambda r: ecos_stepping(fmu_dir, args.stop, args.step, r))
        print("  ecos stepping (ecospy not installed)" if None in ecos["python"] else
              f"  ecos stepping the same FMUs (recording nothing; best of {len(ecos['python'])}): "
              + ", ".join(f"{LABELS[r]} {min(ecos[r]):.3f} s, {min(ecos[r]) / stepping[r]:.2f} x ours"
                          for r in RUNTIMES))
    return stepping


def report_fmi3(fmu_dir: Path, args, stepping2: dict) -> None:
    """The FMI 3.0 closed loops' stepping beside the FMI 2.0 ones, both runtimes."""
    steps = round(args.stop / args.step)
    print(f"\nFMI 3.0 builds (NAME-fmi3.fmu, NAME-c-fmi3.fmu): stepping per step (real-time factor), "
          f"best of {max(args.repeat, 1)} runs each, the runtimes' runs interleaved")
    for controller in CONTROLLERS:
        runs = interleaved(args.repeat, lambda r: run_once(fmu_dir, controller, args.stop, args.step, fmi=3,
                                                           runtime=r)["step"])
        cells = []
        for fmi, stepping in ((3, {r: min(runs[r]) for r in RUNTIMES}), (2, stepping2[controller])):
            cells.append(f"FMI {fmi}.0 " + ", ".join(
                f"{LABELS[r]} {1e6 * stepping[r] / steps:.1f} us ({args.stop / stepping[r]:.2f})" for r in RUNTIMES))
        print(f"  {controller}: " + "; ".join(cells))


# ------------------------------------------------------------------ fresh processes

def simulate_command(fmu_dir: Path, out: Path, runtime: str = "python") -> tuple[float, float]:
    """Wall seconds and CPU seconds (user and system, its figure workers' included) of ``dualarm
    simulate --controller both --fmus fmu_dir --runtime runtime`` (figures included, written into
    the new folder ``out``) in a fresh process, as a user runs it."""
    command = [sys.executable, "-m", "orchestration.dualarm", "simulate", "--controller", "both",
               "--fmus", str(fmu_dir), "--runtime", runtime, "--out", str(out)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run(command, capture_output=True, check=True, cwd=HERE.parent)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime


#: How fresh_end_to_end's line gives its end-to-end seconds.
END_TO_END = re.compile(r"end to end ([0-9.]+) s")


def fresh_process(fmu_dir: Path, args, runtime: str) -> str:
    """The line of ``--fresh`` on the FMUs of ``runtime`` in ``fmu_dir``, run in a fresh process."""
    fresh = subprocess.run([sys.executable, __file__, "--fresh", "--stop", str(args.stop), "--step", str(args.step),
                            "--fmus", str(fmu_dir), "--runtime", runtime], capture_output=True, text=True, check=True)
    return fresh.stdout.strip()


def fresh_end_to_end(stop: float, step: float, fmu_dir: Path | None, runtime: str) -> None:
    """One MIMO-FSMC run, system description to close, timed in this (fresh) process, of the FMUs
    in ``fmu_dir`` (built first, here, if None)."""
    with tempfile.TemporaryDirectory() as tmp:
        if fmu_dir is None:
            fmu_dir = Path(tmp)
            build_all(fmu_dir, runtime=runtime)
        run = run_once(fmu_dir, "fsmc", stop, step, runtime=runtime)
    print(f"fresh process, fsmc, {LABELS[runtime]}: end to end {run['total']:.3f} s, real-time factor "
          f"{run['simulated'] / run['total']:.2f} (stepping {run['simulated'] / run['step']:.2f}; "
          f"set-up {run['setup']:.3f} s)")


def build(fmu_dir: Path) -> None:
    """The three FMUs of the four kinds into ``fmu_dir``, the build times printed."""
    times = {}
    for fmi in (2, 3):
        for runtime in ("c", "python"):   # the standalone first: a pythonfmu build stages copies of the library
            before = time.perf_counter()
            build_all(fmu_dir, fmi=fmi, runtime=runtime)
            times[fmi, runtime] = time.perf_counter() - before
    print("  building the three FMUs: " + ", ".join(
        f"FMI {fmi}.0 " + " and ".join(f"{LABELS[r]} {times[fmi, r]:.1f} s" for r in RUNTIMES) for fmi in (2, 3)))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=6.0, help="stop time [s] (default 6)")
    parser.add_argument("--step", type=float, default=1e-3, help="communication step [s] (default 0.001)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per controller and runtime, fresh processes per figure, set-up rounds: "
                             "best kept (default 3)")
    parser.add_argument("--fresh", action="store_true", help="only one MIMO-FSMC run in this fresh process")
    parser.add_argument("--fmus", type=Path, help="with --fresh: the folder of the built FMUs (default: build them)")
    parser.add_argument("--runtime", choices=RUNTIMES, default="python",
                        help="with --fresh: the FMUs' runtime (default python)")
    args = parser.parse_args(argv)
    if args.fresh:
        fresh_end_to_end(args.stop, args.step, args.fmus, args.runtime)
        return

    print(f"co-simulation benchmark: {args.stop:g} s at h = {args.step * 1e3:g} ms, ordered, "
          f"noise on, all outputs recorded; the pythonfmu FMUs and the standalone (C) FMUs side by side")
    print(f"  Python {platform.python_version()} on {platform.machine()}, "
          f"{len(os.sched_getaffinity(0))} CPU(s), load average {os.getloadavg()[0]:.2f} at the start")
    with tempfile.TemporaryDirectory() as tmp:
        fmu_dir = Path(tmp)
        build(fmu_dir)
        stepping = {controller: report_loop(fmu_dir, controller, args) for controller in CONTROLLERS}
        report_fmi3(fmu_dir, args, stepping)
        report_set_up(fmu_dir, fmu_dir / "set-up", args.repeat, args.step)
        fresh = interleaved(args.repeat, lambda r: fresh_process(fmu_dir, args, r))
        print(f"\none MIMO-FSMC run in a fresh process, the fastest of {len(fresh['python'])} each (--fresh):")
        for runtime in RUNTIMES:
            print(f"  {min(fresh[runtime], key=lambda line: float(END_TO_END.search(line).group(1)))}")
        outs = iter(range(10 ** 6))
        walls = interleaved(args.repeat, lambda r: simulate_command(fmu_dir, fmu_dir / f"simulate-{next(outs)}", r))
        print("dualarm simulate --controller both (built FMUs, figures included, a fresh process each, "
              "the runtimes interleaved), wall time (CPU time):")
        for r in RUNTIMES:
            best = min(walls[r])
            median = sorted(walls[r])[(len(walls[r]) - 1) // 2]
            print(f"  {LABELS[r]:10s} best {best[0]:.2f} s ({best[1]:.2f} s), median {median[0]:.2f} s "
                  f"({median[1]:.2f} s) of {len(walls[r])}")
        floor = call_floor(fmu_dir / "floor")
        print("\nfloor, one call into an FMU that computes nothing (trivial_slave.py), as the master calls: "
              + ", ".join(f"{name} {us:.2f} us" for name, us in floor.items()))
        per_step = floor["doStep"] * 3 + floor["getReal x8"] * 4 + floor["setReal x4"] * 3
        steps = round(args.stop / args.step)
        print(f"  the closed loop's 3 doSteps, 4 gets and 3 sets at that cost: {per_step:.1f} us per step "
              f"(real-time factor {1e6 * args.step / per_step:.0f}); ours (fsmc): "
              + ", ".join(f"{LABELS[r]} {1e6 * stepping['fsmc'][r] / steps:.1f} us" for r in RUNTIMES))
        race.report(fmu_dir, args.repeat, args.stop, args.step, floor_us=per_step,
                    trivial=next((fmu_dir / "floor" / "native").glob("*.fmu")))
    print(f"\nload average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
