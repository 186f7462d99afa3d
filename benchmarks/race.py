"""Ours against ecos and libcosim on the same FMUs, side by side (issue 21, item 2): prints its table.

    python benchmarks/race.py [--stop 6] [--step 0.001] [--repeat 3]     (builds the FMUs first)

``bench_cosim.py`` prints the same table (:func:`report`). Each figure is the best of ``--repeat``
runs, each run a fresh process (``race.py --one TOOL ...``, which prints one JSON line), the
contenders taking turns: the MIMO-FSMC closed loop, noise on, ``--stop`` s at ``--step``, of the
pythonfmu FMUs (FMI 2.0, ``NAME.fmu``) and of the standalone ones (``NAME-c.fmu``). The
contenders:

- ours, ordered (formerly gauss-seidel) and Jacobi, the compiled loop (``Execution(loop="compiled")``) on one
  thread and on two (``threads=2``) and, for the before/after, the Python loop; every output
  recorded (``TimeSeriesRecorder()``);
- ecos (ecospy, in its process; its fixed-step algorithm is our Jacobi, its FMUs stepped on two
  threads; it records nothing);
- libcosim (libcosimpy, on ``dualarm export-ssp``; Jacobi; it records nothing).

Per step it prints the wall time and the CPU time of the stepping (after initialization; the CPU
time of the whole process, every thread of it), and for ours, from a second run with
``timing=True`` in the same process, the FMUs' share (time inside their FMI calls) and the
master's own time. Then the ratios of wall time per step ecos/ours and libcosim/ours (the issue
asks ecos/ours >= 1.3 and libcosim/ours >= 2 for our Jacobi, ecos/ours >= 1 for ordered).
``bench_cosim.py`` adds the FMI call floor beside it (the 10 calls of a step into an FMU that
computes nothing).
"""
from __future__ import annotations

import argparse
import json
import logging
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

RUNTIMES = ("python", "c")
LABELS = {"python": "pythonfmu", "c": "standalone"}
#: contender -> (tool, algorithm, loop, threads): what ``--one`` runs.
CONTENDERS = {
    "ours ordered": ("ours", "ordered", "compiled", 1),
    "ours jacobi": ("ours", "jacobi", "compiled", 1),
    "ours ordered, 2 threads": ("ours", "ordered", "compiled", 2),
    "ours jacobi, 2 threads": ("ours", "jacobi", "compiled", 2),
    "ours ordered, Python loop": ("ours", "ordered", "python", 1),
    "ours jacobi, Python loop": ("ours", "jacobi", "python", 1),
    "ecos (jacobi)": ("ecos", "jacobi", None, 2),
    "libcosim (jacobi)": ("libcosim", "jacobi", None, None),
}


