"""A library module's compiled twin (``plant.native``, ``controller.native``,
``controller.trajectory_native``): the file beside the module, loaded once per process
(:func:`load_once`); its model's functions on the contract of fmus/c/standalone/model.h, bound by
the model's prefix (:class:`ModelLibrary`); and one C model, its struct set up from the
parameters (:class:`CompiledModel`). Each twin's module adds only what its model has beyond the
contract (the plant's RK4 pieces and noise rows, the controller's law, the trajectory's
reference)."""
from __future__ import annotations

import ctypes
import os
from pathlib import Path
from typing import Callable, Sequence, TypeVar

from .layout import Header, Layout, parameter_values

__all__ = ["DOUBLE", "load_once", "ModelLibrary", "CompiledModel"]

T = TypeVar("T")

#: The bytes of a C double: the models' structs and in/out arrays are made of them.
DOUBLE = ctypes.sizeof(ctypes.c_double)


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


class ModelLibrary:
    """The compiled library at ``path`` of a model on the contract of fmus/c/standalone/model.h
    (``OSError`` if it cannot be loaded, ``ValueError`` if it is of another version: its layouts
    are not the module's).

    A subclass declares its model: ``prefix`` (the C functions are ``<prefix>_size`` ...),
    ``header`` (the generated layout header, whose checksum ``<prefix>_layout`` reports), and the
    layouts of its ``parameters``, ``inputs``, ``consts`` and ``state`` (``inputs`` and ``state``
    None for a model without them: it has no ``<prefix>_advance`` either).

    Attributes
    ----------
    size : int
        The bytes of the model's struct.
    setup, evaluate, advance, explain
        The contract's functions (``advance`` only with a state).
    consts_of, state_of
        ``<prefix>_consts`` and ``<prefix>_state``: the address of the constants and of the state
        in a struct.
    evaluate_address, advance_address : int
        The addresses of evaluate and advance, for a caller in C (the pythonfmu shim, see
        ``AdapterSlave.offer_native``).
    """

    prefix: str
    header: Header
    parameters: Layout
    inputs: Layout | None = None
    consts: Layout
    state: Layout | None = None

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self._library = ctypes.CDLL(str(self.path))
        if self.function("layout", ctypes.c_uint)() != self.header.checksum():
            raise ValueError(f"{self.path}: its layouts are not those of {type(self).__module__} (a library of "
                             f"another version)")
        self.size = self.function("size", ctypes.c_size_t)()
        self.setup = self.function("setup", argtypes=(ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int))
        self.consts_of = self.function("consts", ctypes.c_void_p, (ctypes.c_void_p,))
        self.evaluate = self.function("evaluate", argtypes=(ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p,
                                                            ctypes.c_void_p))
        self.explain = self.function("explain", None, (ctypes.c_void_p, ctypes.c_int, ctypes.c_double,
                                                       ctypes.c_double, ctypes.c_void_p, ctypes.POINTER(ctypes.c_int),
                                                       ctypes.c_char_p, ctypes.c_size_t))
        self.evaluate_address = self.address("evaluate")
        if self.state is not None:
            self.state_of = self.function("state", ctypes.c_void_p, (ctypes.c_void_p,))
            self.advance = self.function("advance", argtypes=(ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                                              ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p))
            self.advance_address = self.address("advance")

    def function(self, name: str, restype=ctypes.c_int, argtypes: Sequence | None = None):
        """The library's ``<prefix>_<name>`` with its result and argument types (argtypes None:
        ctypes arrays are passed as pointers, unchecked: the fast call)."""
        function = getattr(self._library, f"{self.prefix}_{name}")
        function.restype, function.argtypes = restype, argtypes
        return function

    def address(self, name: str) -> int:
        """The address of the library's ``<prefix>_<name>``, for a caller in C."""
        return ctypes.cast(getattr(self._library, f"{self.prefix}_{name}"), ctypes.c_void_p).value


class CompiledModel:
    """One C model (the struct of the library's C), set up by ``<prefix>_setup`` from ``params``
    (an instance of the parameter dataclass whose fields the library's ``parameters`` lay out).

    Attributes
    ----------
    consts : ctypes array
        The constants the set-up built, in the struct.
    state : ctypes array
        A model with state: its state in the struct, which evaluate and advance read and write.
    address : int
        The struct's address, for a caller in C.
    """

    def __init__(self, library: ModelLibrary, params):
        self.library = library
        self.memory = (ctypes.c_double * -(-library.size // DOUBLE))()
        self.address = ctypes.addressof(self.memory)
        self.setup(params, keep_state=False)
        self.consts = self._view(library.consts_of, library.consts.size)
        if library.state is not None:
            self.state = self._view(library.state_of, library.state.size)

    def setup(self, params, keep_state: bool) -> None:
        """``<prefix>_setup`` of ``params``; with ``keep_state`` the state stays (a tunable
        parameter changed between steps). RuntimeError if the C refuses what Python took."""
        library = self.library
        values = (ctypes.c_double * library.parameters.size)(*parameter_values(params))
        code = library.setup(self.address, values, int(keep_state))
        if code:
            raise RuntimeError(f"{library.path}: {library.prefix}_setup refused parameters Python took "
                               f"({self.explain(code, 0.0)[1]})")

    def _view(self, address_of, n: int):
        """The n doubles at ``address_of(struct)`` as an array that keeps the struct alive."""
        return (ctypes.c_double * n).from_buffer(self.memory, address_of(self.address) - self.address)

    def explain(self, code: int, t: float, h: float = 0.0, inputs: Sequence[float] = ()) -> tuple[int, str]:
        """(FMI status, "ExceptionType: message") of a failure ``code`` of setup, evaluate or advance
        at t (h 0 after setup and evaluate), with the model's inputs (zeros where not given)."""
        n = self.library.inputs.size if self.library.inputs is not None else 0
        status, text = ctypes.c_int(), ctypes.create_string_buffer(2048)
        self.library.explain(self.address, code, t, h, (ctypes.c_double * n)(*inputs) if n else None,
                             ctypes.byref(status), text, len(text))
        return status.value, text.value.decode()
