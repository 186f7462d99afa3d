"""Build a self-contained, reproducible FMU from an :class:`~fmus.runtime.slave.AdapterSlave` subclass.

:func:`build_fmu` writes ``<modelIdentifier>.fmu`` (FMI 2.0; ``fmi=3``: an FMI 3.0 FMU)::

    modelDescription.xml                      from the slave class (units, structure, GUID)
    binaries/linux64/<id>.so                  the shim (fmus/c/shim/, fmi2_shim.c and the core) ...
    binaries/linux64/libpythonfmu-export.so   ... around pythonfmu's export library
    binaries/win64/<id>.dll                   pythonfmu's export library (no shim)
    resources/slavemodule.txt                 names the loader module (pythonfmu's convention)
    resources/_fmu_<id>_<digest>.py           the loader, fmus/packaging/loader.py verbatim
    resources/loader.json                     what the loader imports
    resources/requirements.txt                the runtime requirements, for ``pythonfmu deploy``
    resources/<package>/...                   exactly the modules the slave imports
    resources/<package>/.../libm.so           the native twin of an embedded m.py (its m.c compiled)
    resources/.../__pycache__/*.pyc           every embedded module compiled by the build's Python

An FMI 3.0 FMU (``fmi=3``) is the same but for the model description (FMI 3.0's, from the same
table: :mod:`fmus.runtime.model_description`), pythonfmu3's export library behind the FMI 3.0
shim (fmus/c/shim/fmi3_shim.c) in ``binaries/x86_64-linux/`` (no Windows binary: pythonfmu3's DLL
without the shim leaves doStep's flags uninitialised and loses the start time) and one more
module, the entry that ``slavemodule.txt`` names. pythonfmu3 finds the FMU's class by a class
statement whose base is named ``Fmi3Slave``: the entry gives that name to the adapter's FMI 3.0
form (``fmi3_class``, :mod:`fmus.runtime.versions`) and subclasses it.

Only what runs goes in: the builder imports the slave, in isolation, from a staging copy of the
candidate packages (those given, ``fmus`` and ``pythonfmu``) and embeds the modules that import
loaded from there, nothing else; it then imports the slave once more from the embedded set alone,
to prove that the set is complete. The trajectory FMU so carries the trajectory, the kinematics
it uses and the adapter runtime, not the plant's dynamics or the builder. Only Python modules are
embedded: data files that embedded code reads at run time are not.

Self-contained: the loader imports the embedded packages from the FMU's ``resources/`` in
isolation (see :mod:`fmus.packaging.loader`). In a host that runs no Python (a C++ FMI tool), the shim
starts the interpreter that ran the build, or the one ``FMUS_PYTHON`` names at load time (see
:mod:`fmus.packaging.shim`), so the FMU finds the packages of that environment; in a Python host
the host's interpreter is used. The shim has the token and the capabilities of the model
description compiled in.

Reproducible: the model description is produced by the embedded code itself, the GUID is a hash
of the description, no generation date is written, the shim names the build's interpreter one way
however it was started (:func:`~fmus.packaging.shim.canonical_python`), and the zip is written by
:func:`fmus.packaging.archive.write_zip`. The loader's name carries a digest of the embedded files.

Quick to load: the embedded modules come with their bytecode, compiled by the build's Python as
unchecked hash-based ``.pyc`` files (PEP 552), so an instantiation does not compile them again
(a Python of another version ignores them and compiles the sources). They are compiled in a
fresh interpreter with a fixed hash seed, so that two builds give the same bytes.
"""
from __future__ import annotations

import ast
import functools
import hashlib
import importlib.metadata
import importlib.util
import json
import logging
import os
import site
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from typing import Iterable, Literal
from xml.etree.ElementTree import indent, tostring

import pythonfmu
import pythonfmu3

from .archive import write_zip
from .loader import CONFIG_NAME, MODULE_PREFIX, load_isolated
from .native import native_libraries
from .shim import REAL_LIBRARY_NAME, Declared, compile_shim

__all__ = ["build_fmu", "load_slave_class", "fmu_file_name"]

logger = logging.getLogger(__name__)