def _timed(step) -> tuple[float, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    step()
    return time.perf_counter() - wall, time.process_time() - cpu


def run_ours(fmu_dir: Path, runtime: str, algorithm: str, loop: str, threads: int, stop: float, step: float) -> dict:
    from orchestration.dualarm.closed_loop import closed_loop
    from orchestration.master import Execution, TimeSeriesRecorder

    figures = {}
    for timing in (False, True):
        execution = Execution(closed_loop(fmu_dir, "fsmc", runtime=runtime), step=step, algorithm=algorithm,
                              observers=[TimeSeriesRecorder()], stop=stop, timing=timing, loop=loop,
                              threads=threads)
        with execution:
            execution.initialize()
            wall, cpu = _timed(lambda: execution.run(stop))
            if timing:
                report = execution.timing()
                figures.update(fmus=sum(report.fmu.values()) / report.wall, master=report.master / report.steps)
            else:
                figures.update(wall=wall / execution.step_count, cpu=cpu / execution.step_count)
    return figures


def ecos_structure(fmu_dir: Path, runtime: str):
    """The MIMO-FSMC closed loop of ``runtime``'s FMUs as an ecos simulation structure (ecos'
    log at warnings)."""
    import ecospy
    from orchestration.dualarm.closed_loop import closed_loop

    ecospy.EcosLib.set_log_level("warn")
    system = closed_loop(fmu_dir, "fsmc", runtime=runtime)
    structure = ecospy.EcosSimulationStructure()
    for component in system.components():
        structure.add_model(component.name, str(component.fmu_path))
    connect = {"Real": structure.make_real_connection, "Boolean": structure.make_bool_connection}
    for c in system.connections:
        connect[system.variable(c.source).type](f"{c.source.instance}::{c.source.name}",
                                                f"{c.target.instance}::{c.target.name}")
    return structure


def run_ecos(fmu_dir: Path, runtime: str, stop: float, step: float) -> dict:
    import ecospy

    steps = round(stop / step)
    with ecospy.EcosSimulation(step_size=step, structure=ecos_structure(fmu_dir, runtime)) as simulation:
        if simulation.init() is False:
            raise RuntimeError(f"ecos init failed: {ecospy.EcosLib.get_last_error()}")
        wall, cpu = _timed(lambda: simulation.step(steps))
        simulation.terminate()
    return {"wall": wall / steps, "cpu": cpu / steps}


def run_libcosim(ssp: Path, stop: float, step: float) -> dict:
    from libcosimpy import CosimExecution, CosimLogging

    CosimLogging.log_output_level(CosimLogging.CosimLogLevel.WARNING)
    steps = round(stop / step)
    execution = CosimExecution.CosimExecution.from_ssp_file(str(ssp), step_size=round(step * 1e9))
    if not execution.step():   # libcosim initializes in its first step
        raise RuntimeError("libcosim's first step failed")
    wall, cpu = _timed(lambda: execution.step(steps))
    return {"wall": wall / steps, "cpu": cpu / steps}


def one(args) -> dict:
    tool, algorithm, loop, threads = CONTENDERS[args.one]
    if tool == "ours":
        return run_ours(args.fmus, args.runtime, algorithm, loop, threads, args.stop, args.step)
    if tool == "ecos":
        return run_ecos(args.fmus, args.runtime, args.stop, args.step)
    return run_libcosim(args.fmus / f"closed_loop-{args.runtime}.ssp", args.stop, args.step)


def _fresh(fmu_dir: Path, contender: str, runtime: str, stop: float, step: float) -> dict | None:
    done = subprocess.run([sys.executable, __file__, "--one", contender, "--fmus", str(fmu_dir), "--runtime", runtime,
                           "--stop", str(stop), "--step", str(step)], capture_output=True, text=True)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["?"])[-1]
        print(f"    ({contender}, {LABELS[runtime]}: failed: {last})")
        return None
    return json.loads(done.stdout.strip().splitlines()[-1])


def compiled_floor(trivial: Path, repeat: int, steps: int = 20000) -> dict[str, float]:
    """The compiled loop on three FMUs that compute nothing (``trivial``, ``trivial_slave.py``'s
    FMU), wired as the closed loop is (t -> c, p -> c, c -> p: 3 doSteps, 3 gets, 2 sets a step,
    their 24 outputs recorded), ordered, in this process: seconds per step, best of
    ``repeat``: ``wall`` and ``cpu``, and ``fmus`` and ``master`` from a run with ``timing=True``."""
    from orchestration.master import Execution, System, TimeSeriesRecorder

    logging.getLogger("orchestration.master.network").setLevel(logging.ERROR)   # t's inputs unconnected, as the trajectory's
    system = System("floor")
    for name in ("t", "c", "p"):
        system.add_instance(name, trivial)
    for i in (1, 2):
        system.connect(f"t.y[{i}]", f"c.u[{i}]")
        system.connect(f"p.y[{i}]", f"c.u[{i + 2}]")
    for i in range(1, 5):
        system.connect(f"c.y[{i}]", f"p.u[{i}]")
    best: dict[str, float] = {}
    for _ in range(max(repeat, 1)):
        for timing in (False, True):
            with Execution(system, step=1e-3, observers=[TimeSeriesRecorder()], timing=timing,
                           loop="compiled") as execution:
                execution.initialize()
                wall, cpu = _timed(lambda: execution.run(steps * 1e-3))
                if timing:
                    report = execution.timing()
                    figures = {"fmus": sum(report.fmu.values()) / steps, "master": report.master / steps}
                else:
                    figures = {"wall": wall / steps, "cpu": cpu / steps}
            for name, value in figures.items():
                best[name] = min(best.get(name, value), value)
    return best


