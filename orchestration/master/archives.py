"""Archives from elsewhere, FMUs and .ssp files, read and extracted within limits.

An FMU or an .ssp is a zip archive that another vendor or user wrote, so nothing in it is
trusted:

* Its total extracted size and its number of entries are bounded (:func:`limits`: by default
  :data:`DEFAULT_MAX_BYTES` and :data:`DEFAULT_MAX_ENTRIES`, raised with the environment
  variables :data:`MAX_BYTES_ENV` and :data:`MAX_ENTRIES_ENV`). The sizes the archive declares
  are checked before anything is written, and the bytes are counted again while they are
  written, since a header may lie: an archive over a limit is refused in one line before it
  fills the disk, and what was written of it is removed.
* A corrupt archive (not a zip, a bad CRC-32, a broken deflate stream, a truncated file) is one
  line naming the file (:class:`~.errors.ArchiveError`), never a traceback.
* Its XML (modelDescription.xml, SystemStructure.ssd, .ssv files) is parsed with entities
  refused (:func:`parse_xml`): no entity is expanded, none is fetched, whatever lxml's version.
* A modelIdentifier, which names the library the master loads, is a plain file name
  (:func:`check_model_identifier`): one with a path separator or ``..`` is refused.

Every extraction folder names the process that made it (:func:`owned_folder`), and the first
extraction of a process removes those of processes that are gone, whatever killed them
(:func:`remove_orphaned_folders`).
"""
from __future__ import annotations

import io
import logging
import os
import shutil
import tempfile
import zipfile
import zlib
from pathlib import Path
from typing import NamedTuple

from lxml import etree

from .errors import ArchiveError

__all__ = ["MAX_BYTES_ENV", "MAX_ENTRIES_ENV", "DEFAULT_MAX_BYTES", "DEFAULT_MAX_ENTRIES", "Limits", "limits",
           "extract", "read_member", "read_xml_file", "parse_xml", "model_description_xml",
           "check_model_identifier", "owned_folder", "remove_orphaned_folders", "OWNER_FILE"]

logger = logging.getLogger(__name__)

#: The environment variables that raise (or lower) the limits: a number of bytes, of entries.
MAX_BYTES_ENV = "ORCHESTRATION_ARCHIVE_MAX_BYTES"
MAX_ENTRIES_ENV = "ORCHESTRATION_ARCHIVE_MAX_ENTRIES"
#: The default limits: 512 MiB extracted from one archive, 10,000 entries.
DEFAULT_MAX_BYTES = 512 * 2 ** 20
DEFAULT_MAX_ENTRIES = 10_000

#: What zipfile and zlib raise for a corrupt archive (a bad CRC-32 is a BadZipFile).
_CORRUPT = (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError)
_CHUNK = 1 << 20


class Limits(NamedTuple):
    """The most bytes extracted from one archive, and the most entries it may hold."""

    bytes: int
    entries: int


def limits() -> Limits:
    """The limits in force: the environment's (:data:`MAX_BYTES_ENV`, :data:`MAX_ENTRIES_ENV`) or the defaults."""
    return Limits(_limit(MAX_BYTES_ENV, DEFAULT_MAX_BYTES), _limit(MAX_ENTRIES_ENV, DEFAULT_MAX_ENTRIES))


def _limit(name: str, default: int) -> int:
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (value >= 1 and value == int(value)):
        raise ArchiveError(f"{name}={text!r} is not a positive whole number")
    return int(value)


def _open(path: Path, limit: Limits) -> zipfile.ZipFile:
    """The archive, its entry count and declared sizes checked against ``limit``."""
    try:
        archive = zipfile.ZipFile(path)
    except OSError as exc:
        raise ArchiveError(f"cannot open {path}: {exc.strerror or exc}") from None
    except _CORRUPT as exc:
        raise ArchiveError(f"cannot open {path}: {exc}") from None
    entries = archive.infolist()
    declared = sum(info.file_size for info in entries)
    if len(entries) > limit.entries:
        archive.close()
        raise ArchiveError(f"{path} holds {len(entries)} entries, more than the limit of {limit.entries} "
                           f"(raise it with {MAX_ENTRIES_ENV})")
    if declared > limit.bytes:
        archive.close()
        raise ArchiveError(f"{path} would extract to {declared} bytes, more than the limit of {limit.bytes} "
                           f"(raise it with {MAX_BYTES_ENV})")
    return archive


