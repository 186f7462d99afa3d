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
- ``--repeat`` more runs with ``Execution(timing=True)``, the fastest shown: the time spent
  inside each FMU's FMI calls (doStep, get, set) against the master's own time (exchange
  bookkeeping, observers) and the timing's own cost;
- the same FMUs stepped by ecos (the ecospy engine, if installed) in this process, MIMO-FSMC,
  recording nothing: the ratio of its stepping wall time to ours (which records everything);
- the floor: the cost of one call into an FMU that computes nothing (``trivial_slave.py``,
  built like the project's FMUs, its doStep taken by its entry point; and once built without
  its C twin, its doStep entering Python), called as the master calls, so the report shows how
  close to the limit the FMUs are;
- the same closed loop of the FMI 3.0 builds of the FMUs (``NAME-fmi3.fmu``): its stepping
  real-time factor beside the FMI 2.0 one, best of ``--repeat`` runs each;
- ``dualarm simulate --controller both`` with the built FMUs, figures included, each run in a
  fresh process (``--repeat`` of them): the best and the median wall time.

``--fresh`` instead prints only the end-to-end figure of one MIMO-FSMC run in a fresh process
(the figure that counts a first run's imports and library loads).
"""
from __future__ import annotations

import argparse
import ctypes
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fmus.packaging import build_all, build_fmu  # noqa: E402
from orchestration.dualarm.closed_loop import closed_loop  # noqa: E402
from orchestration.master import Execution, TimeSeriesRecorder  # noqa: E402

CONTROLLERS = ("fsmc", "smc")
HERE = Path(__file__).resolve().parent


def run_once(fmu_dir: Path, controller: str, stop: float, step: float, timing: bool = False,
             fmi: int = 2) -> dict:
    """One co-simulation of the FMI ``fmi`` FMUs, timed phase by phase."""
    clock = time.perf_counter
    started = clock()
    system = closed_loop(fmu_dir, controller, fmi=fmi)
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


def ecos_stepping(fmu_dir: Path, stop: float, step: float) -> float | None:
    """Wall time of ecos stepping the MIMO-FSMC closed loop (nothing recorded), or None without
    ecospy (the project's [test] extra; its library needs Debian's libtbb12)."""
    try:
        import ecospy
    except (ImportError, OSError):
        return None
    ecospy.EcosLib.set_log_level("warn")
    system = closed_loop(fmu_dir, "fsmc")
    structure = ecospy.EcosSimulationStructure()
    for component in system.components():
        structure.add_model(component.name, str(component.fmu_path))
    connect = {"Real": structure.make_real_connection, "Boolean": structure.make_bool_connection}
    for c in system.connections:
        connect[system.variable(c.source).type](f"{c.source.instance}::{c.source.name}",
                                                f"{c.target.instance}::{c.target.name}")
    with ecospy.EcosSimulation(step_size=step, structure=structure) as simulation:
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


def simulate_command(fmu_dir: Path, out: Path, repeat: int) -> list[float]:
    """Wall seconds of ``dualarm simulate --controller both --fmus fmu_dir`` (figures included),
    each in a fresh process, as a user runs it."""
    walls = []
    for i in range(repeat):
        command = [sys.executable, "-m", "orchestration.dualarm", "simulate", "--controller", "both",
                   "--fmus", str(fmu_dir), "--out", str(out / f"run{i}")]
        started = time.perf_counter()
        subprocess.run(command, capture_output=True, check=True, cwd=HERE.parent)
        walls.append(time.perf_counter() - started)
    return walls


def fresh_end_to_end(stop: float, step: float) -> None:
    """One MIMO-FSMC run, system description to close, timed in this (fresh) process."""
    with tempfile.TemporaryDirectory() as tmp:
        build_all(Path(tmp))
        run = run_once(Path(tmp), "fsmc", stop, step)
    print(f"fresh process, fsmc: end to end {run['total']:.3f} s, real-time factor "
          f"{run['simulated'] / run['total']:.2f} (stepping {run['simulated'] / run['step']:.2f})")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=6.0, help="stop time [s] (default 6)")
    parser.add_argument("--step", type=float, default=1e-3, help="communication step [s] (default 0.001)")
    parser.add_argument("--repeat", type=int, default=3, help="untimed runs per controller, best kept (default 3)")
    parser.add_argument("--fresh", action="store_true", help="only one MIMO-FSMC run in this fresh process")
    args = parser.parse_args(argv)
    if args.fresh:
        fresh_end_to_end(args.stop, args.step)
        return

    print(f"co-simulation benchmark: {args.stop:g} s at h = {args.step * 1e3:g} ms, gauss-seidel, "
          f"noise on, all outputs recorded")
    print(f"  Python {platform.python_version()} on {platform.machine()}, "
          f"{len(__import__('os').sched_getaffinity(0))} CPU(s)")
    with tempfile.TemporaryDirectory() as tmp:
        before = time.perf_counter()
        fmu_dir = Path(tmp)
        build_all(fmu_dir)
        print(f"  building the three FMUs: {time.perf_counter() - before:.2f} s")
        best_stepping = {}
        for controller in CONTROLLERS:
            runs = [run_once(fmu_dir, controller, args.stop, args.step) for _ in range(max(args.repeat, 1))]
            best = min(runs, key=lambda r: r["total"])
            best_stepping[controller] = min(r["step"] for r in runs)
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
            timed = min((run_once(fmu_dir, controller, args.stop, args.step, timing=True) for _ in runs),
                        key=lambda r: r["step"])
            print(f"  with timing=True (best of {len(runs)}): stepping {timed['step']:.3f} s "
                  f"(real-time factor {sim / timed['step']:.2f}); where the stepping time went:")
            print("    " + str(timed["timing"]).replace("\n", "\n    "))
            if controller == "fsmc":
                ecos = ecos_stepping(fmu_dir, args.stop, args.step)
                print("  ecos stepping (ecospy not installed)" if ecos is None else
                      f"  ecos stepping the same FMUs (recording nothing): {ecos:.3f} s, "
                      f"{ecos / best['step']:.2f} x ours")
        before = time.perf_counter()
        build_all(fmu_dir, fmi=3)
        print(f"\nFMI 3.0 builds of the three FMUs: {time.perf_counter() - before:.2f} s to build")
        for controller in CONTROLLERS:
            stepping = min(run_once(fmu_dir, controller, args.stop, args.step, fmi=3)["step"]
                           for _ in range(max(args.repeat, 1)))
            print(f"  {controller}: stepping real-time factor FMI 3.0 {args.stop / stepping:5.2f}, "
                  f"FMI 2.0 {args.stop / best_stepping[controller]:5.2f} (best of {max(args.repeat, 1)} each)")
        fresh = subprocess.run([sys.executable, __file__, "--fresh", "--stop", str(args.stop),
                                "--step", str(args.step)], capture_output=True, text=True, check=True)
        print(f"\n{fresh.stdout.strip()}")
        walls = sorted(simulate_command(fmu_dir, fmu_dir / "simulate", max(args.repeat, 1)))
        print(f"dualarm simulate --controller both (built FMUs, figures included, a fresh process each): "
              f"best {walls[0]:.2f} s, median {walls[len(walls) // 2]:.2f} s of {len(walls)}")
        floor = call_floor(fmu_dir / "floor")
        print("\nfloor, one call into an FMU that computes nothing (trivial_slave.py), as the master calls: "
              + ", ".join(f"{name} {us:.2f} us" for name, us in floor.items()))
        per_step = floor["doStep"] * 3 + floor["getReal x8"] * 4 + floor["setReal x4"] * 3
        print(f"  the closed loop's 3 doSteps, 4 gets and 3 sets at that cost: {per_step:.1f} us per step "
              f"(real-time factor {1e6 * args.step / per_step:.0f}); "
              f"ours: {1e6 * best_stepping['fsmc'] / round(args.stop / args.step):.1f} us (fsmc)")


if __name__ == "__main__":
    main()
