"""The study file, ``STUDY.toml``: the factors, the Monte Carlo draws and the run options.

::

    controller = "both"     # fsmc, smc or both (default fsmc)
    stop = 6.0              # [s] (default 6)
    step = 0.001            # [s] (default 0.001)
    errors_from = 3.0       # [s] |e| and |u| of t >= 3 s only (default 0: the whole run)
    samples = 50            # Monte Carlo samples (default 0: none)
    seed = 2024             # of the draws (default 0)

    [set]                   # fixed start values, as --set
    "plant.noise_std" = 1.0

    [grid]                  # as --grid: a list, "START:STOP:COUNT" or {start, stop, count}
    "plant.load_mass_final" = [0.5, 1, 2, 3, 4]
    "plant.mu" = "0.2:0.6:5"

    [draw]                  # a distribution per factor (docs/studies.md)
    "controller.m_nom[1]" = {distribution = "normal", mean = 1.5, std = 0.1}

A key is quoted (``"plant.m[1]"``), or written as a dotted TOML key (``plant.mu = ...``).
Every error names the file, the table and the key.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, Callable

from ..settings import DEFAULT_CONTROLLER, parse_setting
from .design import MAX_RUNS, Grid, Study, controllers_of, grid_values
from .draws import DISTRIBUTIONS, Distribution

__all__ = ["TOP_LEVEL", "read_study"]

#: The keys and tables a study file may have.
TOP_LEVEL = ("controller", "stop", "step", "errors_from", "samples", "seed", "set", "grid", "draw")
_KINDS = {float: "a number", int: "an integer", str: "a string"}


def _flatten(table: dict, is_leaf: Callable[[Any], bool], prefix: str = "") -> dict[str, Any]:
    """``{"plant": {"mu": v}}`` (a dotted TOML key) as ``{"plant.mu": v}``."""
    flat: dict[str, Any] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and not is_leaf(value):
            flat.update(_flatten(value, is_leaf, f"{name}."))
        else:
            flat[name] = value
    return flat


def _real(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{what}: expected a finite number, got {value!r}")
    return float(value)


def _grid(key: str, value: Any, what: str, max_runs: int) -> Grid:
    if isinstance(value, list):
        for v in value:
            _real(v, what)
        return Grid(key, tuple(value))
    if isinstance(value, str):
        parts = value.split(":")
        if len(parts) == 3:
            try:
                start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
            except ValueError:
                raise ValueError(f"{what}: {value!r} is no START:STOP:COUNT") from None
            return Grid(key, grid_values(start, stop, count, what, max_runs))
    if isinstance(value, dict) and set(value) == {"start", "stop", "count"}:
        return Grid(key, grid_values(_real(value["start"], what), _real(value["stop"], what), value["count"], what,
                                     max_runs))
    raise ValueError(f"{what}: expected a list of numbers, \"START:STOP:COUNT\" or {{start, stop, count}}, "
                     f"got {value!r}")


def _distribution(key: str, value: Any, what: str) -> Distribution:
    if not isinstance(value, dict) or "distribution" not in value:
        raise ValueError(f"{what}: expected {{distribution = \"normal\", mean = ..., std = ...}} "
                         f"(or uniform: low, high; lognormal: median, sigma), got {value!r}")
    kind = value["distribution"]
    if kind not in DISTRIBUTIONS:
        raise ValueError(f"{what}: unknown distribution {kind!r} (one of {', '.join(DISTRIBUTIONS)})")
    names = DISTRIBUTIONS[kind]
    given = set(value) - {"distribution"}
    if given != set(names):
        raise ValueError(f"{what}: {kind} takes {' and '.join(names)}, got {', '.join(sorted(given)) or 'none'}")
    return Distribution(key, kind, *(_real(value[name], f"{what} {name}") for name in names))


def _setting_text(value: Any, what: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return value
    raise ValueError(f"{what}: expected a number, a Boolean or a string, got {value!r}")


def _option(data: dict, name: str, kind: type, default: Any) -> Any:
    value = data.get(name, default)
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or isinstance(value, bool):
        raise ValueError(f"{name} = {value!r} is not {_KINDS[kind]}")
    if kind is float and not (math.isfinite(value) and (value > 0 or value == 0 == default)):
        raise ValueError(f"{name} = {value!r} is not a {'non-negative' if default == 0 else 'positive'} finite number")
    return value


def _study(data: dict, overrides: dict, path: Path, max_runs: int) -> Study:
    unknown = [k for k in data if k not in TOP_LEVEL]
    if unknown:
        raise ValueError(f"unknown key {unknown[0]!r} (the keys and tables of a study file: {', '.join(TOP_LEVEL)})")
    for table in ("set", "grid", "draw"):
        if not isinstance(data.get(table, {}), dict):
            raise ValueError(f"{table} must be a table ([{table}])")
    range_keys = {"start", "stop", "count"}
    distribution_keys = {"distribution", *(name for names in DISTRIBUTIONS.values() for name in names)}
    grid = [_grid(k, v, f"[grid] {k}", max_runs)
            for k, v in _flatten(data.get("grid", {}), lambda v: bool(set(v) & range_keys)).items()]
    draws = [_distribution(k, v, f"[draw] {k}")
             for k, v in _flatten(data.get("draw", {}), lambda v: bool(set(v) & distribution_keys)).items()]
    settings = []
    for k, v in _flatten(data.get("set", {}), lambda v: False).items():
        text = _setting_text(v, f"[set] {k}")
        try:
            settings.append(parse_setting(f"{k}={text}", origin=f"study file {path}: [set]"))
        except ValueError:
            raise ValueError(f"[set] {k}: expected \"INSTANCE.VARIABLE\" = VALUE, e.g. "
                             f"\"plant.noise_std\" = 0") from None
    return Study(grid=(*grid, *overrides.get("grid", ())), draws=tuple(draws),
                 samples=_option(data, "samples", int, 0), seed=_option(data, "seed", int, 0),
                 controllers=overrides.get("controllers") or controllers_of(_option(data, "controller", str, DEFAULT_CONTROLLER)),
                 stop=overrides.get("stop") or _option(data, "stop", float, 6.0),
                 step=overrides.get("step") or _option(data, "step", float, 1e-3),
                 errors_from=_option(data, "errors_from", float, 0.0) if overrides.get("errors_from") is None
                 else overrides["errors_from"],
                 settings=(*settings, *overrides.get("settings", ())))


def read_study(path: str | Path, max_runs: int = MAX_RUNS, **overrides) -> Study:
    """The study of the file ``path``; ``overrides`` replace or extend it (the command line's):
    ``controllers``, ``stop``, ``step``, ``errors_from`` (replace when not None), ``grid`` and
    ``settings`` (added). A range of more than ``max_runs`` values is refused before its values
    are made (the study's size is :attr:`.Study.size`).
    ValueError naming the file, the table and the key for anything wrong."""
    path = Path(path)
    what = f"study file {path}"
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"{what}: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{what}: not valid TOML: {exc}") from None
    try:
        return _study(data, overrides, path, max_runs)
    except ValueError as exc:
        raise ValueError(f"{what}: {exc}") from None
