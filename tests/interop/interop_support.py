"""Helpers of the interop tests: external tools, the master's runs, ecos and FMPy drivers.

Not a conftest (fixtures live in tests/interop/conftest.py): the test modules import it by name.
"""
from __future__ import annotations

import csv
import functools
import shutil
import subprocess
import types
from pathlib import Path

import numpy as np

from external import require_or_skip
from orchestration.dualarm.closed_loop import closed_loop
from orchestration.master import Jacobi, System, VariableRef, simulate
from orchestration.master.values import ssp_type
from tiny_fmus import build_tiny_fmus, chain

HERE = Path(__file__).resolve().parent
STOP, H = 6.0, 1e-3
STEPS = 6000
THETA = tuple(f"plant.theta[{i}]" for i in range(1, 5))
OMEGA = tuple(f"plant.omega[{i}]" for i in range(1, 5))
U = tuple(f"controller.u[{i}]" for i in range(1, 5))
THETA_REF = tuple(f"trajectory.theta_ref[{i}]" for i in range(1, 5))
#: The closed-loop variables the interop tests compare.
COMPARED = THETA + OMEGA + U + THETA_REF


def import_ecospy():
    """The ecospy package, or skip (fail in CI) if it or Debian's libtbb12 is missing."""
    try:
        import ecospy
    except ModuleNotFoundError:
        require_or_skip("ecospy is not installed (pip install ecospy, or the project's [test] extra)")
    except OSError as exc:  # libecosc.so cannot be loaded: libtbb.so.12 missing
        require_or_skip(f"ecospy's native library does not load ({exc}); install libtbb12 "
                        "(apt-get install libtbb12)")
    ecospy.EcosLib.set_log_level("warn")
    return ecospy


def ecos_binary(folder: Path) -> Path:
    """A runnable copy of the ``ecos`` command line shipped in the ecospy wheel.

    The wheel installs ``binaries/ecos`` without the exec bit, so it is copied into
    ``folder`` and made executable (the installed package is left as it is).
    """
    ecospy = import_ecospy()
    shipped = Path(ecospy.__file__).parent / "binaries" / "ecos"
    if not shipped.is_file():
        require_or_skip(f"the ecospy wheel has no ecos binary at {shipped}")
    target = folder / "ecos"
    shutil.copyfile(shipped, target)
    target.chmod(0o755)
    return target


