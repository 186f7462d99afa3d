"""The ``dualarm`` command line: build the FMUs, co-simulate them, run the monolithic reference,
run studies of many co-simulations on Dask (``study``: :mod:`.study.command`), export the closed
loop as SSP, co-simulate any SSP system (``cosim``: the master's command line,
:mod:`orchestration.master.cli`, whose helpers the other commands share)."""
from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from fmus.packaging import build_all
from orchestration.master import Execution, TimeSeriesRecorder, check_output
from orchestration.master import cli as master_cli
from orchestration.master.formats import FORMATS, result_name
from orchestration.master.cli import (MAX_STEPS, add_isolation_arguments, check_run, configure_logging, exit_status,
                                      isolation_options, positive, progress_observers, run_command, stopped_early)

from . import monolithic
from .closed_loop import closed_loop, plant_parameters
from .export import PARAMETER_SET, export_ssp
from .figures import FigureParameters, FigureWriter, write_figures
from .options import add_fmu_kind_arguments
from .settings import CONTROLLERS, DEFAULT_CONTROLLER, parse_settings, run_parameters
from .study import command as study_command
from .summary import format_summary, grip_failure, summarize

log = logging.getLogger("dualarm")


def _controllers(choice: str) -> list[str]:
    return list(CONTROLLERS) if choice == "both" else [choice]


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller", choices=("fsmc", "smc", "both"), default=DEFAULT_CONTROLLER,
                   help=f"MIMO-FSMC, classical SMC, or both (default {DEFAULT_CONTROLLER})")
    p.add_argument("--stop", type=positive, default=6.0, help="stop time [s] (default 6)")
    p.add_argument("--step", type=positive, default=1e-3, help="communication step h [s] (default 0.001)")
    p.add_argument("--set", dest="settings", action="append", default=[], metavar="INSTANCE.VARIABLE=VALUE",
                   help="set a parameter, e.g. plant.noise_std=0 or controller.lambda_smc=2 (repeatable)")
    p.add_argument("--out", type=Path, default=Path("results"), help="output folder (default results/)")
    p.add_argument("--max-steps", type=int, default=MAX_STEPS, metavar="N",
                   help=f"refuse a run of more than N communication steps (default {MAX_STEPS:.0e})")


def _check_run(args) -> None:
    """Refuse, before anything is built, a run that cannot be what was meant."""
    check_run(args.stop, args.step, args.max_steps)


def _failure(controller: str, stopped: BaseException, result, stop: float, path, plant) -> str:
    """Why a run stopped early: in physical words where there are some (a grip that cannot hold
    the load), then what the master or the reference says (the numbers)."""
    physical = grip_failure(stopped, plant, float(result["time"][-1]) if result.size else 0.0)
    detail = stopped_early(controller, stopped, result, stop, path)
    return detail if physical is None else f"{controller}: {physical}\n{detail}"


def cmd_reference(args) -> int:
    _check_run(args)
    for controller in _controllers(args.controller):
        check_output(args.out / f"reference-{args.mode}-{controller}.csv", "--out")
    settings = parse_settings(args.settings)
    for controller in _controllers(args.controller):
        params = run_parameters(settings, controller)
        recorder = monolithic.RowRecorder(args.out / f"reference-{args.mode}-{controller}.csv")   # streamed
        started = time.perf_counter()
        stopped = None
        try:
            monolithic.simulate(args.mode, params.plant, params.controller, params.trajectory,
                                stop=args.stop, step=args.step, recorder=recorder)
        except (Exception, KeyboardInterrupt) as exc:
            stopped = exc
        path = recorder.finish(stopped is None)   # also after a failure: the rows before it are kept
        result = recorder.result()
        if stopped is not None:
            print(f"dualarm reference: {_failure(controller, stopped, result, args.stop, path, params.plant)}",
                  file=sys.stderr)
            return exit_status(stopped)
        print(f"{controller}: {result.size} rows in {time.perf_counter() - started:.2f} s -> {path}")
    return 0


