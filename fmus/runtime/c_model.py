"""The C twin an adapter declares: the model its FMU's native entry point evaluates and steps.

Both runtimes step the same C (the contract is fmus/c/standalone/model.h): the pythonfmu FMU's
shim takes doStep and stale getters itself while the adapter offers the model
(:meth:`~fmus.runtime.slave.AdapterSlave.offer_native`), and the standalone FMU's FMI layer calls
it for everything. The declaration is the adapter's class attribute ``c_model``; it is checked
against the table when the class is made.
"""
from __future__ import annotations

from typing import NamedTuple

from .variables import BOOLEAN, OUTPUT, REAL

__all__ = ["CModel"]


class CModel(NamedTuple):
    """An adapter's model in C.

    Attributes
    ----------
    source : str
        The model's C file, as ``package/file.c`` under the package that holds it
        (``"plant/native.c"``); the files it brings in come with it
        (:func:`fmus.packaging.native.companion_units`).
    prefix : str
        Its functions are ``<prefix>_size``, ``_setup``, ``_evaluate``, ``_advance`` (with state)
        and ``_explain``.
    inputs : tuple of str
        The Real or Boolean inputs it reads, in its order (a Boolean as 0.0 or 1.0).
    outputs : tuple of str or None
        What its values are, in its order: Real or Boolean outputs, None for a value that is no
        output. Every output of the table is among them.
    has_state : bool
        The model has a state, which ``advance`` moves (False: its outputs are functions of time).
    """

    source: str
    prefix: str
    inputs: tuple[str, ...] = ()
    outputs: tuple[str | None, ...] = ()
    has_state: bool = True

    def check(self, table, who: str) -> None:
        """Raise TypeError, naming ``who``, if the declaration does not fit ``table``."""
        names = {v.name for v in table.variables}
        unknown = [name for name in (*self.inputs, *self.outputs) if name is not None and name not in names]
        if unknown:
            raise TypeError(f"{who}: c_model names {', '.join(unknown)}, which the table does not have")
        computed = {table.ref(name) for name in self.outputs if name is not None}
        missing = sorted(vr for vr, v in enumerate(table) if v.causality == OUTPUT and vr not in computed)
        if missing:
            raise TypeError(f"{who}: the C model does not compute {', '.join(table[vr].name for vr in missing)}")
        wrong = [name for name in self.inputs if table[table.ref(name)].type not in (REAL, BOOLEAN)]
        wrong += [table[vr].name for vr in sorted(computed)
                  if table[vr].causality != OUTPUT or table[vr].type not in (REAL, BOOLEAN)]
        if wrong:
            raise TypeError(f"{who}: {', '.join(wrong)}: the inputs must be Real or Boolean and the "
                            f"values Real or Boolean outputs")
        if not self.prefix.isidentifier() or not self.source.endswith(".c") or self.source.count("/") != 1:
            raise TypeError(f"{who}: c_model needs a C identifier as prefix and a source 'package/file.c', "
                            f"not {self.prefix!r} and {self.source!r}")