def run_ecos_cli(ecos: Path, ssp: Path, folder: Path, stop: str, *options: str,
                 env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """``ecos simulate --path SSP --stepSize 0.001 --stopTime STOP`` in ``folder``, as a user without
    Python would run it: the environment is only ``PATH=/usr/bin:/bin`` (no LD_PRELOAD, no PYTHON*
    variable) and ``TMPDIR`` (the folder ecos extracts the SSP into and leaves behind: the test's),
    and ``env`` if given."""
    scratch = folder / "tmp"
    scratch.mkdir(exist_ok=True)
    return subprocess.run([str(ecos), "simulate", "--path", str(ssp), "--stepSize", "0.001",
                           "--stopTime", stop, *options],
                          cwd=folder, env={"PATH": "/usr/bin:/bin", "TMPDIR": str(scratch), **(env or {})},
                          capture_output=True, text=True, timeout=300)


def read_ecos_csv(path: Path) -> tuple[dict[str, np.ndarray], dict[str, list[str]]]:
    """ecos's CSV (``", "`` separated, ``instance::variable[TYPE]`` headers) as ``instance.variable``
    columns: ``(numbers, texts)``, the numeric columns parsed and every column as written."""
    with open(path, newline="") as file:
        rows = list(csv.reader(file, skipinitialspace=True))
    header = [name.rsplit("[", 1)[0].replace("::", ".", 1) if name.endswith(("[REAL]", "[INT]", "[BOOL]", "[STR]"))
              else name for name in rows[0]]
    texts = {name: [row[j] for row in rows[1:]] for j, name in enumerate(header)}
    numbers = {}
    for name, column in texts.items():
        try:
            numbers[name] = np.array([float(v) for v in column])
        except ValueError:
            pass  # a String column
    return numbers, texts


def require_python_binding() -> None:
    """Skip (fail in CI) where this Python cannot be bound to a pythonfmu FMU (no shared libpython or
    no Python.h): those FMUs then need a Python host, so they cannot run in the ecos command line.
    The standalone FMUs need no such thing."""
    from fmus.packaging.shim import python_binding

    if python_binding() is None:  # the reason is logged
        require_or_skip("this Python cannot be bound to an FMU (no shared libpython or no Python.h), "
                        "so the pythonfmu FMUs cannot run in a host without Python")


@functools.lru_cache(maxsize=None)
def master_result(fmu_dir: Path, algorithm, controller: str = "fsmc", runtime: str = "python") -> np.ndarray:
    """Our master on the closed loop of the FMI 2.0 FMUs of ``runtime`` in ``fmu_dir``, 6 s at 1 ms,
    the COMPARED columns (cached)."""
    return simulate(closed_loop(fmu_dir, controller, runtime=runtime), STOP, step=H, algorithm=algorithm,
                    variables=COMPARED, progress=False)


class JacobiThenRefresh(Jacobi):
    """Our Jacobi exchange, then every variable read once more after the inputs are set.

    The dynamics are Jacobi's (the second read reaches no input before the step); only the
    recorded feedthrough outputs change: they show the inputs set at t_k. This is the
    exchange of ecos (``simulation::step``: transfer, then ``apply_sets`` and ``apply_gets``
    on every instance), so it reproduces every column ecos reports.
    """

    name = "jacobi-then-refresh"

    def setup(self, network) -> None:
        super().setup(network)
        self._step = self._step + [t for t in self._step if t.kind == "get"]


def ecos_id(ref) -> str:
    """``instance::variable``, ecos's name of ``instance.variable``."""
    ref = VariableRef.parse(ref)
    return f"{ref.instance}::{ref.name}"


def ecos_structure(ecospy, system: System):
    """An ecospy structure with the instances and connections of ``system`` (no parameters).

    The FMUs may be FMI 2.0 or FMI 3.0 ones, mixed: ecos connects an FMI 3.0 Float64 (Float32)
    as a real, an Int32 (any integer type) as an int (:func:`~orchestration.master.values.ssp_type`).
    """
    structure = ecospy.EcosSimulationStructure()
    for component in system.components():
        structure.add_model(component.name, str(component.fmu_path))
    connect = {"Real": structure.make_real_connection, "Boolean": structure.make_bool_connection,
               "Integer": structure.make_int_connection, "String": structure.make_string_connection}
    for connection in system.connections:
        connect[ssp_type(system.variable(connection.source).type)](ecos_id(connection.source),
                                                                    ecos_id(connection.target))
    return structure


def run_ecos(ecospy, names, steps: int, step_size: float, *, structure=None, ssp_path=None,
             parameter_set: str | None = None) -> dict[str, np.ndarray]:
    """Run ecos in this process; the Real ``names`` after init and after every step.

    The values are read with ``get_real`` in a listener's post-step callback: full doubles
    (ecos's CSV has 6 decimals). Returns ``{"time": ..., name: ...}``, ``steps + 1`` rows.
    """
    rows = []
    ids = [ecos_id(n) for n in names]

    with ecospy.EcosSimulation(step_size=step_size, structure=structure,
                               ssp_path=None if ssp_path is None else str(ssp_path)) as simulation:

        class Recorder(ecospy.SimulationListener):
            def post(self, info):
                rows.append([info.time] + [simulation.get_real(i) for i in ids])

        simulation.add_listener("recorder", Recorder())
        if simulation.init(parameter_set=parameter_set) is False:
            raise RuntimeError(f"ecos init failed: {ecospy.EcosLib.get_last_error()}")
        rows.append([simulation.get_time()] + [simulation.get_real(i) for i in ids])
        simulation.step(steps)
        simulation.terminate()
    table = np.array(rows)
    return {"time": table[:, 0], **{n: table[:, j + 1] for j, n in enumerate(names)}}


def import_libcosim() -> types.SimpleNamespace:
    """libcosimpy's modules (``execution``, ``slave``, ``observer``, ``error``: the last error's
    message), or skip (fail in CI) if libcosimpy is missing or its native library does not load."""
    try:
        from libcosimpy import CosimExecution, CosimLogging, CosimObserver, CosimSlave
        from libcosimpy._internal import get_last_error_message
    except ModuleNotFoundError:
        require_or_skip("libcosimpy is not installed (pip install libcosimpy, or the project's [test] extra)")
    except OSError as exc:  # libcosimc.so cannot be loaded
        require_or_skip(f"libcosimpy's native library does not load ({exc})")
    CosimLogging.log_output_level(CosimLogging.CosimLogLevel.WARNING)  # its default prints FMI Library's debug
    return types.SimpleNamespace(execution=CosimExecution.CosimExecution, slave=CosimSlave,
                                 observer=CosimObserver.CosimObserver, error=get_last_error_message)


def run_libcosim(libcosim, ssp: Path, names, steps: int, step_ns: int) -> dict[str, np.ndarray]:
    """libcosim's fixed-step algorithm on ``ssp`` (its parameter bindings applied) at ``step_ns``
    nanoseconds, in this process: the Real ``names`` after every step, read by a last-value
    observer, as full doubles. Returns ``{"time_ns": ..., name: ...}``, ``steps`` rows (libcosim
    initializes in its first step: there is no row of the initial values)."""
    execution = libcosim.execution.from_ssp_file(str(ssp), step_size=step_ns)
    observer = libcosim.observer.create_last_value()
    assert execution.add_observer(observer), libcosim.error()
    slaves = {info.name.decode(): info.index for info in execution.slave_infos()}
    wanted: dict[int, list[tuple[int, str]]] = {}  # slave index -> [(value reference, name)]
    for name in names:
        ref = VariableRef.parse(name)
        index = slaves[ref.instance]
        references = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
        wanted.setdefault(index, []).append((references[ref.name], name))
    columns: dict[str, list[float]] = {name: [] for name in names}
    times = []
    for _ in range(steps):
        if not execution.step():
            raise RuntimeError(f"libcosim's step failed: {libcosim.error()}")
        times.append(execution.status().current_time)
        for index, refs in wanted.items():
            for (_, name), value in zip(refs, observer.last_real_values(index, [r for r, _ in refs])):
                columns[name].append(value)
    return {"time_ns": np.array(times, dtype=np.int64), **{n: np.array(v) for n, v in columns.items()}}


def reads_as(value: float, text: str) -> bool:
    """True if ``value`` written with as many significant digits as ``text`` (a number quoted in
    docs/other-tools.md, ``"8.8e-6"``, ``"1.64"``) is that number."""
    digits = len(text.lower().split("e")[0].lstrip("-").replace(".", "").lstrip("0"))
    return float(f"{value:.{digits}g}") == float(text)


def max_difference(a, b, names) -> dict[str, float]:
    """``{name: max |a[name] - b[name]|}``."""
    return {n: float(np.max(np.abs(np.asarray(a[n]) - np.asarray(b[n])))) for n in names}


def tiny_fmus(dest: Path) -> dict[str, Path]:
    """The master's tiny pythonfmu FMUs (tests/tiny_fmus), built into ``dest``."""
    return build_tiny_fmus(dest)


def tiny_chain(fmus: dict[str, Path]) -> System:
    """The master tests' chain src -> g1 (k=2) -> g2 (k=3) -> int (tiny_fmus.chain)."""
    return chain(fmus)


CHAIN = ("src.y", "g1.y", "g2.y", "int.x")