def _over(path: Path, limit: Limits) -> ArchiveError:
    return ArchiveError(f"{path} extracts to more than the limit of {limit.bytes} bytes, more than its "
                        f"entries declare (raise the limit with {MAX_BYTES_ENV})")


def _copy(archive: zipfile.ZipFile, info: zipfile.ZipInfo, out, budget: int, path: Path, limit: Limits) -> int:
    """Write the entry ``info`` to ``out``, at most ``budget`` bytes; the bytes written."""
    written = 0
    try:
        with archive.open(info) as entry:
            while chunk := entry.read(_CHUNK):
                written += len(chunk)
                if written > budget:
                    raise _over(path, limit)
                out.write(chunk)
    except _CORRUPT as exc:
        raise ArchiveError(f"cannot open {path}: the archive is corrupt ({info.filename}: {exc})") from None
    return written


def extract(path: str | os.PathLike, folder: str | os.PathLike | None = None) -> str:
    """Extract the archive ``path`` into ``folder`` (default: a new temporary folder of
    :func:`owned_folder`), within
    :func:`limits`; the folder. ArchiveError (the folder removed if made here, else emptied of
    what was written) if the archive is over a limit or corrupt."""
    path = Path(path)
    limit = limits()
    made = folder is None
    target = Path(owned_folder("fmu_") if made else folder)
    try:
        with _open(path, limit) as archive:
            budget = limit.bytes
            for info in archive.infolist():
                destination = _destination(target, info.filename, path)
                if info.is_dir():
                    destination.mkdir(parents=True, exist_ok=True)
                    continue
                destination.parent.mkdir(parents=True, exist_ok=True)
                with open(destination, "wb") as out:
                    budget -= _copy(archive, info, out, budget, path, limit)
    except BaseException:
        if made:
            shutil.rmtree(target, ignore_errors=True)
        else:
            _empty(target)
        raise
    return str(target)


#: The file in an extraction folder that names the process that owns it (its pid).
OWNER_FILE = ".owner-pid"
#: The prefixes of the extraction folders' names: an FMU's, an SSP archive's.
_PREFIXES = ("fmu_", "ssp_")
_orphans_removed = False


def owned_folder(prefix: str) -> str:
    """A new temporary folder for an extraction (``prefix``: ``fmu_`` or ``ssp_``), marked with
    this process's pid (:data:`OWNER_FILE`), so that once this process is gone, whatever killed
    it, the next process that extracts removes it; the first call in a process removes those of
    dead processes."""
    global _orphans_removed
    if not _orphans_removed:
        _orphans_removed = True
        remove_orphaned_folders()
    folder = tempfile.mkdtemp(prefix=prefix)
    Path(folder, OWNER_FILE).write_text(str(os.getpid()))
    return folder


def remove_orphaned_folders(directory: str | None = None) -> list[str]:
    """Remove the extraction folders in ``directory`` (default: the temporary directory) whose
    owner process is gone; returns them."""
    removed = []
    with os.scandir(directory or tempfile.gettempdir()) as entries:
        for entry in entries:
            if not entry.name.startswith(_PREFIXES):
                continue
            try:
                pid = int(Path(entry.path, OWNER_FILE).read_text())
            except (OSError, ValueError):
                continue   # not an extraction (or not readable, or being made)
            if pid != os.getpid() and not _alive(pid):
                shutil.rmtree(entry.path, ignore_errors=True)
                removed.append(entry.path)
    if removed:
        logger.info("removed %d extraction folder(s) of processes that are gone", len(removed))
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:   # another user's
        return True
    return True


