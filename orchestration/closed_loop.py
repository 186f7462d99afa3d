"""The paper's closed loop as a system of the three FMUs (interfaces.md).

    trajectory.theta_ref[i] -> controller.theta_ref[i]
    trajectory.omega_ref[i] -> controller.omega_ref[i]
    plant.theta[i]          -> controller.theta[i]
    plant.omega[i]          -> controller.omega[i]
    controller.u[i]         -> plant.u[i]
    trajectory.grip         -> plant.grip

Only FMU files and variable names are used here: any FMUs with these interfaces fit.
"""
from __future__ import annotations

from pathlib import Path

from .settings import Setting, check_settings, parse_value
from .system import System

#: Instance name -> model identifier (the .fmu file's stem).
INSTANCES = {"trajectory": "LoadTrajectory", "controller": "MimoFsmcController", "plant": "DualArmPlant"}

CONNECTIONS = tuple(
    [(f"trajectory.{v}_ref[{i}]", f"controller.{v}_ref[{i}]") for v in ("theta", "omega") for i in range(1, 5)]
    + [(f"plant.{v}[{i}]", f"controller.{v}[{i}]") for v in ("theta", "omega") for i in range(1, 5)]
    + [(f"controller.u[{i}]", f"plant.u[{i}]") for i in range(1, 5)]
    + [("trajectory.grip", "plant.grip")]
)


def fmu_paths(fmu_dir: str | Path) -> dict[str, Path]:
    """The three FMU files in ``fmu_dir`` by instance name (a clear error if one is missing)."""
    fmu_dir = Path(fmu_dir)
    paths = {name: fmu_dir / f"{model}.fmu" for name, model in INSTANCES.items()}
    missing = [str(p) for p in paths.values() if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"FMU(s) not found: {', '.join(missing)} (build them with `dualarm build`)")
    return paths


def closed_loop(fmu_dir: str | Path, controller: str = "fsmc", settings: list[Setting] = ()) -> System:
    """The closed loop of the FMUs in ``fmu_dir`` with MIMO-FSMC or SMC and start values."""
    if controller not in ("fsmc", "smc"):
        raise ValueError(f"controller must be 'fsmc' or 'smc', got {controller!r}")
    system = System("dual_arm_closed_loop")
    for name, path in fmu_paths(fmu_dir).items():
        system.add_instance(name, path)
    for source, target in CONNECTIONS:
        system.connect(source, target)
    system.set_start("controller.fuzzy", controller == "fsmc")
    check_settings(settings, tuple(INSTANCES))
    for s in settings:
        try:
            system.set_start(s.key, _start_value(system, s))
        except (KeyError, ValueError, TypeError) as exc:
            raise ValueError(f"--set {s.key}={s.text}: {exc}") from None
    return system


#: A value of each FMI type, for :func:`~orchestration.settings.parse_value` to convert text like.
_LIKE = {"Real": 0.0, "Integer": 0, "Boolean": False}


def _start_value(system: System, s: Setting):
    """The text of ``--set`` as a value of the variable's FMI type (``set_start`` takes no text
    for a Real or an Integer). Unknown variables are left to ``set_start``'s clear message."""
    variable = system.find_variable(s.key)
    like = _LIKE.get(variable.type) if variable is not None else None
    return s.text if like is None else parse_value(s.text, like)
