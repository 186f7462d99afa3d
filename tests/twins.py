"""The library modules' compiled twins in the tests (plant.native, controller.native,
controller.trajectory_native): compiled into a temporary folder (:func:`compiled_twin`), and the
adapter they stand in for, set up on its Python path, to compare them with (:func:`python_slave`).
Not a conftest: the test modules import it by name."""
from __future__ import annotations

from pathlib import Path

from external import skip_without_compiler
from fmus.packaging.native import compile_twin
from fmus.runtime.store import KIND_REAL
from plant.layout import parameter_values


def compiled_twin(module, tmp_path_factory, skip: str = "no C compiler here"):
    """``module.NativeLibrary`` of the C beside the twin's module (``native.c`` beside
    ``native.py``), compiled into a temporary folder; the test skipped with ``skip`` where it
    cannot be compiled here."""
    data = compile_twin(Path(module.__file__).with_suffix(".c"))
    if data is None:
        skip_without_compiler(skip)
    path = tmp_path_factory.mktemp(module.__name__.replace(".", "_")) / module.LIBRARY.name
    path.write_bytes(data)
    return module.NativeLibrary(path)


def python_slave(adapter, module, params):
    """An ``adapter`` named "python" with the parameter values of ``params`` in the order of
    ``module.PARAMETERS`` (an Integer or Boolean one as an int), set up: on its Python path where
    the test has patched ``module.find`` to find no library."""
    slave = adapter(instance_name="python")
    for name, value in zip(module.PARAMETERS.names(), parameter_values(params)):
        vr = slave.ref(name)
        slave.values[vr] = value if slave.values.kinds[vr] & KIND_REAL else int(value)
    slave.setup_model()
    return slave
