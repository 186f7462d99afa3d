"""The ``dualarm`` command line: build the FMUs, co-simulate them, run the monolithic reference,
export the closed loop as SSP."""
from __future__ import annotations

import argparse
import logging
import math
import signal
import sys
import threading
import time
from pathlib import Path

from fmus.build import build_all
from orchestration.master import (Execution, Interrupted, ProgressLog, ProgressObserver, TimeSeriesRecorder,
                                  raise_interrupted, write_result)

from . import monolithic
from .closed_loop import closed_loop, plant_parameters
from .export import PARAMETER_SET, export_ssp
from .figures import FigureParameters, write_figures
from .settings import CONTROLLERS, parse_settings, run_parameters
from .summary import format_summary, summarize

log = logging.getLogger("dualarm")

#: The default of --max-steps: more communication steps than this are refused.
MAX_STEPS = 10 ** 8


def _controllers(choice: str) -> list[str]:
    return list(CONTROLLERS) if choice == "both" else [choice]


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {text!r}")
    return value


def _add_run_options(p: argparse.ArgumentParser, default_controller: str) -> None:
    p.add_argument("--controller", choices=("fsmc", "smc", "both"), default=default_controller,
                   help=f"MIMO-FSMC, classical SMC, or both (default {default_controller})")
    p.add_argument("--stop", type=_positive, default=6.0, help="stop time [s] (default 6)")
    p.add_argument("--step", type=_positive, default=1e-3, help="communication step h [s] (default 0.001)")
    p.add_argument("--set", dest="settings", action="append", default=[], metavar="INSTANCE.VARIABLE=VALUE",
                   help="set a parameter, e.g. plant.noise_std=0 or controller.lambda_smc=2 (repeatable)")
    p.add_argument("--out", type=Path, default=Path("results"), help="output folder (default results/)")
    p.add_argument("--max-steps", type=int, default=MAX_STEPS, metavar="N",
                   help=f"refuse a run of more than N communication steps (default {MAX_STEPS:.0e})")


def _check_run(args) -> None:
    """Refuse, before anything is built, a run that cannot be what was meant."""
    if args.step > args.stop:
        raise ValueError(f"--step {args.step:g} s is longer than the run (--stop {args.stop:g} s): "
                         f"not one communication step would be taken")
    steps = args.stop / args.step
    if steps > args.max_steps:
        raise ValueError(f"--stop {args.stop:g} s at --step {args.step:g} s is {steps:.3g} communication "
                         f"steps, more than --max-steps {args.max_steps}; raise --max-steps to run it")


def _stopped_early(name: str, exc: BaseException, result, stop: float, written: Path | None) -> str:
    """The message for a run that did not reach its stop."""
    reached = f"at t = {result['time'][-1]:g} s of {stop:g} s" if result.size else f"before t = 0 (of {stop:g} s)"
    kept = f"the {result.size} rows computed are in {written}" if written else "no row was computed"
    what = str(exc) if isinstance(exc, Interrupted) else f"the run failed: {exc}"
    return f"{name}: {what} {reached}; {kept}"


def _exit_status(exc: BaseException) -> int:
    """128 + the signal for an interrupted run (as a shell reports it), 2 for a failed one."""
    if isinstance(exc, Interrupted):
        return 128 + exc.signal
    return 128 + signal.SIGINT if isinstance(exc, KeyboardInterrupt) else 2


def cmd_reference(args) -> int:
    _check_run(args)
    settings = parse_settings(args.settings)
    for controller in _controllers(args.controller):
        params = run_parameters(settings, controller)
        recorder = monolithic.RowRecorder()
        started = time.perf_counter()
        stopped = None
        try:
            monolithic.simulate(args.mode, params.plant, params.controller, params.trajectory,
                                stop=args.stop, step=args.step, recorder=recorder)
        except (Exception, KeyboardInterrupt) as exc:
            stopped = exc
        result = recorder.result()   # written also after a failure: the rows before it are kept
        path = write_result(args.out / f"reference-{args.mode}-{controller}.csv", result, stopped is None)
        if stopped is not None:
            print(f"dualarm reference: {_stopped_early(controller, stopped, result, args.stop, path)}",
                  file=sys.stderr)
            return _exit_status(stopped)
        print(f"{controller}: {result.size} rows in {time.perf_counter() - started:.2f} s -> {path}")
    return 0


def _build(out: Path) -> Path:
    started = time.perf_counter()
    built = build_all(out)
    for path in built.values():
        print(f"built {path}")
    log.info("built %d FMUs in %.2f s", len(built), time.perf_counter() - started)
    return out


