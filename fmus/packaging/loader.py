"""The loader module of an FMU built by :mod:`fmus.packaging`: this file, copied verbatim.

pythonfmu's export library puts the FMU's ``resources/`` first on ``sys.path``, imports the
module that ``resources/slavemodule.txt`` names, runs its source once more to find the
``Fmi2Slave`` subclass bound at its top level, and instantiates that class. The builder copies
this file into ``resources/`` under a name unique to the build (``_fmu_<model>_<digest>.py``, a
digest of the embedded files, so two builds never share a module name in one process), with
``loader.json`` beside it naming the slave's module, its class and the embedded top-level
packages.

The slave's module is imported from ``resources/`` *in isolation*: the modules of the embedded
packages' names that the host (or another FMU) has loaded are set aside during the import and
put back afterwards, so several FMUs built from different versions of ``fmus`` or ``plant`` run
their own copies in one process. Embedded code must therefore import what it needs at module
level: a lazy import inside a function would find whatever ``sys.modules`` holds when it runs.

The builder imports :func:`load_isolated` from here (as ``fmus.packaging.loader``) to import a staging
copy exactly as the FMU will; the code at the bottom runs only when this file is an FMU's loader.
"""
import ctypes
import importlib
import json
import os
import sys

#: The configuration file beside the loader in resources/.
CONFIG_NAME = "loader.json"
#: The prefix of the loader's module name in an FMU.
MODULE_PREFIX = "_fmu_"


def load_isolated(resources, module_name, class_name, owned, loaded=None):
    """Import ``module_name`` from the folder ``resources``, with every module whose top-level
    name is in ``owned`` taken from that folder only; return its attribute ``class_name`` (the
    module if None). The host's modules of those names are put back afterwards. ``loaded``, a
    list, receives the files of the owned modules the import loaded."""

    def mine(name):
        return name.partition(".")[0] in owned

    saved = {name: module for name, module in sys.modules.items() if mine(name)}
    for name in saved:
        del sys.modules[name]
    sys.path.insert(0, resources)
    importlib.invalidate_caches()
    try:
        module = importlib.import_module(module_name)
        return module if class_name is None else getattr(module, class_name)
    finally:
        sys.path.remove(resources)
        for name in [name for name in sys.modules if mine(name)]:
            if loaded is not None and getattr(sys.modules[name], "__file__", None):
                loaded.append(sys.modules[name].__file__)
            del sys.modules[name]
        sys.modules.update(saved)


if __name__.startswith(MODULE_PREFIX):
    # pythonfmu 0.7.0 (findClass) releases one reference to this module's globals each time it
    # instantiates the FMU, a reference it never took; every instantiation runs this source once
    # more, so this line gives that reference back. Without it, the third instance crashes.
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))
    _here = os.path.dirname(os.path.abspath(__file__))
    if "_SLAVE_CLASS" not in globals():  # the second run of this source reuses the first's class
        with open(os.path.join(_here, CONFIG_NAME), encoding="utf-8") as _file:
            _config = json.load(_file)
        _SLAVE_CLASS = load_isolated(_here, _config["module"], _config["class"], tuple(_config["owned"]))
    FMU_CLASS = _SLAVE_CLASS
    # pythonfmu puts resources/ first on sys.path at every instantiation, only to import this
    # module; each instance takes it off again (AdapterSlave.forget_resources_on_path).
