"""The command line for any system: ``python -m orchestration.master SYSTEM [options]``.

SYSTEM is an SSP 1.0 system, an ``.ssp`` archive or an ``.ssd`` with its FMUs beside it,
written by this project or another tool (:func:`~.ssp.read_ssp`, :func:`~.ssp.read_ssd`). The
run is recorded into a CSV result file (:mod:`.results`), the format of ``dualarm simulate``, or
Parquet (``--format parquet``), streamed to ``NAME.partial.csv`` while the run goes and renamed
when it is complete: a failed or interrupted run keeps its rows there and exits 2, or 128 + the
signal after SIGINT or SIGTERM; a process killed keeps the rows of its last flush (a second at
most). The target is checked before any FMU is loaded (:func:`~.results.check_output`).

One parser definition serves two programs: :func:`add_arguments` adds the options to a parser
and :func:`run` runs what it parsed. :func:`main` is ``python -m orchestration.master``; the
application's ``dualarm cosim`` adds the same arguments to its subcommand. The helpers both
command lines share are here too: :func:`positive`, :func:`check_run`, :func:`stopped_early`,
:func:`exit_status`, :func:`progress_observers`, :func:`configure_logging`, :func:`run_command`.

Bad input (an unknown SYSTEM file, a bad ``--set``, an unknown instance or variable, a step
longer than the run) is a one-line error and exit status 2, before any FMU is loaded.
"""
from __future__ import annotations

import argparse
import logging
import math
import signal
import sys
import threading
import time
import traceback
from pathlib import Path
from typing import Callable

from fmpy.fmi2 import fmi2Discard, fmi2Error, fmi2Fatal

from .algorithms import ALGORITHMS, ALIASES
from .archives import parse_xml, read_member, read_xml_file
from .errors import OrchestrationError, SSPError
from .execution import Execution
from .interrupt import Interrupted, raise_interrupted
from .loops import LOOP_METHODS, LoopSettings
from .observers import Observer, ProgressLog, ProgressObserver
from .recorders import TimeSeriesRecorder
from .refs import VariableRef
from .formats import FORMATS, format_of, result_name
from .results import check_output
from .ssp import NS, SSD_NAME, read_ssd, read_ssp
from .system import System
from .values import parse_text

__all__ = ["PROG", "MAX_STEPS", "DEFAULT_STOP", "add_arguments", "add_algorithm_argument", "build_parser", "run",
           "main", "run_command", "configure_logging", "positive", "positive_int", "check_run", "stopped_early",
           "one_traceback", "exit_status", "progress_observers", "default_experiment", "add_isolation_arguments",
           "isolation_options"]

PROG = "python -m orchestration.master"
#: The default of --max-steps: more communication steps than this are refused.
MAX_STEPS = 10 ** 8
#: The stop time [s] of a system whose SSD has no DefaultExperiment stopTime.
DEFAULT_STOP = 1.0


