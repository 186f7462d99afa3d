"""``dualarm study``: the options, and the command that runs a study and reports it.

The study comes from a study file (:mod:`.studyfile`), the command line (``--grid``), or both
(the command line adds factors and settings and replaces the controller, stop and step). The
FMUs are built once into ``DIR/fmus`` (or taken from ``--fmus``) and checked against the
factors before anything is submitted. Before they are built, the study's size is checked
against ``--max-runs``, the table in DIR (``--resume``) and the scheduler (``--scheduler``, with
its TLS) are checked, and factors that cannot act before the stop are warned of. The rows are
written every few seconds while the study runs and at its end, also after Ctrl-C or SIGTERM
(exit 130 or 143, ``--resume`` continues).
"""
from __future__ import annotations

import argparse
import functools
import logging
import math
import sys
from pathlib import Path

from fmus.packaging import build_all
from orchestration.master.cli import MAX_STEPS, check_run, exit_status, positive, positive_int
from orchestration.master.values import coerce_value

from ..closed_loop import closed_loop, fmu_paths
from ..options import add_fmu_kind_arguments
from ..settings import DEFAULT_CONTROLLER, parse_settings
from . import forking
from .design import MAX_RUNS, Study, controllers_of, parse_grid
from .onsets import idle_warning
from .progress import StudyProgress
from .studyfile import read_study

__all__ = ["add_arguments", "run", "study_of", "factor_types"]

logger = logging.getLogger("dualarm.study")


def _not_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return value


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("study", nargs="?", type=Path, default=None, metavar="STUDY.toml",
                   help="a study file: factors, Monte Carlo draws, options (docs/studies.md)")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...|KEY=START:STOP:COUNT",
                   help="a grid factor, e.g. plant.load_mass_final=0.5,1,2 or plant.mu=0.2:0.6:5 (repeatable)")
    p.add_argument("--controller", choices=("fsmc", "smc", "both"), default=None,
                   help=f"MIMO-FSMC, classical SMC or both (default: the file's, else {DEFAULT_CONTROLLER})")
    p.add_argument("--stop", type=positive, default=None, metavar="T",
                   help="stop time [s] (default: the file's, else 6)")
    p.add_argument("--step", type=positive, default=None, metavar="H",
                   help="communication step h [s] (default: the file's, else 0.001)")
    p.add_argument("--errors-from", type=_not_negative, default=None, metavar="T",
                   help="measure |e| and |u| over t >= T only, e.g. 3 for the load change (default: the file's, "
                        "else 0, the whole run)")
    p.add_argument("--set", dest="settings", action="append", default=[], metavar="INSTANCE.VARIABLE=VALUE",
                   help="a fixed parameter of every run, e.g. plant.noise_std=0 (repeatable)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="folder of the table and the figures (default results/STUDY, or results/study)")
    p.add_argument("--resume", action="store_true", help="run only the runs that DIR has no row of")
    p.add_argument("--fmus", type=Path, default=None, metavar="DIR",
                   help="folder with the three .fmu files (default: build them into the --out DIR/fmus)")
    add_fmu_kind_arguments(p)
    p.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on the existing Dask cluster of this scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--max-steps", type=int, default=MAX_STEPS, metavar="N",
                   help=f"refuse runs of more than N communication steps (default {MAX_STEPS:.0e})")
    p.add_argument("--max-runs", type=positive_int, default=MAX_RUNS, metavar="N",
                   help=f"refuse a study of more than N runs, before any is made (default {MAX_RUNS:.0e})")
    tls = p.add_argument_group("TLS, for --scheduler tls://... (default: Dask's distributed.comm.tls configuration; "
                               "docs/studies.md)")
    tls.add_argument("--tls-ca-file", default=None, metavar="FILE", help="the cluster's CA certificate (PEM)")
    tls.add_argument("--tls-cert", default=None, metavar="FILE", help="this client's certificate (PEM)")
    tls.add_argument("--tls-key", default=None, metavar="FILE",
                     help="this client's private key (PEM; default: in the --tls-cert file)")


def study_of(args: argparse.Namespace) -> Study:
    """The study the options describe (ValueError naming what is wrong)."""
    grid = tuple(parse_grid(option, args.max_runs) for option in args.grid)
    settings = tuple(parse_settings(args.settings))
    controllers = controllers_of(args.controller) if args.controller else None
    if args.study is not None:
        return read_study(args.study, args.max_runs, grid=grid, settings=settings, controllers=controllers,
                          stop=args.stop, step=args.step, errors_from=args.errors_from)
    return Study(grid=grid, controllers=controllers or controllers_of(DEFAULT_CONTROLLER), stop=args.stop or 6.0,
                 step=args.step or 1e-3, settings=settings, errors_from=args.errors_from or 0.0)