_FMUS_PACKAGE = Path(__file__).resolve().parents[1]
_PYTHONFMU_PACKAGE = Path(pythonfmu.__file__).resolve().parent
_PYTHONFMU_BINARIES = _PYTHONFMU_PACKAGE / "resources" / "binaries"
_PYTHONFMU3_BINARIES = Path(pythonfmu3.__file__).resolve().parent / "resources" / "binaries"
#: The FMI version -> (Linux folder, Windows folder or None, pythonfmu's export libraries' folder).
#: No Windows binary in FMI 3.0: pythonfmu3's DLL needs the shim, which is built for Linux only.
_PLATFORMS = {2: ("linux64", "win64", _PYTHONFMU_BINARIES),
              3: ("x86_64-linux", None, _PYTHONFMU3_BINARIES)}
#: The prefix of an FMI 3.0 FMU's entry module (see the module docstring).
ENTRY_PREFIX = "_fmu3_"
_LOADER = Path(__file__).with_name("loader.py")


def _python_files(folder: Path, prefix: str) -> dict[str, bytes]:
    """The ``.py`` files of the package ``folder`` as {arcname: bytes} under ``prefix``."""
    files = {}
    for path in sorted(folder.rglob("*.py")):
        relative = path.relative_to(folder)
        if not any(part == "__pycache__" or part.startswith(".") for part in relative.parts):
            files[f"{prefix}/{relative.as_posix()}"] = path.read_bytes()
    return files


_COMPILE_ALL = """
import pathlib, py_compile, sys
for source in sorted(pathlib.Path(sys.argv[1]).rglob("*.py")):
    py_compile.compile(str(source), dfile=source.relative_to(sys.argv[1]).as_posix(), doraise=True,
                       invalidation_mode=py_compile.PycInvalidationMode.UNCHECKED_HASH)
"""


def _bytecode(files: dict[str, bytes]) -> dict[str, bytes]:
    """The ``__pycache__`` entries of the ``.py`` files among ``files`` ({arcname: bytes})."""
    sources = {name: data for name, data in files.items() if name.endswith(".py")}
    with tempfile.TemporaryDirectory(prefix="fmus_pyc_") as folder:
        for name, data in sources.items():
            Path(folder, name).parent.mkdir(parents=True, exist_ok=True)
            Path(folder, name).write_bytes(data)
        subprocess.run([sys.executable, "-I", "-c", _COMPILE_ALL, folder], check=True, timeout=300,
                       capture_output=True, env={**os.environ, "PYTHONHASHSEED": "0"})
        out = {}
        for name in sources:
            cached = Path(importlib.util.cache_from_source(str(Path(folder, name))))
            out[cached.relative_to(folder).as_posix()] = cached.read_bytes()
        return out


def _resolve_slave(slave, packages: dict[str, Path]) -> tuple[Path, str, str | None, bool]:
    """(module file, import name, class name or None, standalone?) of ``slave``."""
    if isinstance(slave, type):
        module = sys.modules.get(slave.__module__)
        if module is None or not getattr(module, "__file__", None):
            raise ValueError(f"cannot find the source file of {slave!r}")
        if "." in slave.__qualname__:
            raise ValueError(f"{slave.__qualname__}: the slave class must be defined at module level")
        path, class_name = Path(module.__file__).resolve(), slave.__name__
    else:
        path, class_name = Path(slave).resolve(), None
    if not path.is_file() or path.suffix != ".py":
        raise ValueError(f"{path}: the slave must be a Python source file (.py)")
    for folder in packages.values():
        if folder in path.parents:
            parts = path.relative_to(folder.parent).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            return path, ".".join(parts), class_name, False
    if path.stem in packages or path.stem == "pythonfmu" or not path.stem.isidentifier():
        raise ValueError(f"{path}: the module name {path.stem!r} clashes with an embedded package "
                         f"or is not an identifier")
    return path, path.stem, class_name, True


