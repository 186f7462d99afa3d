"""Values bounded and the command line's manners (issue 20, items 5 and 7): an integer is
range-checked, never wrapped, and ``reference`` and ``simulate`` say the same; a bad value is one
line naming where it came from; ``-v`` on every subcommand; one traceback, with ``-v`` only; each
message once; one ``--controller`` default and every default in ``--help``; the master's
algorithm named for what it is; a grip that cannot hold its load said so; ``--tolerance`` on the
sampled-data loop refused at once with the reason.

The command lines run in this process on the FMUs built once for the session (``fmu_dir``)."""
from __future__ import annotations

import argparse
import logging
from pathlib import Path

import pytest

from orchestration.dualarm import cli as dualarm
from orchestration.dualarm.export import export_ssp
from orchestration.dualarm.settings import DEFAULT_CONTROLLER
from orchestration.dualarm.study.command import study_of
from orchestration.dualarm.study.studyfile import read_study
from orchestration.master import GaussSeidel, write_ssp
from orchestration.master import cli as master_cli
from orchestration.master.algorithms import make_algorithm
from tiny_fmus import build_tiny_fmus, chain

ROOT = Path(__file__).resolve().parents[2]


def run(capsys, *argv) -> tuple[int, list[str], list[str]]:
    status = dualarm.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return status, captured.out.splitlines(), captured.err.splitlines()


# ---------------------------------------------------------------- values

SEED = "plant.noise_seed=99999999999"
WRAPPED = f"--set {SEED}: 99999999999 is outside the range of Integer [-2147483648, 2147483647]"


@pytest.mark.parametrize("command", ["simulate", "reference"])
def test_an_integer_beyond_its_c_type_is_refused_in_one_line_never_wrapped(command, tmp_path, capsys):
    """Today simulate wraps it to 1215752191 and reference runs with it: both refuse it, in the
    same words, before anything is built."""
    status, _, err = run(capsys, command, "--set", SEED, "--stop", "0.01", "--out", tmp_path / "out")
    assert status == 2 and err == [f"dualarm {command}: error: {WRAPPED}"]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", ["simulate", "reference"])
def test_a_noise_std_whose_torque_no_float_holds_is_one_line_naming_the_option(command, tmp_path, capsys):
    status, _, err = run(capsys, command, "--set", "plant.noise_std=1e308", "--stop", "0.01", "--out", tmp_path / "o")
    assert status == 2 and err == [
        f"dualarm {command}: error: --set plant.noise_std=1e308: the noise torque, up to 8.57 times noise_std, would "
        "be beyond the largest float; noise_std is at most 2.1e+307 N m"]
    assert not (tmp_path / "o").exists()


def test_the_master_refuses_an_integer_start_value_beyond_its_type(tmp_path, capsys):
    fmus = build_tiny_fmus(tmp_path / "fmus")
    ssp = write_ssp(chain(fmus), tmp_path / "chain.ssp")
    assert master_cli.main([str(ssp), "--set", "src.n=4294967297", "--out", str(tmp_path / "o.csv")]) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"{master_cli.PROG}: error: --set src.n=4294967297: 4294967297 is outside the range of Integer "
        "[-2147483648, 2147483647]"]


@pytest.mark.parametrize("draw, message", [
    ('{distribution = "lognormal", median = 0.4, sigma = 1000}',
     "lognormal(median 0.4, sigma 1000) draws values beyond the largest float"),
    ('{distribution = "normal", mean = 1, std = 1e308}', "normal(mean 1, std 1e+308) draws values beyond"),
])
def test_a_study_draw_beyond_the_floats_is_one_line_naming_the_file_and_key(draw, message, tmp_path):
    path = tmp_path / "wild.toml"
    path.write_text(f'samples = 4\n[draw]\n"plant.mu" = {draw}\n')
    with pytest.raises(ValueError) as info:
        read_study(path)
    text = str(info.value)
    assert text.startswith(f"study file {path}: ") and "plant.mu" in text and message in text and "\n" not in text