#: --fmi -> the FMI versions to build.
FMI_CHOICES = {"2": (2,), "3": (3,), "both": (2, 3)}
#: --runtime -> the runtimes to build: pythonfmu's, the standalone C layer's, or both.
RUNTIME_CHOICES = {"python": ("python",), "c": ("c",), "both": ("python", "c")}


def _build(out: Path, versions=(2,), runtimes=("python",)) -> Path:
    started = time.perf_counter()
    built = [path for runtime in runtimes for fmi in versions
             for path in build_all(out, fmi=fmi, runtime=runtime).values()]
    for path in built:
        print(f"built {path}")
    log.info("built %d FMUs in %.2f s", len(built), time.perf_counter() - started)
    return out


def cmd_build(args) -> int:
    _build(args.out, FMI_CHOICES[args.fmi], RUNTIME_CHOICES[args.runtime])
    return 0


def cmd_simulate(args) -> int:
    _check_run(args)
    isolation = isolation_options(args)
    for controller in _controllers(args.controller):
        check_output(args.out / result_name(controller, args.format), "--out")
    settings = parse_settings(args.settings)
    for controller in _controllers(args.controller):   # a bad value refused before anything is built,
        run_parameters(settings, controller)            # in the words of reference
    fmu_dir = args.fmus if args.fmus is not None else _build(args.out / "fmus", (args.fmi,), (args.runtime,))
    results, summaries = {}, []
    failure = None
    # worker processes draw the figures: they warm up during the first run, draw the MIMO-FSMC's
    # during the second (figures.start) and, with this process, the rest at the end
    with FigureWriter(args.out) as figures:
        for controller in _controllers(args.controller):
            system = closed_loop(fmu_dir, controller, settings, fmi=args.fmi, runtime=args.runtime)
            plant = plant_parameters(system)
            params = FigureParameters.from_plant(plant)
            recorder = TimeSeriesRecorder(path=args.out / result_name(controller, args.format))   # streamed
            started = time.perf_counter()
            stopped = None
            try:
                with Execution(system, 0.0, args.step, args.algorithm, [recorder, *progress_observers()],
                               stop=args.stop, **isolation) as execution:
                    execution.run(args.stop)
            except (Exception, KeyboardInterrupt) as exc:
                stopped = exc
            wall = time.perf_counter() - started
            result = recorder.result()
            path = recorder.written   # finished with the run (also after a failure), before any figure
            if stopped is None:
                results[controller] = result
                figures.start(results, params)
            if result.size:
                summary = summarize(result, plant, wall, stopped_before=None if stopped is None else args.stop)
                summaries.append(format_summary(controller, summary))
            if stopped is not None:
                failure = _failure(controller, stopped, result, args.stop, path, plant), exit_status(stopped)
                break
            print(f"{controller}: wrote {path}")
        if results:
            for figure in write_figures(results, figures, params=params):
                print(f"wrote {figure}")
    print("\n".join(summaries))
    if failure is not None:
        message, status = failure
        print(f"dualarm simulate: {message}", file=sys.stderr)
        return status
    return 0