def report(fmu_dir: Path, repeat: int, stop: float, step: float, floor_us: float | None = None,
           trivial: Path | None = None) -> dict:
    """The table, of the FMUs in ``fmu_dir`` (the four kinds built there); with ``floor_us`` the FMI
    call floor through ctypes per step, with ``trivial`` (the FMU of ``trivial_slave.py``) the
    compiled loop's own floor (:func:`compiled_floor`). Returns (contender, runtime) -> the best
    run's figures (seconds per step)."""
    from orchestration.dualarm.export import export_ssp

    for runtime in RUNTIMES:
        export_ssp(fmu_dir / f"closed_loop-{runtime}.ssp", fmu_dir, runtime=runtime)
    runs: dict[tuple[str, str], list[dict]] = {}
    for _ in range(max(repeat, 1)):   # the contenders take turns: a change of the machine's load falls on all
        for contender in CONTENDERS:
            for runtime in RUNTIMES:
                figures = _fresh(fmu_dir, contender, runtime, stop, step)
                if figures is not None:
                    runs.setdefault((contender, runtime), []).append(figures)
    best = {key: min(values, key=lambda f: f["wall"]) for key, values in runs.items()}
    print(f"\nours, ecos and libcosim on the same FMUs: fsmc, {stop:g} s at {step * 1e3:g} ms; per step, the best "
          f"of {max(repeat, 1)} fresh processes each (the fastest by wall time); CPU time: the process's, every "
          "thread; ours records every output, ecos and libcosim record nothing")
    print(f"  {'':32s}" + "".join(f"{LABELS[r]:>38s}" for r in RUNTIMES))
    print(f"  {'':32s}" + "".join(f"{'wall':>9s}{'CPU':>9s}{'FMUs':>8s}{'master':>12s}" for _ in RUNTIMES))
    for contender in CONTENDERS:
        cells = ""
        for runtime in RUNTIMES:
            f = best.get((contender, runtime))
            if f is None:
                cells += f"{'-':>38s}"
                continue
            share = f"{100 * f['fmus']:6.1f} %" if "fmus" in f else f"{'':8s}"
            master = f"{1e6 * f['master']:9.2f} us" if "master" in f else f"{'':12s}"
            cells += f"{1e6 * f['wall']:6.2f} us{1e6 * f['cpu']:6.2f} us{share}{master}"
        print(f"  {contender:32s}{cells}")
    if floor_us is not None:
        print(f"  FMI call floor (a step's 3 doSteps, 4 gets and 3 sets into an FMU that computes nothing, called "
              "through ctypes as the Python loop calls; the compiled loop calls from C, below it): "
              f"{floor_us:.2f} us")
    if trivial is not None:
        floor = compiled_floor(trivial, repeat)
        print(f"  the compiled loop on three FMUs that compute nothing, wired as the closed loop (3 doSteps, 3 gets, "
              f"2 sets, 24 outputs recorded; best of {max(repeat, 1)}): {1e6 * floor['wall']:.2f} us per step "
              f"(CPU {1e6 * floor['cpu']:.2f} us), of which the FMI calls {1e6 * floor['fmus']:.2f} us and the "
              f"master {1e6 * floor['master']:.2f} us (timing=True)")
    for peer in ("ecos (jacobi)", "libcosim (jacobi)"):
        for ours in ("ours jacobi", "ours jacobi, 2 threads", "ours ordered", "ours ordered, 2 threads"):
            ratios = [f"{LABELS[r]} {best[peer, r]['wall'] / best[ours, r]['wall']:.2f}" for r in RUNTIMES
                      if (peer, r) in best and (ours, r) in best]
            if ratios:
                print(f"  {peer.split()[0]}/{ours}, wall per step: " + ", ".join(ratios))
    return best


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=6.0, help="stop time [s] (default 6)")
    parser.add_argument("--step", type=float, default=1e-3, help="communication step [s] (default 0.001)")
    parser.add_argument("--repeat", type=int, default=3, help="fresh processes per figure, the best kept (default 3)")
    parser.add_argument("--one", choices=CONTENDERS, help="run one contender in this process, print its JSON")
    parser.add_argument("--fmus", type=Path, help="with --one: the folder of the built FMUs")
    parser.add_argument("--runtime", choices=RUNTIMES, default="python", help="with --one: the FMUs' runtime")
    args = parser.parse_args(argv)
    if args.one:
        print(json.dumps(one(args)))
        return
    from fmus.packaging import build_all

    with tempfile.TemporaryDirectory() as tmp:
        for runtime in RUNTIMES:
            build_all(tmp, runtime=runtime)
        report(Path(tmp), args.repeat, args.stop, args.step)


if __name__ == "__main__":
    main()
