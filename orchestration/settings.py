"""``--set INSTANCE.VARIABLE=VALUE`` options: parsing, and applying them to the
library parameter objects for the monolithic reference.

The keys are the FMU variable names with the instance prefix (interfaces.md), so
the same keys mean the same thing in ``simulate`` (FMU start values) and in
``reference`` (library parameters).
"""
from __future__ import annotations

import dataclasses
import re

INSTANCES = ("plant", "controller", "trajectory")
_KEY = re.compile(r"^(?P<instance>[A-Za-z_]\w*)\.(?P<name>[A-Za-z_]\w*)(\[(?P<index>\d+)\])?$")


@dataclasses.dataclass(frozen=True)
class Setting:
    instance: str
    variable: str      # the FMU variable name, e.g. "m[1]"
    name: str          # the base name, e.g. "m"
    index: int | None  # 1-based index of a vector element
    text: str          # the value as given

    @property
    def key(self) -> str:
        return f"{self.instance}.{self.variable}"


def parse_setting(option: str) -> Setting:
    """Parse ``instance.variable=value`` (``variable`` may be ``name[i]``)."""
    key, sep, text = option.partition("=")
    key = key.strip()
    match = _KEY.match(key)
    if not sep or not match or not text.strip():
        raise ValueError(f"--set expects INSTANCE.VARIABLE=VALUE (e.g. plant.noise_std=0), got {option!r}")
    index = match["index"]
    return Setting(instance=match["instance"], variable=key.split(".", 1)[1], name=match["name"],
                   index=int(index) if index is not None else None, text=text.strip())


def parse_settings(options) -> list[Setting]:
    settings = [parse_setting(o) for o in options or ()]
    seen = {}
    for s in settings:
        if s.key in seen:
            raise ValueError(f"--set {s.key} given twice ({seen[s.key]!r} and {s.text!r})")
        seen[s.key] = s.text
    return settings


def parse_value(text: str, like):
    """Convert ``text`` to the type of the current value ``like``."""
    if isinstance(like, bool):
        low = text.lower()
        if low in ("1", "true", "yes", "on"):
            return True
        if low in ("0", "false", "no", "off"):
            return False
        raise ValueError(f"expected a Boolean (true/false), got {text!r}")
    if isinstance(like, int):
        try:
            return int(text)
        except ValueError:
            raise ValueError(f"expected an integer, got {text!r}") from None
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"expected a number, got {text!r}") from None


def apply_settings(params, settings: list[Setting], instance: str):
    """A copy of the frozen dataclass ``params`` with the settings of ``instance`` applied."""
    changes: dict = {}
    names = {f.name for f in dataclasses.fields(params)}
    for s in settings:
        if s.instance != instance:
            continue
        if s.name not in names:
            raise ValueError(f"--set {s.key}: {instance} has no parameter {s.name!r}")
        current = changes.get(s.name, getattr(params, s.name))
        try:
            if isinstance(current, tuple):
                if s.index is None or not 1 <= s.index <= len(current):
                    raise ValueError(f"is a vector: give an element {s.name}[1]..{s.name}[{len(current)}]")
                items = list(current)
                items[s.index - 1] = parse_value(s.text, items[s.index - 1])
                changes[s.name] = tuple(items)
            else:
                if s.index is not None:
                    raise ValueError("is a scalar: give it without an index")
                changes[s.name] = parse_value(s.text, current)
        except ValueError as exc:
            raise ValueError(f"--set {s.key}={s.text}: {exc}") from None
    if not changes:
        return params
    try:
        return dataclasses.replace(params, **changes)
    except ValueError as exc:
        raise ValueError(f"--set for {instance}: {exc}") from None


def check_settings(settings: list[Setting], instances=INSTANCES) -> None:
    """Reject settings of unknown instances and of ``controller.fuzzy`` (``--controller`` chooses it).

    The same checks for ``simulate`` and ``reference``, so both say the same about a bad key.
    """
    for s in settings:
        if s.instance not in instances:
            raise ValueError(f"--set {s.key}: unknown instance {s.instance!r} (one of {', '.join(instances)})")
        if s.key == "controller.fuzzy":
            raise ValueError("--set controller.fuzzy: choose the controller with --controller fsmc|smc")