def test_a_grid_value_its_fmu_variable_cannot_hold_is_refused_before_any_run(fmu_dir, tmp_path, capsys):
    """Today each such run fails on its own, after the cluster started (and wrapped, before the
    integer check)."""
    path = tmp_path / "seeds.toml"
    path.write_text('stop = 0.01\n[grid]\n"plant.noise_seed" = [1, 99999999999]\n')
    status, _, err = run(capsys, "study", path, "--fmus", fmu_dir, "--out", tmp_path / "study")
    assert status == 2 and err == [
        "dualarm study: error: grid factor plant.noise_seed = 99999999999: 99999999999 is outside the range of "
        "Integer [-2147483648, 2147483647]"]
    assert not (tmp_path / "study" / "runs.parquet").exists()


def test_a_bad_value_in_a_study_files_set_table_names_the_file_not_set(fmu_dir, tmp_path, capsys):
    path = tmp_path / "fixed.toml"
    path.write_text('stop = 0.01\n[set]\n"plant.noise_seed" = 99999999999\n')
    status, _, err = run(capsys, "study", path, "--fmus", fmu_dir, "--out", tmp_path / "study")
    assert status == 2 and err == [
        f"dualarm study: error: study file {path}: [set] plant.noise_seed=99999999999: 99999999999 is outside the "
        "range of Integer [-2147483648, 2147483647]"]


# ---------------------------------------------------------------- -v, tracebacks, messages once

SUBCOMMANDS = {"build": [], "simulate": [], "export-ssp": ["--out", "x.ssp"], "reference": [], "study": [],
               "cosim": ["x.ssp"]}


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_v_is_accepted_after_every_subcommand_and_before_it(command):
    parser = dualarm.build_parser()
    assert parser.parse_args([command, "-v", *SUBCOMMANDS[command]]).verbose is True
    assert parser.parse_args(["-v", command, *SUBCOMMANDS[command]]).verbose is True
    assert parser.parse_args([command, *SUBCOMMANDS[command]]).verbose is False


DIVERGING = ["--stop", "1", "--step", "0.05"]   # the loop at h = 50 ms: the plant's state diverges at t = 0.4 s


@pytest.fixture
def stderr_logging():
    """The command line's logging on a stream of its own (basicConfig does nothing under pytest)."""
    root = logging.getLogger()
    handler = logging.StreamHandler()
    root.addHandler(handler)
    level = root.level
    yield handler
    root.removeHandler(handler)
    root.setLevel(level)


@pytest.mark.parametrize("verbose", [False, True], ids=["plain", "-v"])
def test_a_failed_run_has_one_traceback_with_v_and_none_without_and_its_message_once(
        verbose, fmu_dir, tmp_path, capsys, stderr_logging):
    argv = ["simulate", *(["-v"] if verbose else []), "--fmus", fmu_dir, *DIVERGING, "--out", tmp_path]
    status, _, err = run(capsys, *argv)
    text = "\n".join(err)
    assert status == 2
    assert text.count("Traceback (most recent call last)") == (1 if verbose else 0), text
    if not verbose:   # the FMU's message once: in the error, not also as it was logged
        assert text.count("NonFiniteStateError") == 1, text
        assert len(err) <= 4, err


def test_a_fault_of_the_program_is_one_line_and_its_traceback_only_with_v(capsys):
    def broken(args):
        return 1 // 0
    assert master_cli.run_command("prog", broken, argparse.Namespace(verbose=False)) == 1
    assert capsys.readouterr().err.splitlines() == [
        "prog: internal error: ZeroDivisionError: integer division or modulo by zero (-v shows the traceback)"]
    assert master_cli.run_command("prog", broken, argparse.Namespace(verbose=True)) == 1
    err = capsys.readouterr().err
    assert err.count("Traceback (most recent call last)") == 1 and err.rstrip().endswith(
        "prog: internal error: ZeroDivisionError: integer division or modulo by zero")


def test_built_is_said_once_per_fmu(tmp_path, capsys, caplog):
    caplog.set_level(logging.INFO)
    status, out, _ = run(capsys, "build", "--out", tmp_path)
    assert status == 0
    said = out + [record.getMessage() for record in caplog.records]
    for name in ("DualArmPlant", "MimoFsmcController", "LoadTrajectory"):
        assert sum(f"built {tmp_path / name}.fmu" in line for line in said) == 1, said


