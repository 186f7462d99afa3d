"""Naming signals: a variable of an instance (:class:`VariableRef`) and a connection of two.

A variable is written ``"instance.variable"``. Variable names may themselves contain dots and
brackets (``"plant.theta[1]"``, ``"ctrl.pid.k"``): the instance name is what comes before the
*first* dot, which is why instance names may not contain dots.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Union

__all__ = ["VariableRef", "RefLike", "Connection"]


@dataclass(frozen=True, slots=True, order=True)
class VariableRef:
    """A variable of an instance, written ``"instance.variable"``.

    Parameters
    ----------
    instance : str
        Instance name in the system.
    name : str
        Variable name in the FMU's modelDescription.
    """

    instance: str
    name: str

    @classmethod
    def parse(cls, text: Union[str, "VariableRef"]) -> "VariableRef":
        """Return a VariableRef from ``"instance.variable"`` (a VariableRef is returned as is).

        Raises
        ------
        ValueError
            If ``text`` has no dot, or an empty instance or variable name.
        """
        if isinstance(text, VariableRef):
            return text
        if not isinstance(text, str):
            raise TypeError(f"a variable is named by 'instance.variable' or a VariableRef, not {text!r}")
        instance, dot, name = text.partition(".")
        if not dot or not instance or not name:
            raise ValueError(f"{text!r} is not of the form 'instance.variable'")
        return cls(instance, name)

    def __str__(self) -> str:
        return f"{self.instance}.{self.name}"


RefLike = Union[str, VariableRef]


@dataclass(frozen=True, slots=True)
class Connection:
    """A checked connection: ``source`` (an output) drives ``target`` (an input)."""

    source: VariableRef
    target: VariableRef

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}"