def _find_class(module, class_name: str | None):
    """The concrete adapter class of ``module``: ``class_name``, or the only one defined there."""
    if class_name is not None:
        return getattr(module, class_name)
    found = [obj for obj in vars(module).values()
             if isinstance(obj, type) and obj.__module__ == module.__name__
             and "variables" in obj.__dict__ and getattr(obj, "table", None) is not None]
    if len(found) != 1:
        raise ValueError(f"{module.__name__}: expected exactly one FMU class (an AdapterSlave "
                         f"subclass with a variable table), found {[c.__name__ for c in found]}")
    return found[0]


def _installed_locations() -> tuple[str, ...]:
    """Folders of the interpreter, the standard library and the installed packages."""
    folders = {sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix,
               *sysconfig.get_paths().values()}
    try:
        folders.update(site.getsitepackages())
        folders.add(site.getusersitepackages())
    except AttributeError:  # site without these (an embedded interpreter)
        pass
    return tuple(sorted(os.path.realpath(f) + os.sep for f in folders if f))


def load_slave_class(resources: str | Path, module_name: str, class_name: str | None,
                     owned: Iterable[str], loaded: list | None = None):
    """Import an FMU's slave class from a resources folder the way the FMU does (isolated).

    ``loaded``, a list, receives the files of the embedded modules the import loaded.

    Raises
    ------
    ValueError
        If the import pulled in a module that is neither in ``resources`` nor installed (most
        likely a project package missing from ``packages``: the FMU would fail elsewhere).
    """
    before = set(sys.modules)
    module = load_isolated(str(resources), module_name, None, tuple(sorted(owned)), loaded)
    allowed = (os.path.realpath(resources) + os.sep, *_installed_locations())
    for name in sorted(set(sys.modules) - before):
        path = getattr(sys.modules[name], "__file__", None)
        if path and not os.path.realpath(path).startswith(allowed):
            raise ValueError(f"{module_name} imports {name} from {path}, which is neither embedded "
                             f"nor installed: add its package to packages")
    return _find_class(module, class_name)


def _import_staged(resources: dict[str, bytes], module_name: str, class_name: str | None,
                   owned: tuple[str, ...], fmi: int = 2) -> tuple[type, bytes, set[str]]:
    """Stage ``resources`` and import the slave from there: (class, the FMI ``fmi``
    modelDescription.xml, the arcnames of the modules the import loaded)."""
    with tempfile.TemporaryDirectory(prefix="fmus_build_") as staging:
        for name, data in resources.items():
            target = Path(staging, name)
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
        staged = Path(staging, "resources")
        loaded: list[str] = []
        cls = load_slave_class(staged, module_name, class_name, owned, loaded)
        versioned = cls if fmi == 2 else cls.fmi3_class()
        root = versioned(instance_name="modelDescription", resources=str(staged)).to_xml()
        real_staging = os.path.realpath(staging)
        used = {Path(os.path.relpath(os.path.realpath(f), real_staging)).as_posix() for f in loaded}
    indent(root, space="  ")
    header = b'<?xml version="1.0" encoding="UTF-8"?>\n'
    description = header + tostring(root, encoding="utf-8", xml_declaration=False) + b"\n"
    return cls, description, used


@functools.lru_cache(maxsize=None)
def _distributions() -> dict[str, list[str]]:
    """Top-level module name -> the installed distributions that provide it (slow: once)."""
    return importlib.metadata.packages_distributions()


def _module_level_imports(tree: ast.Module):
    """The import statements a module runs when it is imported (not those inside functions)."""
    pending = list(tree.body)
    while pending:
        node = pending.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        elif isinstance(node, (ast.If, ast.Try, ast.With)):
            pending.extend(ast.iter_child_nodes(node))
        elif isinstance(node, ast.ExceptHandler):
            pending.extend(node.body)


