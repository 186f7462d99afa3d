"""The run's settings: ``--set INSTANCE.VARIABLE=VALUE`` options, and the parameters they give.

The keys are the FMU variable names with the instance prefix, so the same keys mean the same
thing in ``simulate`` (FMU start values) and in ``reference`` (library parameters), and
:func:`run_parameters` gives the library parameters of either (what the summary and the figures
quote: mu, g, d2...).
"""
from __future__ import annotations

import dataclasses
import math
import re
import sys
from typing import Sequence

from controller.sliding_mode import ControllerParameters
from controller.trajectory import TrajectoryParameters
from orchestration.master.values import parse_text
from plant.noise import LARGEST_NORMAL
from plant.parameters import PlantParameters

__all__ = ["INSTANCES", "CONTROLLERS", "DEFAULT_CONTROLLER", "Setting", "RunParameters", "parse_setting", "parse_settings",
           "apply_settings", "check_settings", "run_parameters"]

INSTANCES = ("plant", "controller", "trajectory")
CONTROLLERS = ("fsmc", "smc")
#: The ``--controller`` of every command (simulate, reference, study, export-ssp) and of a study file.
DEFAULT_CONTROLLER = "fsmc"
_KEY = re.compile(r"^(?P<instance>[A-Za-z_]\w*)\.(?P<name>[A-Za-z_]\w*)(\[(?P<index>\d+)\])?$")


@dataclasses.dataclass(frozen=True)
class Setting:
    """One ``--set``: the instance, the FMU variable (``m[1]``), its base name and index, the text,
    and where it was given (``--set``, or a study file's ``[set]``: what an error names)."""

    instance: str
    variable: str
    name: str
    index: int | None
    text: str
    origin: str = dataclasses.field(default="--set", compare=False)

    @property
    def key(self) -> str:
        return f"{self.instance}.{self.variable}"

    @property
    def given(self) -> str:
        """``--set plant.mu=0.3``, or ``study file S.toml: [set] plant.mu=0.3``: the setting as given."""
        return f"{self.origin} {self.key}={self.text}"


def parse_setting(option: str, origin: str = "--set") -> Setting:
    """Parse ``instance.variable=value`` (``variable`` may be ``name[i]``), given at ``origin``."""
    key, sep, text = option.partition("=")
    key = key.strip()
    match = _KEY.match(key)
    if not sep or not match or not text.strip():
        raise ValueError(f"--set expects INSTANCE.VARIABLE=VALUE (e.g. plant.noise_std=0), got {option!r}")
    index = match["index"]
    return Setting(instance=match["instance"], variable=key.split(".", 1)[1], name=match["name"],
                   index=int(index) if index is not None else None, text=text.strip(), origin=origin)


def parse_settings(options) -> list[Setting]:
    settings = [parse_setting(o) for o in options or ()]
    seen = {}
    for s in settings:
        if s.key in seen:
            raise ValueError(f"--set {s.key} given twice ({seen[s.key]!r} and {s.text!r})")
        seen[s.key] = s.text
    return settings


def _fmi_type(value) -> str:
    """The FMI type of a library parameter's value (as its FMU variable has it)."""
    if isinstance(value, bool):
        return "Boolean"
    return "Integer" if isinstance(value, int) else "Real"


def apply_settings(params, settings: Sequence[Setting], instance: str):
    """A copy of the frozen dataclass ``params`` with the settings of ``instance`` applied."""
    changes: dict = {}
    names = {f.name for f in dataclasses.fields(params)}
    for s in settings:
        if s.instance != instance:
            continue
        if s.name not in names:
            raise ValueError(f"{s.origin} {s.key}: {instance} has no parameter {s.name!r}")
        current = changes.get(s.name, getattr(params, s.name))
        try:
            if isinstance(current, tuple):
                if s.index is None or not 1 <= s.index <= len(current):
                    raise ValueError(f"is a vector: give an element {s.name}[1]..{s.name}[{len(current)}]")
                items = list(current)
                items[s.index - 1] = parse_text(_fmi_type(items[s.index - 1]), s.text)
                changes[s.name] = tuple(items)
            else:
                if s.index is not None:
                    raise ValueError("is a scalar: give it without an index")
                changes[s.name] = parse_text(_fmi_type(current), s.text)
        except ValueError as exc:
            raise ValueError(f"{s.given}: {exc}") from None
    if not changes:
        return params
    try:
        return dataclasses.replace(params, **changes)
    except ValueError as exc:
        raise ValueError(f"--set for {instance}: {exc}") from None


def check_settings(settings: Sequence[Setting], instances=INSTANCES) -> None:
    """Reject settings of unknown instances and of ``controller.fuzzy`` (``--controller`` chooses it).

    The same checks for ``simulate`` and ``reference``, so both say the same about a bad key.
    """
    for s in settings:
        if s.instance not in instances:
            raise ValueError(f"{s.origin} {s.key}: unknown instance {s.instance!r} (one of {', '.join(instances)})")
        if s.key == "controller.fuzzy":
            raise ValueError("--set controller.fuzzy: choose the controller with --controller fsmc|smc")


@dataclasses.dataclass(frozen=True)
class RunParameters:
    """The library parameters of a run: what the FMUs start from, and what the reference runs."""

    plant: PlantParameters
    controller: ControllerParameters
    trajectory: TrajectoryParameters


def run_parameters(settings: Sequence[Setting], controller: str) -> RunParameters:
    """The parameters of a run of ``controller`` ("fsmc" or "smc") with ``settings`` applied to the
    defaults (which are the FMUs' start values); ValueError naming a bad setting (one the
    parameters' rules refuse, or a noise_std whose noise torque no float holds)."""
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
    check_settings(settings)
    plant = apply_settings(PlantParameters(), settings, "plant")
    if not math.isfinite(plant.noise_std * LARGEST_NORMAL):
        given = next((s.given for s in settings if s.key == "plant.noise_std"), "plant.noise_std")
        raise ValueError(f"{given}: the noise torque, up to {LARGEST_NORMAL:.2f} times noise_std, would be beyond "
                         f"the largest float; noise_std is at most {sys.float_info.max / LARGEST_NORMAL:.3g} N m")
    return RunParameters(plant,
                         apply_settings(ControllerParameters(fuzzy=(controller == "fsmc")), settings, "controller"),
                         apply_settings(TrajectoryParameters(), settings, "trajectory"))
