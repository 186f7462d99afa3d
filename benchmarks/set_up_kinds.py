"""bench_cosim.py's set-up figures: the three FMUs of each kind (FMI version, runtime) set up in
fmpy (in this process and in fresh processes, ``fmpy_set_up.py``) and in a C host of their own
(``c/host.c``, fresh processes with no Python), the kinds taking turns; and each FMU's doStep
alone in the C host."""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from fmpy_set_up import set_up_rounds
from fmus.packaging.names import fmu_file_name
from fmus.packaging.native import fmi_headers
from orchestration.dualarm.closed_loop import INSTANCES

RUNTIMES = ("python", "c")
#: How the reports name each runtime.
LABELS = {"python": "pythonfmu", "c": "standalone"}
HERE = Path(__file__).resolve().parent
#: The C host's rounds of setting the FMUs up again, and its doSteps of each FMU, in each process.
HOST_ROUNDS, HOST_STEPS = 20, 2000


class Extracted:
    """The three FMUs of one kind (FMI version, runtime), extracted once into ``out``: what a host
    needs to load them (folder, modelIdentifier, token, the binary, the resource location)."""

    def __init__(self, fmu_dir: Path, fmi: int, runtime: str, out: Path):
        from fmpy import extract, read_model_description

        self.fmi, self.runtime, self.fmus = fmi, runtime, []
        for name, model in INSTANCES.items():
            path = fmu_dir / fmu_file_name(model, fmi, runtime)
            folder = Path(extract(str(path), unzipdir=str(out / path.stem)))
            md = read_model_description(str(folder))
            identifier = md.coSimulation.modelIdentifier
            binary = folder / "binaries" / ("linux64" if fmi == 2 else "x86_64-linux") / f"{identifier}.so"
            resources = "-" if runtime == "c" else (
                (folder / "resources").as_uri() if fmi == 2 else f"{folder / 'resources'}{os.sep}")
            self.fmus.append((name, str(folder), identifier, md.guid, str(binary), resources))

    @property
    def label(self) -> str:
        return f"{LABELS[self.runtime]} FMI {self.fmi}.0 ({fmu_file_name('NAME', self.fmi, self.runtime)})"

    def fmpy_arguments(self) -> list[tuple[str, str, str]]:
        return [(folder, identifier, token) for _, folder, identifier, token, _, _ in self.fmus]

    def host_arguments(self) -> list[str]:
        return [a for name, _, _, token, binary, resources in self.fmus for a in (name, binary, token, resources)]


def compile_host(out: Path) -> Path:
    """The benchmark's C host (``c/host.c``), compiled into ``out`` with the system compiler."""
    from fmus.packaging.native import compiler

    cc = compiler()
    if cc is None:
        raise RuntimeError("no C compiler (Debian package gcc): the standalone FMUs need one to be built too")
    out.mkdir(parents=True, exist_ok=True)
    host = out / "host"
    subprocess.run([*cc.split(), "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror",
                    f"-I{fmi_headers()}", "-o", str(host), str(HERE / "c" / "host.c"), "-ldl"], check=True)
    return host


def host_run(host: Path, kind: Extracted, step: float) -> dict:
    """One run of the C host (a fresh process) on the three FMUs of ``kind``: its figures in seconds
    (``load``, ``set-up``: the three together at the process's first; ``again``: the median round
    after; ``step``: per FMU, one doStep)."""
    result = subprocess.run([str(host), str(kind.fmi), str(HOST_ROUNDS), str(HOST_STEPS), repr(step),
                             *kind.host_arguments()], capture_output=True, text=True, check=True)
    figures: dict = {"load": 0.0, "set-up": 0.0, "step": {}}
    for line in result.stdout.splitlines():
        words = line.split()
        if not words:
            continue
        if words[0] == "load":
            figures["load"] += float(words[2])
        elif words[0] in ("instantiate", "initialize"):
            figures["set-up"] += float(words[2])
        elif words[0] == "all":
            figures["again"] = float(words[1])
        elif words[0] == "step":
            figures["step"][words[1]] = float(words[2])
    return figures