def _destination(target: Path, name: str, path: Path) -> Path:
    """Where the entry ``name`` goes: inside ``target`` (zipfile's own sanitizing: no drive, no
    absolute path, no ``..``), else ArchiveError."""
    parts = [p for p in name.replace("\\", "/").split("/") if p not in ("", ".", "..")]
    destination = target.joinpath(*parts)
    if not parts or not destination.resolve().is_relative_to(target.resolve()):
        raise ArchiveError(f"{path}: the entry {name!r} would be extracted outside its folder")
    return destination


def _empty(folder: Path) -> None:
    for child in folder.iterdir() if folder.is_dir() else ():
        if child.is_dir() and not child.is_symlink():
            shutil.rmtree(child, ignore_errors=True)
        else:
            child.unlink(missing_ok=True)


def read_member(path: str | os.PathLike, name: str) -> bytes | None:
    """The bytes of the entry ``name`` of the archive ``path`` (None if there is none), within
    :func:`limits`; ArchiveError if the archive is over a limit or corrupt."""
    path = Path(path)
    limit = limits()
    with _open(path, limit) as archive:
        try:
            info = archive.getinfo(name)
        except KeyError:
            return None
        out = io.BytesIO()
        _copy(archive, info, out, limit.bytes, path, limit)
    return out.getvalue()


def read_xml_file(path: str | os.PathLike) -> etree._Element:
    """The root of the XML file ``path`` (within the size limit; entities refused)."""
    path = Path(path)
    limit = limits().bytes
    try:
        with open(path, "rb") as file:
            data = file.read(limit + 1)
    except OSError as exc:
        raise ArchiveError(f"cannot read {path}: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise ArchiveError(f"{path} is larger than the limit of {limit} bytes (raise it with {MAX_BYTES_ENV})")
    return parse_xml(data, str(path))


#: The parser of every XML file from an archive: no entity expanded, no DTD loaded, no network.
def _parser() -> etree.XMLParser:
    return etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, dtd_validation=False,
                           huge_tree=False, remove_comments=True, remove_pis=True)


def parse_xml(data: bytes, where: str) -> etree._Element:
    """The root element of the XML document ``data`` (from ``where``, named in errors).

    A document that declares an entity is refused (an FMU's or an SSP file's XML needs none), so
    none is expanded, internal or external, on any lxml version.
    """
    try:
        tree = etree.ElementTree(etree.fromstring(data, _parser()))
    except etree.XMLSyntaxError as exc:
        raise ArchiveError(f"{where}: not well-formed XML: {exc}") from None
    dtd = tree.docinfo.internalDTD
    if dtd is not None and any(True for _ in dtd.iterentities()):
        raise ArchiveError(f"{where}: the XML declares entities (<!ENTITY ...>), which are refused")
    return tree.getroot()


def model_description_xml(fmu: str | os.PathLike) -> etree._Element:
    """The root of the modelDescription.xml of the FMU ``fmu`` (an archive or an extracted
    folder), read within the limits and with entities refused (ArchiveError)."""
    path = Path(fmu)
    if path.is_dir():
        return read_xml_file(path / "modelDescription.xml")
    data = read_member(path, "modelDescription.xml")
    if data is None:
        raise ArchiveError(f"{path} is not an FMU: it has no modelDescription.xml")
    return parse_xml(data, f"{path}: modelDescription.xml")


def check_model_identifier(identifier: str, where: str) -> None:
    """Refuse a modelIdentifier that is not a plain file name (it names the library loaded)."""
    if (not identifier or "/" in identifier or "\\" in identifier or ".." in identifier
            or identifier != os.path.basename(identifier) or "\0" in identifier):
        raise ArchiveError(f"{where}: the modelIdentifier {identifier!r} is not a plain file name "
                           "(a path separator or '..' would load a library from outside the FMU)")