def _requirements(resources: dict[str, bytes], owned: tuple[str, ...], extra: Iterable[str]) -> list[str]:
    """The distributions the embedded modules import, pinned to the build's versions, then ``extra``.

    Read from the module-level import statements of the embedded files (embedded code imports
    what it needs at module level, see :mod:`fmus.packaging.loader`): a top-level name that is
    neither embedded nor in the standard library is looked up among the installed distributions.
    """
    names = set()
    for arcname, data in resources.items():
        if arcname.endswith(".py"):
            for node in _module_level_imports(ast.parse(data, arcname)):
                if isinstance(node, ast.Import):
                    names.update(alias.name.partition(".")[0] for alias in node.names)
                elif node.level == 0 and node.module:
                    names.add(node.module.partition(".")[0])
    names -= {*owned, *sys.stdlib_module_names, "__future__"}
    distributions = _distributions() if names else {}
    pinned = sorted({f"{d}=={importlib.metadata.version(d)}" for name in names for d in distributions.get(name, ())})
    return [*pinned, *(line.strip() for line in extra if line.strip())]


def _binaries(model_identifier: str, status_shim: bool | Literal["auto"], description: bytes,
              fmi: int) -> dict[str, bytes]:
    """The binaries/ entries: the shim around pythonfmu's (FMI 3.0: pythonfmu3's) library where
    possible, with the token and the capabilities of ``description`` (the FMU's modelDescription.xml)
    compiled in. FMI 3.0 requires the shim: without it pythonfmu3 returns uninitialised doStep flags."""
    files = {}
    linux_folder, windows_folder, binaries = _PLATFORMS[fmi]
    linux = binaries / linux_folder / "libpythonfmu-export.so"
    windows = binaries / windows_folder / "pythonfmu-export.dll" if windows_folder else None
    shim = compile_shim(Declared.of(description)) if status_shim else None
    if shim is None and (status_shim is True or fmi == 3):
        raise RuntimeError(f"{'status_shim=True' if fmi == 2 else 'an FMI 3.0 build needs the shim'}, "
                           f"but the shim cannot be built here (it needs Linux and a C compiler: "
                           f"$CC, cc or gcc)")
    if linux.is_file():
        if shim is not None:
            files[f"binaries/{linux_folder}/{model_identifier}.so"] = shim
            files[f"binaries/{linux_folder}/{REAL_LIBRARY_NAME}"] = linux.read_bytes()
        else:
            if status_shim == "auto":
                logger.warning("%s: no C compiler for the status shim; the FMU's setters will "
                               "report errors only through the next doStep", model_identifier)
            files[f"binaries/{linux_folder}/{model_identifier}.so"] = linux.read_bytes()
    if windows is not None and windows.is_file():
        files[f"binaries/{windows_folder}/{model_identifier}.dll"] = windows.read_bytes()
    return files


def _entry_module(loader_name: str, model_identifier: str) -> bytes:
    """The source of an FMI 3.0 FMU's entry module (see the module docstring)."""
    return (f'"""The module pythonfmu3 imports: its class statement names the base pythonfmu3 looks for."""\n'
            f"from {loader_name} import FMU_CLASS\n\n"
            f"Fmi3Slave = FMU_CLASS.fmi3_class()\n\n\n"
            f"class {model_identifier}(Fmi3Slave):\n"
            f'    """The FMU\'s adapter as an FMI 3.0 co-simulation FMU."""\n').encode()


def fmu_file_name(model_identifier: str, fmi: int = 2) -> str:
    """The file name of the FMU of ``model_identifier``: ``<id>.fmu``, FMI 3.0 ``<id>-fmi3.fmu``."""
    return f"{model_identifier}.fmu" if fmi == 2 else f"{model_identifier}-fmi{fmi}.fmu"


def _candidate_packages(packages: Iterable[str | Path]) -> dict[str, Path]:
    """{top-level name: folder} of the packages an FMU may embed modules of."""
    folders: dict[str, Path] = {}
    for package in [*packages, _FMUS_PACKAGE]:
        folder = Path(package).resolve()
        if not (folder / "__init__.py").is_file():
            raise ValueError(f"{folder}: not a package folder (no __init__.py)")
        if folder.name in folders and folders[folder.name] != folder:
            raise ValueError(f"two packages named {folder.name!r}: {folders[folder.name]} and {folder}")
        if folder.name == "pythonfmu":
            raise ValueError("pythonfmu is embedded anyway; do not list it in packages")
        folders[folder.name] = folder
    return folders