# ---------------------------------------------------------------- defaults and help

def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_command_has_the_one_controller_default(tmp_path):
    parser = dualarm.build_parser()
    for command in ("simulate", "reference", "export-ssp"):
        assert parser.parse_args([command, *SUBCOMMANDS[command]]).controller == DEFAULT_CONTROLLER, command
    assert study_of(parser.parse_args(["study"])).controllers == (DEFAULT_CONTROLLER,)
    path = tmp_path / "plain.toml"
    path.write_text("stop = 2\n")
    assert read_study(path).controllers == (DEFAULT_CONTROLLER,)
    for command, sub in _subparsers(parser).items():
        for action in sub._actions:
            if "--controller" in action.option_strings:
                assert f"default {DEFAULT_CONTROLLER}" in action.help or f"else {DEFAULT_CONTROLLER}" in action.help


def test_every_default_is_shown_in_help():
    missing = []
    for command, sub in _subparsers(dualarm.build_parser()).items():
        for action in sub._actions:
            shown = action.default not in (None, False, [], argparse.SUPPRESS) and action.help != argparse.SUPPRESS
            if shown and action.option_strings and "default" not in (action.help or ""):
                missing.append(f"{command} {action.option_strings[-1]}")
    assert missing == []


def test_cosim_help_names_both_fmi_versions():
    for parser in (_subparsers(dualarm.build_parser())["cosim"], master_cli.build_parser()):
        assert "FMI 2.0 and FMI 3.0" in " ".join(parser.format_help().split()) or \
               "FMI 2.0 and 3.0" in " ".join(parser.format_help().split())


def test_the_algorithm_is_named_for_what_it_is_and_keeps_its_old_name():
    assert isinstance(make_algorithm("ordered"), GaussSeidel) and make_algorithm("ordered").name == "ordered"
    assert isinstance(make_algorithm("gauss-seidel"), GaussSeidel)   # the old name, an alias
    args = master_cli.build_parser().parse_args(["x.ssp"])
    assert args.algorithm == "ordered"
    assert dualarm.build_parser().parse_args(["simulate", "--algorithm", "gauss-seidel"]).algorithm == "gauss-seidel"
    doc = " ".join((ROOT / "docs" / "master.md").read_text().split())
    assert "It is *not* the sequential scheme that other masters" in doc and "### Ordered (default" in doc


# ---------------------------------------------------------------- physical words, refusals with reasons

def test_a_grip_that_cannot_hold_its_load_is_said_so_beside_the_numbers(fmu_dir, tmp_path, capsys):
    status, _, err = run(capsys, "simulate", "--fmus", fmu_dir, "--stop", "2.1", "--set", "plant.load_mass_initial=4",
                         "--set", "plant.mu=0.2", "--set", "plant.noise_std=0", "--out", tmp_path)
    text = "\n".join(err)
    assert status == 2
    assert ("fsmc: the grip cannot hold the load: holding m = 4 kg by friction with mu = 0.2 takes a grip force "
            "F1 + F2 >= m g / mu = 196.2 N") in text
    assert "ForceSolveError: implicit interaction-force solve did not converge" in text   # the numbers, beside


def test_tolerance_on_the_sampled_data_loop_is_refused_at_its_first_step_with_the_reason(fmu_dir, tmp_path, capsys):
    ssp = export_ssp(tmp_path / "loop.ssp", fmu_dir)
    status, _, err = run(capsys, "cosim", ssp, "--stop", "0.1", "--tolerance", "1e-3", "--out", tmp_path / "t.csv")
    text = "\n".join(err)
    assert status == 2
    assert "error-controlled step at t=0.0: the error does not shrink with the step" in text
    assert "most on controller.u[" in text and "sampled-data controller" in text
    assert "at h = 4e-05 s" in text   # refused after three attempts, not at the minimum step of 1e-09 s
    doc = " ".join((ROOT / "docs" / "master.md").read_text().split())
    assert "**A loop with a sampled-data controller**" in doc