def factor_types(study: Study, fmu_dir: Path, fmi: int = 2, runtime: str = "python") -> dict[str, str]:
    """The FMI type of each factor in the closed loop of the FMUs in ``fmu_dir`` (of ``fmi`` and
    ``runtime``; which also checks the fixed settings); ValueError for a factor that is no
    parameter of it."""
    types = {}
    for controller in study.controllers:
        system = closed_loop(fmu_dir, controller, study.settings, fmi=fmi, runtime=runtime)
        for key in study.factors:
            if key == "controller.fuzzy":
                raise ValueError("controller.fuzzy cannot be a factor: the study runs the controllers of "
                                 "--controller (or controller = in the study file)")
            variable = system.find_variable(key)
            if variable is None:
                instance, _, name = key.partition(".")
                raise ValueError(f"unknown factor {key}: the closed loop has no variable {name!r} in instance "
                                 f"{instance!r} (instances: {', '.join(c.name for c in system.components())}; "
                                 f"their variables: docs/fmus.md)")
            if variable.causality != "parameter":
                raise ValueError(f"factor {key} is {variable.causality}, not a parameter of its FMU")
            types[key] = variable.type
    return types


def check_grid_values(study: Study, fmu_dir: Path, fmi: int = 2, runtime: str = "python") -> None:
    """Every grid value within what its FMU variable holds (an Integer's range, its min and max),
    before any run: ValueError naming the factor and the value."""
    system = closed_loop(fmu_dir, study.controllers[0], study.settings, fmi=fmi, runtime=runtime)
    for grid in study.grid:
        variable = system.find_variable(grid.key)
        for value in grid.values:
            try:
                coerce_value(variable, value)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"grid factor {grid.key} = {value!r}: {exc}") from None


def run(args: argparse.Namespace) -> int:
    """Run the study of ``args``; the exit status."""
    if args.scheduler is not None and args.workers is not None:
        raise ValueError("--workers sizes the local cluster: with --scheduler, the cluster's workers run the study")
    study = study_of(args)
    study.check_size(args.max_runs)
    check_run(study.stop, study.step, args.max_steps)
    if args.scheduler is None:   # the local cluster's workers' fork server imports on the other core meanwhile
        forking.start()
    # Dask and pyarrow are imported here (and in _run), not by `dualarm simulate` and the other commands
    import dask

    from .scheduler import tls_settings

    tls = tls_settings(args.scheduler, {"--tls-ca-file": args.tls_ca_file, "--tls-cert": args.tls_cert,
                                        "--tls-key": args.tls_key})
    with dask.config.set(tls):   # what the study's client (and the check of its scheduler) connects with
        return _run(args, study)


def _run(args: argparse.Namespace, study: Study) -> int:
    from .execute import execute
    from .figures import write_study_figures
    from .report import format_report
    from .runner import connect, run_all
    from .scheduler import check_scheduler
    from .shipping import FmuShipment, digest, read_fmus
    from .table import StudyTable

    idle = idle_warning(study)
    if idle:
        logger.warning(idle)
    out = args.out if args.out is not None else Path("results") / (args.study.stem if args.study else "study")
    rows = StudyTable(out, args.resume)
    if args.scheduler is not None:
        check_scheduler(args.scheduler)
    if args.fmus is None:
        build_all(out / "fmus", fmi=args.fmi, runtime=args.runtime)
    fmu_dir = args.fmus if args.fmus is not None else out / "fmus"
    files = read_fmus(fmu_paths(fmu_dir, args.fmi, args.runtime))
    types = factor_types(study, fmu_dir, args.fmi, args.runtime)
    study = study.with_types(types)
    check_grid_values(study, fmu_dir, args.fmi, args.runtime)
    runs = study.runs()
    order = [r.run_id for r in runs]
    rows.expect({k: types[k] for k in study.factors}, {"study": study.as_dict(), "fmus_sha256": digest(files)})
    todo = [r for r in runs if r.run_id not in rows.done]
    outcome = None
    try:
        if todo:
            with connect(args.scheduler, args.workers) as client:
                outcome = run_all(client, todo, FmuShipment(files, ignore_sigint=args.scheduler is None), rows.add,
                                  task=functools.partial(execute, fmi=args.fmi, runtime=args.runtime),
                                  progress=StudyProgress(len(todo)), checkpoint=lambda: rows.write(order))
    except BaseException:   # an error, or a second Ctrl-C while the cluster closes: keep what finished
        if rows.new:
            rows.write(order)
        raise
    parquet, csv = rows.write(order)
    if outcome is not None and outcome.interrupted is not None:
        why = str(outcome.interrupted) or "interrupted by SIGINT"   # Ctrl-C's KeyboardInterrupt says nothing
        print(f"dualarm study: {why} after {outcome.ran} of {len(todo)} runs; "
              f"the finished rows are in {parquet} (dualarm study --resume runs the others)", file=sys.stderr)
        return exit_status(outcome.interrupted)
    current = set(order)
    mine = [r for r in rows.rows(order) if r["run_id"] in current]
    figures = write_study_figures(mine, study, out)
    print(format_report(mine, study, ran=outcome.ran if outcome else 0, elapsed=outcome.elapsed if outcome else 0.0,
                        workers=outcome.workers if outcome else 0, resumed=len(runs) - len(todo)))
    for path in (parquet, csv, *figures):
        print(f"wrote {path}")
    return 0
