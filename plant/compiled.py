"""Loading a library module's compiled twin (``plant.native``, ``controller.native``,
``controller.trajectory_native``): the file beside the module, loaded once per process."""
from __future__ import annotations

from pathlib import Path
from typing import Callable, TypeVar

__all__ = ["load_once"]

T = TypeVar("T")


def load_once(library: Path, load: Callable[[Path], T], found: list) -> T | None:
    """``load(library)`` on the first call, kept in ``found`` (the caller's module-level list) for
    the next ones; None if the file is not there or does not load (then the caller's module runs
    its Python path)."""
    if not found:
        loaded = None
        if library.is_file():
            try:
                loaded = load(library)
            except (OSError, AttributeError):
                loaded = None
        found.append(loaded)
    return found[0]
