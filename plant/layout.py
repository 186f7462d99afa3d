"""The memory layouts of the compiled twins, one Python definition each, and the C headers made
from them.

A twin's C reads flat arrays of doubles: the parameters in the order of the FMU's parameter
variables, the constants it builds from them, its state, its inputs and its values. Each array
is a :class:`Layout` defined once in Python (most from the library's own definitions: a parameter
dataclass, ``PlantState``, ``PlantOutputs.NAMES``); the ctypes code takes its offsets from it and
the C from a generated header (``plant/native_layout.h`` ...), committed beside the C, with an
enum of the offsets, the tables the C needs (Table 1 of the fuzzy rules) and a checksum of it
all that the library reports, so that a library of another version is refused.

Usage::

    python scripts/layouts.py            # rewrite every generated header
    python scripts/layouts.py --check    # exit status 1 if one is out of date

The tests (tests/plant/test_layout.py) fail if a committed header is out of date.
"""
from __future__ import annotations

import dataclasses
import re
import zlib
from pathlib import Path
from typing import Callable, Iterable, NamedTuple, Sequence

__all__ = ["Layout", "parameter_layout", "parameter_values", "enum", "array", "checksum", "Header", "ROOT"]

#: The project's root: the generated headers' paths are relative to it.
ROOT = Path(__file__).resolve().parents[1]

_VECTOR = re.compile(r"^(\w+)\[(\d+)\]$")


class Layout:
    """Named fields of a flat array of doubles, in order.

    Parameters
    ----------
    fields : (name, count) pairs
        A field of count n > 1 is a vector, ``name[1]`` .. ``name[n]``.
    """

    def __init__(self, *fields: tuple[str, int]):
        self.fields = tuple((str(name), int(count)) for name, count in fields)
        self._offsets, offset = {}, 0
        for name, count in self.fields:
            if name in self._offsets or count < 1:
                raise ValueError(f"layout field {name!r}: repeated, or a count below 1 ({count})")
            self._offsets[name] = offset
            offset += count
        self.size = offset

    @classmethod
    def of_names(cls, names: Iterable[str]) -> "Layout":
        """The layout of flat variable names in order (``theta[1]`` .. ``theta[4]``, ``load_mass``)."""
        fields: list[list] = []
        for name in names:
            match = _VECTOR.match(name)
            base, index = (match.group(1), int(match.group(2))) if match else (name, 0)
            if index > 1 and fields and fields[-1][0] == base and fields[-1][1] == index - 1:
                fields[-1][1] = index
            elif index in (0, 1):
                fields.append([base, max(index, 1)])
            else:
                raise ValueError(f"{name}: a vector's elements must come in order from [1]")
        return cls(*map(tuple, fields))

    def offset(self, name: str) -> int:
        return self._offsets[name]

    def count(self, name: str) -> int:
        return dict(self.fields)[name]

    def names(self) -> tuple[str, ...]:
        """The flat names: ``m[1]`` .. ``m[4]`` for a vector, the name of a single value."""
        return tuple(name if count == 1 else f"{name}[{i}]" for name, count in self.fields
                     for i in range(1, count + 1))

    def __len__(self) -> int:
        return self.size

    def __eq__(self, other) -> bool:
        return isinstance(other, Layout) and self.fields == other.fields

    def __hash__(self) -> int:
        return hash(self.fields)

    def __repr__(self) -> str:
        return f"Layout{self.fields!r}"


def parameter_layout(cls) -> Layout:
    """The parameters of the dataclass ``cls`` as the FMU's parameter variables are: its fields
    in order, a tuple field as a vector of its default's length."""
    return Layout(*((f.name, len(f.default) if isinstance(f.default, tuple) else 1) for f in dataclasses.fields(cls)))


def parameter_values(params) -> list[float]:
    """The values of the dataclass instance ``params`` in the order of :func:`parameter_layout`,
    as the FMU's parameter variables hold them (a flag as 1.0 or 0.0, an integer as a float)."""
    out: list[float] = []
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        out.extend(map(float, value) if isinstance(value, tuple) else (float(value),))
    return out


# ----------------------------------------------------------------------------- C text

def _c_name(prefix: str, name: str) -> str:
    return f"{prefix}_{name.upper()}"


def enum(prefix: str, layout: Layout, what: str) -> str:
    """``layout`` as a C enum of offsets ``PREFIX_NAME`` and its size ``PREFIX_SIZE``."""
    names = [_c_name(prefix, name) for name, _ in layout.fields]
    if len(set(names)) != len(names) or _c_name(prefix, "size") in names:
        raise ValueError(f"{prefix}: two fields of {layout!r} have the same C name")
    lines = [f"    {c} = {layout.offset(name)},{'' if count == 1 else f'   /* [{count}] */'}"
             for c, (name, count) in zip(names, layout.fields)]
    return f"/* {what} */\nenum {{\n" + "\n".join(lines) + f"\n    {_c_name(prefix, 'size')} = {layout.size}\n}};\n"


def _literal(value) -> str:
    if isinstance(value, float):
        return value.hex() if value == value and abs(value) != float("inf") else repr(value)
    return str(value)


def array(ctype: str, name: str, values: Sequence, what: str) -> str:
    """A ``static const`` C array (floats as exact hexadecimal literals)."""
    body = ", ".join(_literal(v) for v in values)
    return f"/* {what} */\nstatic const {ctype} {name}[{len(values)}] = {{{body}}};\n"


def checksum(parts: Sequence[str]) -> int:
    """A checksum of a header's definitions (the library reports it, the ctypes code compares)."""
    return zlib.crc32("".join(parts).encode())


class Header(NamedTuple):
    """A generated C header: ``path`` relative to :data:`ROOT`, its ``doc`` (a sentence) and its
    ``parts`` (:func:`enum`, :func:`array` texts, made when it is rendered); with ``checksum_name``
    it ends with ``#define CHECKSUM_NAME`` the :func:`checksum` of the parts."""

    path: str
    doc: str
    parts: Callable[[], Sequence[str]]
    checksum_name: str | None = None

    def render(self) -> str:
        parts = list(self.parts())
        guard = re.sub(r"\W", "_", self.path).upper()
        text = [f"/* {self.path}: GENERATED by `python scripts/layouts.py` from the Python definitions: do not edit.\n"
                f" * {self.doc} */\n", f"#ifndef {guard}\n#define {guard}\n"]
        text += ["\n" + part for part in parts]
        if self.checksum_name:
            text.append(f"\n/* the checksum of the definitions above */\n#define {self.checksum_name} "
                        f"{checksum(parts)}u\n")
        text.append(f"\n#endif /* {guard} */\n")
        return "".join(text)

    def checksum(self) -> int:
        return checksum(list(self.parts()))

    def is_current(self) -> bool:
        path = ROOT / self.path
        return path.is_file() and path.read_text() == self.render()

    def write(self) -> None:
        (ROOT / self.path).write_text(self.render())