def cmd_export_ssp(args) -> int:
    path = export_ssp(args.out, args.fmus, args.controller, parse_settings(args.settings), args.fmi, args.runtime)
    print(f"wrote {path} (parameter set {PARAMETER_SET!r}; see docs/other-tools.md)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dualarm",
        description="FMI co-simulation of a MIMO fuzzy sliding-mode controlled dual-arm robot carrying a "
                    "load: build the FMUs, co-simulate them with the fmpy-based master, run the monolithic "
                    "reference, run studies of many co-simulations on Dask, export the closed loop as SSP, "
                    "co-simulate any SSP system (cosim).",
        epilog="Examples: dualarm simulate --controller both --out results; "
               "dualarm reference --mode continuous --set plant.noise_std=0")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages, show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True)
    # -v after the subcommand too (dualarm simulate -v); SUPPRESS: not given, it leaves dualarm -v alone
    verbose = argparse.ArgumentParser(add_help=False)
    verbose.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                         help="log debug messages, show tracebacks")

    p = sub.add_parser("build", parents=[verbose], help="build the three FMUs")
    p.add_argument("--out", type=Path, default=Path("fmus-build"), help="folder for the .fmu files (default fmus-build/)")
    p.add_argument("--fmi", choices=tuple(FMI_CHOICES), default="2",
                   help="FMI 2.0 (NAME.fmu, the default), FMI 3.0 (NAME-fmi3.fmu) or both")
    p.add_argument("--runtime", choices=tuple(RUNTIME_CHOICES), default="python",
                   help="python: the pythonfmu FMUs (the default); c: the standalone FMUs, C only, with Linux "
                        "and Windows binaries and their sources (NAME-c.fmu, NAME-c-fmi3.fmu); or both")
    p.set_defaults(func=cmd_build)

    p = sub.add_parser("simulate", parents=[verbose], help="co-simulate the closed loop of the FMUs (fmpy master)")
    _add_run_options(p)
    master_cli.add_algorithm_argument(p)
    p.add_argument("--fmus", type=Path, default=None,
                   help="folder with the three .fmu files (default: build them into OUT/fmus)")
    add_fmu_kind_arguments(p)
    p.add_argument("--format", choices=tuple(FORMATS), default="csv",
                   help="the result files' format, OUT/CONTROLLER.csv or .parquet (default csv)")
    add_isolation_arguments(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("export-ssp", parents=[verbose], help="write the closed loop as an SSP 1.0 package for other FMI tools")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.ssp", help="the .ssp file to write")
    p.add_argument("--controller", choices=CONTROLLERS, default=DEFAULT_CONTROLLER,
                   help=f"MIMO-FSMC or SMC (default {DEFAULT_CONTROLLER})")
    p.add_argument("--set", dest="settings", action="append", default=[], metavar="INSTANCE.VARIABLE=VALUE",
                   help="a start value other than the FMU's default (repeatable)")
    p.add_argument("--fmus", type=Path, default=None,
                   help="folder with the three .fmu files (default: build them)")
    add_fmu_kind_arguments(p)
    p.set_defaults(func=cmd_export_ssp)

    p = sub.add_parser("reference", parents=[verbose], help="run the monolithic reference (no FMUs)")
    p.add_argument("--mode", choices=monolithic.MODES, default="sampled",
                   help="sampled-data controller (as in the co-simulation) or continuous (default sampled)")
    _add_run_options(p)
    p.set_defaults(func=cmd_reference)

    p = sub.add_parser("study", parents=[verbose], help="run many co-simulations (grids, Monte Carlo) on Dask and tabulate them",
                       description="Run a study of the closed loop: a grid of parameters from --grid or a study "
                                   "file, Monte Carlo draws, both controllers, on a local Dask cluster or an "
                                   "existing one (--scheduler); one row per run in DIR/runs.parquet and runs.csv, "
                                   "heat maps and distributions (docs/studies.md).")
    study_command.add_arguments(p)
    p.set_defaults(func=study_command.run)

    p = sub.add_parser("cosim", help="co-simulate any SSP system, .ssp or .ssd (python -m orchestration.master)",
                       description="Co-simulate an SSP system of FMI 2.0 and FMI 3.0 co-simulation FMUs (mixed at "
                                   "will) and write the result as CSV: the master's command line, "
                                   "python -m orchestration.master.")
    master_cli.add_arguments(p)
    p.set_defaults(func=master_cli.run)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    configure_logging(args.verbose)
    return run_command(f"dualarm {args.command}", args.func, args)


if __name__ == "__main__":
    sys.exit(main())
