"""The paper's closed loop as a system of the three FMUs.

    trajectory.theta_ref[i] -> controller.theta_ref[i]
    trajectory.omega_ref[i] -> controller.omega_ref[i]
    plant.theta[i]          -> controller.theta[i]
    plant.omega[i]          -> controller.omega[i]
    controller.u[i]         -> plant.u[i]
    trajectory.grip         -> plant.grip

Only FMU files and variable names are used here: any FMUs with these interfaces fit, of FMI 2.0
(``NAME.fmu``) or FMI 3.0 (``NAME-fmi3.fmu``), pythonfmu's or standalone (``NAME-c.fmu``,
``NAME-c-fmi3.fmu``), or any mix of them: the variable names are the same.
"""
from __future__ import annotations

import dataclasses
import functools
from pathlib import Path
from typing import Mapping, Sequence

from fmus.packaging.names import RUNTIMES, fmu_file_name

from orchestration.master import Component, System, VariableRef
from orchestration.master.values import parse_text, start_value
from plant.parameters import PlantParameters

from .settings import CONTROLLERS, Setting, check_settings

__all__ = ["INSTANCES", "CONNECTIONS", "fmu_paths", "closed_loop", "plant_parameters"]

#: Instance name -> model identifier (the .fmu file's stem).
INSTANCES = {"trajectory": "LoadTrajectory", "controller": "MimoFsmcController", "plant": "DualArmPlant"}

CONNECTIONS = tuple(
    [(f"trajectory.{v}_ref[{i}]", f"controller.{v}_ref[{i}]") for v in ("theta", "omega") for i in range(1, 5)]
    + [(f"plant.{v}[{i}]", f"controller.{v}[{i}]") for v in ("theta", "omega") for i in range(1, 5)]
    + [(f"controller.u[{i}]", f"plant.u[{i}]") for i in range(1, 5)]
    + [("trajectory.grip", "plant.grip")]
)


def _per_instance(what: str, choice, default, allowed) -> dict:
    """``choice`` (one value, or a mapping of some instances to values) for every instance."""
    chosen = dict(choice) if isinstance(choice, Mapping) else dict.fromkeys(INSTANCES, choice)
    unknown = sorted(set(chosen) - set(INSTANCES))
    if unknown:
        raise ValueError(f"no instance {', '.join(unknown)} in the closed loop (instances: {', '.join(INSTANCES)})")
    wrong = sorted({repr(v) for v in chosen.values() if v not in allowed})
    if wrong:
        raise ValueError(f"{what} must be one of {', '.join(map(repr, allowed))}, got {', '.join(wrong)}")
    return {name: chosen.get(name, default) for name in INSTANCES}


def fmu_paths(fmu_dir: str | Path, fmi: int | Mapping[str, int] = 2,
              runtime: str | Mapping[str, str] = "python") -> dict[str, Path]:
    """The three FMU files in ``fmu_dir`` by instance name (a clear error if one is missing): of
    FMI version ``fmi`` (2 or 3) and ``runtime`` ("python": pythonfmu's; "c": the standalone
    FMUs), each also per instance name (``fmi={"controller": 3}``, ``runtime={"plant": "c"}``;
    the others FMI 2.0, python)."""
    fmu_dir = Path(fmu_dir)
    versions = _per_instance("fmi", fmi, 2, (2, 3))
    runtimes = _per_instance("runtime", runtime, "python", RUNTIMES)
    paths = {name: fmu_dir / fmu_file_name(model, versions[name], runtimes[name]) for name, model in INSTANCES.items()}
    missing = [str(p) for p in paths.values() if not p.is_file()]
    if missing:
        options = "" if set(versions.values()) <= {2} else " --fmi both"
        options += "" if set(runtimes.values()) <= {"python"} else " --runtime both"
        raise FileNotFoundError(f"FMU(s) not found: {', '.join(missing)} (build them with "
                                f"`dualarm build{options} --out {fmu_dir}`)")
    return paths


def closed_loop(fmu_dir: str | Path, controller: str = "fsmc", settings: Sequence[Setting] = (),
                fmi: int | Mapping[str, int] = 2, runtime: str | Mapping[str, str] = "python") -> System:
    """The closed loop of the FMUs in ``fmu_dir`` with MIMO-FSMC or SMC and start values, of FMI
    version ``fmi`` and ``runtime`` (see :func:`fmu_paths`): any choice gives the same numbers."""
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be 'fsmc' or 'smc', got {controller!r}")
    files = tuple((name, str(path), _identity(path)) for name, path in fmu_paths(fmu_dir, fmi, runtime).items())
    system = _connected(files).copy()
    system.set_start("controller.fuzzy", controller == "fsmc")
    check_settings(settings, tuple(INSTANCES))
    for s in settings:
        variable = system.find_variable(s.key)
        try:  # an unknown variable is left to set_start's clear message
            value = s.text if variable is None else parse_text(variable.type, s.text)
            system.set_start(s.key, value)
        except (KeyError, ValueError, TypeError) as exc:
            raise ValueError(f"{s.given}: {exc}") from None
    return system


def _identity(path: Path) -> tuple:
    """What tells one file from another, or from itself rewritten: device, inode, size and
    modification time."""
    status = path.stat()
    return status.st_dev, status.st_ino, status.st_size, status.st_mtime_ns


@functools.lru_cache(maxsize=8)
def _connected(files: tuple[tuple[str, str, tuple], ...]) -> System:
    """The instances of ``files`` ((instance, path, identity), ...) connected, without start
    values: made once while the files stay the same (a study's worker describes the same loop for
    every run), and copied (:meth:`System.copy`) for each loop of them."""
    system = System("dual_arm_closed_loop")
    for name, path, _ in files:
        system.add_instance(name, path)
    for source, target in CONNECTIONS:
        system.connect(source, target)
    return system


@functools.cache
def _default_plant() -> PlantParameters:
    return PlantParameters()


def plant_parameters(system: System, instance: str = "plant") -> PlantParameters:
    """The parameters the plant instance of ``system`` runs with, as the library's object.

    Each field is the instance's start value if one is set, else its FMU's default; a field the
    FMU does not have (another plant FMU) keeps the library's default. The summary and the
    figures take mu, g and d2 from here.
    """
    starts = system.start_values
    values = {}
    for name, vector, refs, defaults in _plant_fields(system.component(instance)):
        found = tuple(starts.get(ref, default) for ref, default in zip(refs, defaults))
        if None not in found:
            values[name] = found if vector else found[0]
    return dataclasses.replace(_default_plant(), **values)


@functools.lru_cache(maxsize=8)
def _plant_fields(component: Component) -> tuple[tuple[str, bool, tuple[VariableRef, ...], tuple], ...]:
    """Per field of PlantParameters: its name, whether it is a vector, the variables of
    ``component`` that hold it (``name``, or ``name[1]`` .. ``name[n]``) and their FMU defaults
    (None for a variable the FMU does not have)."""
    defaults = _default_plant()
    fields = []
    for f in dataclasses.fields(PlantParameters):
        default = getattr(defaults, f.name)
        names = [f"{f.name}[{i}]" for i in range(1, len(default) + 1)] if isinstance(default, tuple) else [f.name]
        variables = [component.variables.get(name) for name in names]
        fields.append((f.name, isinstance(default, tuple), tuple(VariableRef(component.name, name) for name in names),
                       tuple(None if v is None else start_value(v) for v in variables)))
    return tuple(fields)