# ---------------------------------------------------------------------------- shared helpers
def positive(text: str) -> float:
    """An argparse type: a positive finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {text!r}")
    return value


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def check_run(stop: float, step: float, max_steps: int, start: float = 0.0) -> None:
    """Refuse, before anything is loaded, a run that cannot be what was meant (ValueError)."""
    since = f" from t0 = {start:g} s" if start else ""
    if not stop > start:
        raise ValueError(f"--stop {stop:g} s is not after the start time {start:g} s")
    if step > stop - start:
        raise ValueError(f"--step {step:g} s is longer than the run (--stop {stop:g} s{since}): "
                         f"not one communication step would be taken")
    steps = (stop - start) / step
    if steps > max_steps:
        raise ValueError(f"--stop {stop:g} s{since} at --step {step:g} s is {steps:.3g} communication "
                         f"steps, more than --max-steps {max_steps}; raise --max-steps to run it")


def stopped_early(name: str, exc: BaseException, result, stop: float, written: Path | None) -> str:
    """The message for a run that did not reach its stop: why, up to which time, where its rows
    are (``result``: its rows, a structured array, or the recorder that wrote them)."""
    rows = len(result)
    last = result.last_time if isinstance(result, TimeSeriesRecorder) else result["time"][-1] if rows else None
    reached = f"at t = {last:g} s of {stop:g} s" if rows else f"before t = 0 (of {stop:g} s)"
    kept = f"the {rows} rows computed are in {written}" if written else "no row was computed"
    what = str(exc) if isinstance(exc, Interrupted) else f"the run failed: {exc}"
    log = logging.getLogger(__name__)
    if log.isEnabledFor(logging.DEBUG):   # -v: the failure's traceback, once
        log.debug("%s: the run stopped:\n%s", name, one_traceback(exc))
    return f"{name}: {what} {reached}; {kept}"


def one_traceback(exc: BaseException) -> str:
    """The traceback of ``exc`` alone (not those of the exceptions it was raised from, whose
    messages it carries): one traceback for one failure."""
    return "".join(traceback.format_exception(exc, chain=False)).rstrip()


def exit_status(exc: BaseException) -> int:
    """128 + the signal for an interrupted run (as a shell reports it), 2 for a failed one."""
    if isinstance(exc, Interrupted):
        return 128 + exc.signal
    return 128 + signal.SIGINT if isinstance(exc, KeyboardInterrupt) else 2


def progress_observers() -> list[Observer]:
    """A progress bar on a terminal, else a log line on stderr every few seconds."""
    return [ProgressObserver()] if sys.stdout.isatty() else [ProgressLog()]


def configure_logging(verbose: bool) -> None:
    """Log to stderr: INFO and up, or everything with ``verbose`` (``-v``). Without it, an FMU
    instance's messages of status discard, error and fatal are not logged as they come: the
    failed call's error carries them (its "FMU log messages"), and the command prints that once."""
    logging.basicConfig(level=logging.DEBUG if verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s")
    for handler in logging.getLogger().handlers:
        if type(handler) is logging.StreamHandler:   # basicConfig's, on stderr
            for held in [f for f in handler.filters if isinstance(f, _HeldBack)]:
                handler.removeFilter(held)
            if not verbose:
                handler.addFilter(_HeldBack())


class _HeldBack(logging.Filter):
    """Drops an FMU instance's discard, error and fatal messages (the failed call's error reports them)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return getattr(record, "fmi_status", None) not in (fmi2Discard, fmi2Error, fmi2Fatal)


def run_command(prog: str, command: Callable[[argparse.Namespace], int], args: argparse.Namespace) -> int:
    """``command(args)`` as a program runs it; returns the exit status.

    SIGTERM unwinds and cleans up as Ctrl-C does (a run stops at its next communication
    point); an error of the input or of the run is one line on stderr (status 2), an
    interrupt 128 + the signal.
    """
    # signal handlers belong to the main thread
    handle_term = (threading.current_thread() is threading.main_thread()
                   and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL)
    if handle_term:
        signal.signal(signal.SIGTERM, raise_interrupted)
    try:
        return command(args)
    except (OrchestrationError, ValueError, RuntimeError, OSError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(f"{prog}: {exc or 'interrupted'}", file=sys.stderr)
        return exit_status(exc)
    except Exception as exc:   # a fault of the program, not of the input: its traceback once, with -v
        if getattr(args, "verbose", False):
            print(one_traceback(exc), file=sys.stderr)
        hint = "" if getattr(args, "verbose", False) else " (-v shows the traceback)"
        print(f"{prog}: internal error: {type(exc).__name__}: {exc}{hint}", file=sys.stderr)
        return 1
    finally:
        if handle_term:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)


# ---------------------------------------------------------------------------- the system file
def default_experiment(path: str | Path) -> tuple[float, float | None]:
    """``(startTime, stopTime)`` of the ``ssd:DefaultExperiment`` of an .ssd, or of the .ssd in
    an .ssp: 0 and None where not given (SSPError if unreadable or not a finite number)."""
    path = Path(path)
    if path.suffix.lower() == ".ssp":
        text = read_member(path, SSD_NAME)
        if text is None:
            raise SSPError(f"{path} has no {SSD_NAME}")
        root = parse_xml(text, f"{path}: {SSD_NAME}")
    else:
        root = read_xml_file(path)
    element = root.find("ssd:DefaultExperiment", NS)
    times = []
    for name in ("startTime", "stopTime"):
        value = None if element is None else element.get(name)
        if value is not None:
            try:
                value = float(value)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise SSPError(f"{path}: DefaultExperiment {name}={element.get(name)!r} is not a finite number")
        times.append(value)
    start, stop = times
    return (start if start is not None else 0.0), stop


def _system_path(path: Path) -> Path:
    if path.suffix.lower() not in (".ssp", ".ssd"):
        raise ValueError(f"SYSTEM must be an .ssp archive or an .ssd file, got {str(path)!r}")
    if not path.is_file():
        raise ValueError(f"SYSTEM {str(path)!r}: no such file")
    return path


# ---------------------------------------------------------------------------- the options
def _assignments(options: list[str]) -> list[tuple[VariableRef, str]]:
    """``--set INSTANCE.VARIABLE=VALUE`` options as (reference, text), checked for form only."""
    assignments, seen = [], set()
    for option in options:
        key, sep, text = option.partition("=")
        try:
            if not sep:
                raise ValueError("expected INSTANCE.VARIABLE=VALUE")
            ref = VariableRef.parse(key.strip())
        except ValueError as exc:
            raise ValueError(f"--set {option!r}: {exc}") from None
        if ref in seen:
            raise ValueError(f"--set {ref} given twice")
        seen.add(ref)
        assignments.append((ref, text))
    return assignments


def _apply_settings(system: System, assignments: list[tuple[VariableRef, str]]) -> None:
    """Each value's text converted to its variable's type, set as a start value."""
    for ref, text in assignments:
        try:
            value = parse_text(system.variable(ref).type, text)
            system.set_start(ref, value)
        except ValueError as exc:   # SystemDescriptionError, StartValueError are ValueErrors
            raise ValueError(f"--set {ref}={text}: {exc}") from None


def _records(system: System, names: list[str]) -> list[VariableRef] | None:
    """The ``--record`` variables, checked; None for the recorder's default (every output)."""
    if not names:
        return None
    refs: list[VariableRef] = []
    for name in names:
        try:
            ref = VariableRef.parse(name)
            system.variable(ref)
        except ValueError as exc:
            raise ValueError(f"--record {name}: {exc}") from None
        if ref in refs:
            raise ValueError(f"--record {ref} given twice")
        refs.append(ref)
    return refs


def _execution_options(args: argparse.Namespace) -> dict:
    """The keyword arguments of Execution that the options set (only those: the defaults are
    the Execution's)."""
    options: dict = {}
    if args.tolerance is None:
        if args.min_step is not None or args.max_step is not None:
            raise ValueError("--min-step and --max-step bound error-controlled steps: give --tolerance too")
    else:
        options["tolerance"] = args.tolerance
        if args.min_step is not None:
            options["min_step"] = args.min_step
        if args.max_step is not None:
            options["max_step"] = args.max_step
        if args.min_step is not None and args.max_step is not None and args.min_step > args.max_step:
            raise ValueError(f"--min-step {args.min_step:g} s is larger than --max-step {args.max_step:g} s")
    loops = {field: value for field, value in (("method", args.loop_method),
                                               ("abs_tol", args.loop_tolerance), ("rel_tol", args.loop_tolerance),
                                               ("max_iterations", args.loop_max_iterations),
                                               ("relaxation", args.loop_relaxation)) if value is not None}
    if loops:
        try:
            options["loops"] = LoopSettings(**loops)
        except ValueError as exc:
            raise ValueError(f"algebraic-loop options: {exc}") from None
    return options


def add_isolation_arguments(parser: argparse.ArgumentParser) -> None:
    """``--isolate`` and ``--step-timeout S``: every FMU in a process of its own (:mod:`.proxy`)."""
    group = parser.add_argument_group("FMUs out of process")
    group.add_argument("--isolate", action="store_true",
                       help="run each FMU in a process of its own: a crash, abort or exit of an FMU is then an "
                            "error naming it, the rows are kept, and SIGTERM stops the run at once "
                            "(costs a round trip between processes per FMI call)")
    group.add_argument("--step-timeout", type=positive, default=None, metavar="S",
                       help="with --isolate: kill an FMU whose doStep takes longer than S seconds (an error "
                            "naming it; default: no limit)")


def isolation_options(args: argparse.Namespace) -> dict:
    """The keyword arguments of Execution that :func:`add_isolation_arguments`'s options set."""
    if args.step_timeout is not None and not args.isolate:
        raise ValueError("--step-timeout bounds the steps of FMUs out of process: give --isolate too")
    return {"isolate": True, "step_timeout": args.step_timeout} if args.isolate else {}


def add_algorithm_argument(parser: argparse.ArgumentParser) -> None:
    """``--algorithm ordered|jacobi`` (``gauss-seidel``: the old name of ``ordered``)."""
    parser.add_argument("--algorithm", choices=(*ALGORITHMS, *ALIASES), default="ordered",
                        help="the order of the exchange at each communication point t_k, every FMU then stepping "
                             "from values of t_k: ordered, along the direct-feedthrough graph (no delay through "
                             "feedthrough FMUs); jacobi, every output read before any input is set (one step of "
                             "delay a connection); gauss-seidel, the old name of ordered (not the sequential "
                             "scheme other masters call so: docs/master.md) (default ordered)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add SYSTEM and the options of a run to ``parser``; :func:`run` runs what it parses."""
    parser.add_argument("system", type=Path, metavar="SYSTEM",
                        help="an .ssp archive, or an .ssd file with its FMUs beside it")
    parser.add_argument("--stop", type=positive, default=None, metavar="T",
                        help=f"stop time [s] (default: the SSD's DefaultExperiment stopTime, else {DEFAULT_STOP:g})")
    parser.add_argument("--step", type=positive, default=1e-3, metavar="H",
                        help="communication step h [s] (default 0.001)")
    add_algorithm_argument(parser)
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="INSTANCE.VARIABLE=VALUE",
                        help="a start value, converted to the variable's type (repeatable)")
    parser.add_argument("--record", dest="records", action="append", default=[], metavar="INSTANCE.VARIABLE",
                        help="a variable to record, in column order (repeatable; default: every output)")
    parser.add_argument("--out", type=Path, default=None, metavar="FILE.csv",
                        help="the result file, streamed to FILE.partial.csv during the run (default: SYSTEM's "
                             "stem + .csv or .parquet, in the current folder)")
    parser.add_argument("--format", choices=tuple(FORMATS), default=None,
                        help="the result file's format (default: from --out's suffix, else csv)")
    parser.add_argument("--no-feedthrough", dest="no_feedthrough", action="append", default=[],
                        metavar="INSTANCE", help="treat INSTANCE's outputs as not depending directly on its "
                                                 "inputs, whatever its modelDescription says (repeatable)")
    parser.add_argument("--max-steps", type=int, default=MAX_STEPS, metavar="N",
                        help=f"refuse a run of more than N communication steps of --step (default {MAX_STEPS:.0e})")
    steps = parser.add_argument_group("error-controlled steps")
    steps.add_argument("--tolerance", type=positive, default=None, metavar="TOL",
                       help="vary the communication step to keep the estimated error below TOL")
    steps.add_argument("--min-step", type=positive, default=None, metavar="H", help="the smallest step [s]")
    steps.add_argument("--max-step", type=positive, default=None, metavar="H", help="the largest step [s]")
    loops = parser.add_argument_group("algebraic loops (iterated at each communication point)")
    loops.add_argument("--loop-method", choices=LOOP_METHODS, default=None,
                       help=f"how a loop is solved (default {LoopSettings.method})")
    loops.add_argument("--loop-tolerance", type=positive, default=None, metavar="TOL",
                       help=f"absolute and relative convergence tolerance (default {LoopSettings.abs_tol:g} "
                            f"absolute, {LoopSettings.rel_tol:g} relative)")
    loops.add_argument("--loop-max-iterations", type=positive_int, default=None, metavar="N",
                       help=f"iterations before a loop counts as not converged (default {LoopSettings.max_iterations})")
    loops.add_argument("--loop-relaxation", type=positive, default=None, metavar="W",
                       help=f"relaxation factor of the fixed-point iteration, in (0, 2) "
                            f"(default {LoopSettings.relaxation:g})")
    add_isolation_arguments(parser)
    # SUPPRESS: a subcommand's default must not overwrite a -v given before it (dualarm -v cosim)
    parser.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                        help="log debug messages (the FMUs' messages included)")
    parser.set_defaults(prog=parser.prog)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Co-simulate an SSP system of FMI 2.0 and 3.0 co-simulation FMUs with the fmpy-based master "
                    "and write the result as CSV.",
        epilog=f"Examples: {PROG} loop.ssp --stop 10 --step 0.01; "
               f"{PROG} SystemStructure.ssd --set plant.mass=2 --record plant.x --out run.csv")
    add_arguments(parser)
    parser.set_defaults(verbose=False)
    return parser