def fmpy_fresh(kind: Extracted) -> tuple[float, float]:
    """(load, set-up) of the three FMUs of ``kind`` in a fresh process that imports only fmpy
    first (``fmpy_set_up.py``), in seconds."""
    arguments = [a for fmu in kind.fmpy_arguments() for a in fmu]
    result = subprocess.run([sys.executable, str(HERE / "fmpy_set_up.py"), str(kind.fmi), "0", *arguments],
                            capture_output=True, text=True, check=True)
    first = json.loads(result.stdout)["first"]
    return sum(load for load, _ in first), sum(set_up for _, set_up in first)


def fmpy_here(kind: Extracted) -> tuple[float, float]:
    """(load, set-up) of the three FMUs of ``kind`` in this process, in seconds: one round."""
    figures, = set_up_rounds(kind.fmi, kind.fmpy_arguments(), 1)
    return sum(load for load, _ in figures), sum(set_up for _, set_up in figures)


def _ms(seconds: float) -> str:
    return f"{1e3 * seconds:8.3f}"


def report_set_up(fmu_dir: Path, out: Path, repeat: int, step: float) -> dict:
    """Set the three FMUs of each kind up in fmpy (this process, fresh processes) and in the C host
    (fresh processes); print the figures. Returns (fmi, runtime) -> the C host's doSteps (the best
    of each FMU's medians)."""
    host = compile_host(out)
    kinds = [Extracted(fmu_dir, fmi, runtime, out / f"fmi{fmi}-{runtime}") for fmi in (2, 3) for runtime in RUNTIMES]
    repeat = max(repeat, 1)
    print("\nsetting up the three FMUs (extracted, their modelDescriptions read), in ms, summed over the three:")
    print("  load: fmpy's FMU2Slave(...)/FMU3Slave(...) (dlopen and fmpy's binding of every FMI function), "
          "or the C host's dlopen and dlsym;")
    print("  set-up: instantiate through exitInitializationMode (FMI 2.0: with fmi2SetupExperiment), "
          "the inputs at their start values;")
    print(f"  fresh: the first in a fresh process, best [median] of {repeat}; fmpy's imports only fmpy before; "
          f"the C host has no Python (a pythonfmu FMU starts its own)")
    figures = {kind.label: ([], [], []) for kind in kinds}   # fmpy here, fmpy fresh, the C host
    for _ in range(repeat):     # the kinds take turns, so that a change of the machine's speed falls on all
        for kind in kinds:
            for measured, measure in zip(figures[kind.label], (fmpy_here, fmpy_fresh,
                                                               lambda k: host_run(host, k, step))):
                measured.append(measure(kind))
    steps = {}
    for kind in kinds:
        in_process, fresh_fmpy, fresh_host = figures[kind.label]
        here = min(in_process, key=sum)
        print(f"  {kind.label}")
        print(f"    fmpy, this process       load {_ms(here[0])}  set-up {_ms(here[1])}  together "
              f"{_ms(sum(here))}   (best of {repeat} rounds)")
        best = min(fresh_fmpy, key=sum)
        print(f"    fmpy, a fresh process    load {_ms(best[0])}  set-up {_ms(best[1])}  together "
              f"{_ms(sum(best))}   [{_ms(statistics.median(map(sum, fresh_fmpy))).strip()}]")
        best = min(fresh_host, key=lambda f: f["load"] + f["set-up"])
        print(f"    C host, a fresh process  load {_ms(best['load'])}  set-up {_ms(best['set-up'])}  together "
              f"{_ms(best['load'] + best['set-up'])}   "
              f"[{_ms(statistics.median(f['load'] + f['set-up'] for f in fresh_host)).strip()}]")
        print(f"    C host, again                           set-up "
              f"{_ms(min(f['again'] for f in fresh_host))}   (the median of {HOST_ROUNDS} rounds after the first, "
              f"the best process's)")
        steps[kind.fmi, kind.runtime] = {name: min(f["step"][name] for f in fresh_host) for name in INSTANCES}
    print(f"  one doStep of each FMU alone in the C host, us (the median of {HOST_STEPS}, inputs at their start "
          f"values, best of {repeat} processes):")
    for kind in kinds:
        print(f"    {kind.label:36s} " + ", ".join(f"{name} {1e6 * s:.2f}"
                                                   for name, s in steps[kind.fmi, kind.runtime].items()))
    return steps