def build_fmu(slave, out_dir: str | Path, *, packages: Iterable[str | Path] = (),
              requirements: Iterable[str] = (),
              status_shim: bool | Literal["auto"] = "auto", native: bool = True, fmi: int = 2) -> Path:
    """Build the FMU of ``slave`` into ``out_dir`` and return the path of the ``.fmu`` file.

    Parameters
    ----------
    slave
        The slave: an :class:`~fmus.runtime.slave.AdapterSlave` subclass, or the path of the
        Python file that defines exactly one. The module is either part of one of ``packages``
        (imported by its dotted name) or a standalone file (embedded as ``resources/<stem>.py``).
    out_dir
        Folder for the FMU, :func:`fmu_file_name` (created if missing; an existing file is replaced).
    packages
        Folders of the project packages the slave may import from (``plant/``, ``controller/``...);
        ``fmus/`` is always one. Of each, exactly the modules the slave imports are embedded.
    requirements
        Runtime requirements (pip specifiers such as ``"scipy>=1.11"``) beyond those found in the
        embedded modules' imports (each pinned to the installed version); all are written to
        ``resources/requirements.txt``.
    status_shim
        ``"auto"``: ship the status shim if it can be compiled here, else pythonfmu's library
        with a warning. True: require it. False: never (see :mod:`fmus.runtime.slave`).
    native
        Compile the native twins of the embedded modules (:mod:`fmus.packaging.native`) where a C
        compiler is found (default); False: the pure-Python FMU.
    fmi
        2 (default): an FMI 2.0 co-simulation FMU; 3: an FMI 3.0 one (needs the shim, so a C
        compiler).

    Returns
    -------
    pathlib.Path
        The written FMU.
    """
    if fmi not in _PLATFORMS:
        raise ValueError(f"fmi must be 2 or 3, got {fmi!r}")
    folders = _candidate_packages(packages)
    module_path, module_name, class_name, standalone = _resolve_slave(slave, folders)
    owned = tuple(sorted({*folders, "pythonfmu", *([module_name] if standalone else [])}))

    candidates: dict[str, bytes] = {}
    for name in sorted(folders):
        candidates.update(_python_files(folders[name], f"resources/{name}"))
    candidates.update(_python_files(_PYTHONFMU_PACKAGE, "resources/pythonfmu"))
    if standalone:
        candidates[f"resources/{module_name}.py"] = module_path.read_bytes()
    _, _, used = _import_staged(candidates, module_name, class_name, owned)
    resources = {name: data for name, data in candidates.items() if name in used}
    cls, description, _ = _import_staged(resources, module_name, class_name, owned, fmi)
    sources = {name: folders[name.split("/")[1]].joinpath(*name.split("/")[2:])
               for name in resources if name.split("/")[1] in folders}
    resources.update(native_libraries(sources, native))

    resources["resources/requirements.txt"] = "".join(
        f"{r}\n" for r in _requirements(resources, owned, requirements)).encode()
    config = {"module": module_name, "class": cls.__name__, "owned": list(owned), **({"fmi": fmi} if fmi != 2 else {})}
    resources[f"resources/{CONFIG_NAME}"] = json.dumps(config, indent=2).encode() + b"\n"
    loader = _LOADER.read_bytes()
    digest = hashlib.sha256(loader)
    for name in sorted(resources):
        digest.update(name.encode() + b"\0" + hashlib.sha256(resources[name]).digest())
    loader_name = f"{MODULE_PREFIX}{cls.model_identifier}_{digest.hexdigest()[:16]}"
    resources[f"resources/{loader_name}.py"] = loader
    entry_name = loader_name
    if fmi == 3:
        entry_name = ENTRY_PREFIX + loader_name[len(MODULE_PREFIX):]
        resources[f"resources/{entry_name}.py"] = _entry_module(loader_name, cls.model_identifier)
    resources["resources/slavemodule.txt"] = entry_name.encode()
    resources.update(_bytecode(resources))

    files = {"modelDescription.xml": description, **resources, **_binaries(cls.model_identifier, status_shim, description, fmi)}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return write_zip(out / fmu_file_name(cls.model_identifier, fmi), files,
                     executable=lambda name: name.startswith("binaries/"))