# ---------------------------------------------------------------------------- the run
def run(args: argparse.Namespace) -> int:
    """Run the arguments parsed by a parser of :func:`add_arguments`; returns the exit status.

    Raises ValueError (or an OrchestrationError) for bad input, before any FMU is loaded.
    """
    path = _system_path(args.system)
    start, default_stop = default_experiment(path)
    stop = args.stop if args.stop is not None else (default_stop if default_stop is not None else DEFAULT_STOP)
    check_run(stop, args.step, args.max_steps, start)
    assignments = _assignments(args.settings)
    options = {**_execution_options(args), **isolation_options(args)}
    result_format = format_of(args.out, args.format) if args.out is not None else args.format or "csv"
    out = check_output(args.out if args.out is not None else Path(result_name(path.stem, result_format)), "--out")

    system = read_ssp(path) if path.suffix.lower() == ".ssp" else read_ssd(path)
    _apply_settings(system, assignments)
    for instance in args.no_feedthrough:
        try:
            system.component(instance)
        except ValueError as exc:
            raise ValueError(f"--no-feedthrough {instance}: {exc}") from None
        system.set_feedthrough(instance, False)
    recorder = TimeSeriesRecorder(_records(system, args.records), path=out, format=result_format, keep=False)

    started = time.perf_counter()
    stopped = None
    try:
        with Execution(system, start, args.step, args.algorithm, [recorder, *progress_observers()],
                       stop=stop, **options) as execution:
            execution.run(stop)
    except (Exception, KeyboardInterrupt) as exc:
        stopped = exc
    wall = time.perf_counter() - started
    written = recorder.written   # streamed during the run: also after a failure, the rows before it are kept
    if stopped is not None:
        print(f"{args.prog}: {stopped_early(path.name, stopped, recorder, stop, written)}", file=sys.stderr)
        return exit_status(stopped)
    print(_summary(path.name, execution, start, wall, written))
    return 0


def _summary(name: str, execution: Execution, start: float, wall: float, written: Path | None) -> str:
    simulated = execution.time - start
    factor = f", {simulated / wall:.3g}x real time" if wall > 0 else ""
    ended = f", ended by {execution.ended_by} at t = {execution.time:g} s" if execution.ended_by else ""
    steps = f"{execution.step_count} step{'' if execution.step_count == 1 else 's'}"
    return f"{name}: {steps} to t = {execution.time:g} s in {wall:.2f} s{factor}{ended} -> {written}"


def main(argv: list[str] | None = None) -> int:
    """``python -m orchestration.master``: returns the exit status."""
    args = build_parser().parse_args(argv)
    configure_logging(args.verbose)
    return run_command(args.prog, run, args)
