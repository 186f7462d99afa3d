"""The ``dualarm`` command line: build the FMUs, co-simulate them, run the monolithic reference,
export the closed loop as SSP."""
from __future__ import annotations

import argparse
import logging
import math
import sys
import time
from pathlib import Path

from fmus.build import build_all
from orchestration.master import Execution, ProgressObserver, TimeSeriesRecorder, write_csv

from . import monolithic
from .closed_loop import closed_loop, plant_parameters
from .export import PARAMETER_SET, export_ssp
from .figures import FigureParameters, write_figures
from .settings import CONTROLLERS, parse_settings, run_parameters
from .summary import format_summary, summarize

log = logging.getLogger("dualarm")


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


def cmd_reference(args) -> int:
    settings = parse_settings(args.settings)
    for controller in _controllers(args.controller):
        params = run_parameters(settings, controller)
        path = args.out / f"reference-{args.mode}-{controller}.csv"
        recorder = monolithic.RowRecorder()
        started = time.perf_counter()
        try:
            monolithic.simulate(args.mode, params.plant, params.controller, params.trajectory,
                                stop=args.stop, step=args.step, recorder=recorder)
        finally:
            if recorder.rows:   # a failed run still writes what it computed
                write_csv(path, recorder.result())
        print(f"{controller}: {len(recorder.rows)} rows in {time.perf_counter() - started:.2f} s -> {path}")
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


def cmd_simulate(args) -> int:
    settings = parse_settings(args.settings)
    fmu_dir = args.fmus if args.fmus is not None else _build(args.out / "fmus")
    results, summaries = {}, []
    failure = None
    for controller in _controllers(args.controller):
        system = closed_loop(fmu_dir, controller, settings)
        plant = plant_parameters(system)
        path = args.out / f"{controller}.csv"
        recorder = TimeSeriesRecorder()
        started = time.perf_counter()
        try:
            with Execution(system, 0.0, args.step, args.algorithm, [recorder, ProgressObserver()]) as execution:
                execution.run(args.stop)
        except Exception as exc:
            failure = exc
        finally:   # written also after a failure or Ctrl-C: the rows before it are kept
            wall = time.perf_counter() - started
            result = recorder.result()
            if result.size:
                write_csv(path, result)
        if failure is not None:
            kept = f"the {result.size} rows computed before it are in {path}" if result.size else "no row was computed"
            failure = f"{controller}: {failure}\n({kept})"
            break
        results[controller] = result
        print(f"{controller}: wrote {path}")
        summaries.append(format_summary(controller, summarize(result, plant, wall)))
    if results:
        for figure in write_figures(results, args.out, params=FigureParameters.from_plant(plant)):
            print(f"wrote {figure}")
    print("\n".join(summaries))
    if failure is not None:
        print(f"dualarm simulate: the co-simulation failed: {failure}", file=sys.stderr)
        return 2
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
    try:
        return args.func(args)
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"dualarm {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
