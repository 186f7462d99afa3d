"""The C twin of a model that computes nothing (``native.c`` beside, compiled into the FMU that
embeds this module as ``libnative.so``): :func:`evaluate` is the address of its evaluate, or None
where the library is not there (an FMU built without a C compiler)."""
from __future__ import annotations

import ctypes
from pathlib import Path

LIBRARY = Path(__file__).with_name("libnative.so")


def evaluate() -> int | None:
    if not LIBRARY.is_file():
        return None
    return ctypes.cast(ctypes.CDLL(str(LIBRARY)).nothing_evaluate, ctypes.c_void_p).value
