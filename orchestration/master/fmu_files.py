"""What the master reads of an FMU file once per process: its SHA-256 and its modelDescription.

A study's worker describes the same three FMUs for every run: hashing the files and parsing their
modelDescription.xml each time was most of a run's set-up. :func:`file_digest` hashes a file once
for as long as it is the same file (its device, inode, size and modification time), and
:func:`model_description` parses the modelDescription of an FMU once per content (its digest), so
a copy of the same bytes under another name shares it. The parsed modelDescription is shared:
read it, never change it.
"""
from __future__ import annotations

import hashlib
import os
import threading
from pathlib import Path

from fmpy import read_model_description
from fmpy.model_description import ModelDescription

from .archives import model_description_xml
from .fmi import FMI3, read_unsigned_bounds, version_of

__all__ = ["file_digest", "model_description"]

_lock = threading.Lock()
_digests: dict[tuple, str] = {}
_descriptions: dict[tuple[str, bool], ModelDescription] = {}


def file_digest(path: str | os.PathLike) -> str:
    """The SHA-256 (hex) of the file at ``path``, computed once while the file stays the same."""
    status = os.stat(path)
    identity = (os.fspath(path), status.st_dev, status.st_ino, status.st_size, status.st_mtime_ns)
    with _lock:
        digest = _digests.get(identity)
    if digest is None:
        with open(path, "rb") as file:
            digest = hashlib.file_digest(file, "sha256").hexdigest()
        with _lock:
            _digests[identity] = digest
    return digest


def model_description(path: str | os.PathLike, validate: bool = True) -> ModelDescription:
    """The modelDescription of the FMU at ``path`` (a .fmu file: parsed once per content; an
    extracted folder: parsed each time), with the bounds of FMI 3.0 unsigned integers that fmpy
    leaves out (:func:`~.fmi.read_unsigned_bounds`). fmpy's exceptions pass through."""
    path = Path(path)
    key = None if path.is_dir() else (file_digest(path), validate)
    with _lock:
        found = _descriptions.get(key) if key is not None else None
    if found is not None:
        return found
    model_description_xml(path)   # the archive within its limits, the XML without entities (ArchiveError)
    md = read_model_description(str(path), validate=validate)
    if version_of(md) is FMI3:
        read_unsigned_bounds(md, path)
    if key is not None:
        with _lock:
            md = _descriptions.setdefault(key, md)
    return md