def cmd_build(args) -> int:
    _build(args.out)
    return 0


def _progress() -> list:
    """A progress bar on a terminal, else a log line on stderr every few seconds."""
    return [ProgressObserver()] if sys.stdout.isatty() else [ProgressLog()]


def cmd_simulate(args) -> int:
    _check_run(args)
    settings = parse_settings(args.settings)
    fmu_dir = args.fmus if args.fmus is not None else _build(args.out / "fmus")
    results, summaries = {}, []
    failure = None
    for controller in _controllers(args.controller):
        system = closed_loop(fmu_dir, controller, settings)
        plant = plant_parameters(system)
        recorder = TimeSeriesRecorder()
        started = time.perf_counter()
        stopped = None
        try:
            with Execution(system, 0.0, args.step, args.algorithm, [recorder, *_progress()]) as execution:
                execution.run(args.stop)
        except (Exception, KeyboardInterrupt) as exc:
            stopped = exc
        wall = time.perf_counter() - started
        result = recorder.result()   # written also after a failure: the rows before it are kept
        path = write_result(args.out / f"{controller}.csv", result, stopped is None)
        if result.size:
            summary = summarize(result, plant, wall, stopped_before=None if stopped is None else args.stop)
            summaries.append(format_summary(controller, summary))
        if stopped is not None:
            failure = _stopped_early(controller, stopped, result, args.stop, path), _exit_status(stopped)
            break
        results[controller] = result
        print(f"{controller}: wrote {path}")
    if results:
        for figure in write_figures(results, args.out, params=FigureParameters.from_plant(plant)):
            print(f"wrote {figure}")
    print("\n".join(summaries))
    if failure is not None:
        message, status = failure
        print(f"dualarm simulate: {message}", file=sys.stderr)
        return status
    return 0


def cmd_export_ssp(args) -> int:
    path = export_ssp(args.out, args.fmus, args.controller, parse_settings(args.settings))
    print(f"wrote {path} (parameter set {PARAMETER_SET!r}; see docs/other-tools.md)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dualarm",
        description="FMI co-simulation of a MIMO fuzzy sliding-mode controlled dual-arm robot carrying a "
                    "load: build the FMUs, co-simulate them with the fmpy-based master, run the monolithic "
                    "reference, export the closed loop as SSP.",
        epilog="Examples: dualarm simulate --controller both --out results; "
               "dualarm reference --mode continuous --set plant.noise_std=0")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build", help="build the three FMUs")
    p.add_argument("--out", type=Path, default=Path("fmus-build"), help="folder for the .fmu files")
    p.set_defaults(func=cmd_build)

    p = sub.add_parser("simulate", help="co-simulate the closed loop of the FMUs (fmpy master)")
    _add_run_options(p, "fsmc")
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default="gauss-seidel",
                   help="master algorithm (default gauss-seidel)")
    p.add_argument("--fmus", type=Path, default=None,
                   help="folder with the three .fmu files (default: build them into OUT/fmus)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("export-ssp", help="write the closed loop as an SSP 1.0 package for other FMI tools")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.ssp", help="the .ssp file to write")
    p.add_argument("--controller", choices=CONTROLLERS, default="fsmc", help="MIMO-FSMC or SMC (default fsmc)")
    p.add_argument("--set", dest="settings", action="append", default=[], metavar="INSTANCE.VARIABLE=VALUE",
                   help="a start value other than the FMU's default (repeatable)")
    p.add_argument("--fmus", type=Path, default=None,
                   help="folder with the three .fmu files (default: build them)")
    p.set_defaults(func=cmd_export_ssp)

    p = sub.add_parser("reference", help="run the monolithic reference (no FMUs)")
    p.add_argument("--mode", choices=monolithic.MODES, default="sampled",
                   help="sampled-data controller (as in the co-simulation) or continuous")
    _add_run_options(p, "both")
    p.set_defaults(func=cmd_reference)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s")
    # SIGTERM unwinds and cleans up, as Ctrl-C does (signal handlers belong to the main thread)
    handle_term = (threading.current_thread() is threading.main_thread()
                   and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL)
    if handle_term:
        signal.signal(signal.SIGTERM, raise_interrupted)
    try:
        return args.func(args)
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"dualarm {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(f"dualarm {args.command}: {exc or 'interrupted'}", file=sys.stderr)
        return _exit_status(exc)
    finally:
        if handle_term:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)


if __name__ == "__main__":
    sys.exit(main())
