"""Outputs (issue 20, item 4): the target is checked before the run, temporary names are the
process's own, and CSV column names are quoted per RFC 4180 and read back."""

import os
import stat
import zipfile

import numpy as np
import pytest

from external import skip_without_compiler
from fmus.packaging.archive import write_zip
from orchestration.dualarm import cli as dualarm
from orchestration.master import Execution, System, TimeSeriesRecorder, read_csv, write_csv, write_ssp
from orchestration.master import cli
from orchestration.master.results import csv_header
from orchestration.master.streams import CsvStream
from tiny_fmus import chain
from tiny_fmus.c_fmu import build_c_fmu, c_compiler

H = 0.05


def unwritable_folder(tmp_path):
    """A folder where no file can be made: read-only for a user; for root, which writes
    anywhere chmod allows, sysfs's root."""
    if os.geteuid() == 0:
        return "/sys"
    folder = tmp_path / "read-only"
    folder.mkdir()
    folder.chmod(stat.S_IRUSR | stat.S_IXUSR)
    return folder


def targets(tmp_path):
    (tmp_path / "folder.csv").mkdir()
    os.mkfifo(tmp_path / "fifo.csv")
    (tmp_path / "file").write_text("a regular file")
    (tmp_path / "busy.partial.csv").mkdir()
    cases = {"an existing directory": (tmp_path / "folder.csv", "is a directory"),
             "a fifo": (tmp_path / "fifo.csv", "is not a regular file"),
             "a folder that is a file": (tmp_path / "file" / "run.csv", "file is not a directory"),
             "its partial file a directory": (tmp_path / "busy.csv", "busy.partial.csv is a directory"),
             "an unwritable folder": (f"{unwritable_folder(tmp_path)}/run.csv", "cannot write in")}
    if os.geteuid() == 0:   # a device node of the test's own (as root, /dev/null would be replaced)
        os.mknod(tmp_path / "null.csv", 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        cases["a character device"] = (tmp_path / "null.csv", "is not a regular file")
    return cases


CASES = ["an existing directory", "a fifo", "a folder that is a file", "its partial file a directory",
         "an unwritable folder", "a character device"]


@pytest.mark.parametrize("case", CASES)
def test_cosim_refuses_an_output_that_cannot_take_the_result_before_loading_any_fmu(tiny_ssp, tmp_path, capsys,
                                                                                    monkeypatch, case):
    cases = targets(tmp_path)
    if case not in cases:
        pytest.skip("only root can make a device node")
    out, message = cases[case]
    before = {p: (p.stat().st_mode, p.stat().st_ino) for p in tmp_path.iterdir()}

    def no_loading(*args, **kwargs):
        raise AssertionError("the system was loaded")

    monkeypatch.setattr(cli, "read_ssp", no_loading)
    assert cli.main([str(tiny_ssp), "--out", str(out)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{cli.PROG}: error: --out ") and message in lines[0], lines
    assert {p: (p.stat().st_mode, p.stat().st_ino) for p in tmp_path.iterdir()} == before


def test_simulate_refuses_an_output_folder_that_is_a_file_before_building(tmp_path, capsys, monkeypatch):
    (tmp_path / "results").write_text("a regular file")

    def no_build(*args, **kwargs):
        raise AssertionError("the FMUs were built")

    monkeypatch.setattr(dualarm, "_build", no_build)
    assert dualarm.main(["simulate", "--out", str(tmp_path / "results")]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and "--out" in lines[0] and "results is not a directory" in lines[0], lines


def test_simulate_refuses_a_result_name_that_is_a_directory_before_building(tmp_path, capsys, monkeypatch):
    (tmp_path / "smc.csv").mkdir()
    monkeypatch.setattr(dualarm, "_build", lambda *a, **k: pytest.fail("the FMUs were built"))
    assert dualarm.main(["simulate", "--controller", "both", "--out", str(tmp_path)]) == 2
    assert "smc.csv is a directory" in capsys.readouterr().err


def test_a_second_run_writing_the_same_result_is_refused(tiny_ssp, tmp_path, capsys):
    out = tmp_path / "run.csv"
    first = CsvStream(out, np.dtype([("time", np.float64)]))   # a run that is writing out
    try:
        assert cli.main([str(tiny_ssp), "--step", str(H), "--out", str(out)]) == 2
    finally:
        first.finish(complete=False)
    assert "run.partial.csv is being written by another run" in capsys.readouterr().err


def test_a_partial_file_that_a_dead_run_left_is_taken_over(tiny_ssp, tmp_path):
    out = tmp_path / "run.csv"
    (tmp_path / "run.partial.csv").write_text("time\n0.0\n")
    assert cli.main([str(tiny_ssp), "--step", str(H), "--out", str(out)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"] and len(read_csv(out)) == 11


# ---------------------------------------------------------------- temporary names

def test_the_builders_archive_takes_a_temporary_name_of_its_own(tmp_path):
    target = tmp_path / "DualArmPlant.fmu"
    (tmp_path / "DualArmPlant.fmu.partial").mkdir()   # the fixed name of another build, in progress
    write_zip(target, {"a.txt": b"a"})
    assert zipfile.ZipFile(target).read("a.txt") == b"a"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["DualArmPlant.fmu", "DualArmPlant.fmu.partial"]


def test_an_ssp_takes_a_temporary_name_of_its_own(tiny_fmus, tmp_path):
    (tmp_path / "chain.ssp.partial").mkdir()
    path = write_ssp(chain(tiny_fmus), tmp_path / "chain.ssp")
    assert zipfile.is_zipfile(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["chain.ssp", "chain.ssp.partial"]


# ---------------------------------------------------------------- RFC 4180 names

AWKWARD = ["time", 'plant.a,b', 'plant."q"', "plant.line\nbreak", "plant.plain"]


@pytest.mark.parametrize("text", [False, True], ids=["numbers", "with a text column"])
def test_column_names_are_quoted_and_read_back(tmp_path, text):
    fields = [(name, np.float64) for name in AWKWARD] + ([("plant.label", object)] if text else [])
    data = np.zeros(3, dtype=fields)
    data["time"] = [0.0, 0.5, 1.0]
    data['plant.a,b'] = [1.5, 2.5, -3.0]
    if text:
        data["plant.label"] = ["x", 'y, "z"', "w"]
    path = write_csv(tmp_path / "run.csv", data)
    result = read_csv(path)
    assert result.dtype.names == data.dtype.names
    for name in data.dtype.names:
        assert result[name].tolist() == data[name].tolist()


def test_plain_names_are_not_quoted():
    assert csv_header(np.dtype([("time", float), ("plant.theta[1]", float)])) == "time,plant.theta[1]\n"


def test_a_recorded_variable_whose_name_has_a_comma_reads_back(tmp_path):
    if c_compiler() is None:
        skip_without_compiler("no C compiler found (install gcc or set CC) to build the C FMU")
    system = System("odd")
    system.add_instance("a,b", build_c_fmu(tmp_path))
    out = tmp_path / "run.csv"
    with Execution(system, step=H, observers=[TimeSeriesRecorder(["a,b.y"], path=out)], stop=0.2) as execution:
        execution.run(0.2)
    assert read_csv(out).dtype.names == ("time", "a,b.y")
