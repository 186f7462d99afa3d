"""The one reproducible zip writer of the build: the bytes depend on the files alone.

Sorted entries, a fixed date, fixed Unix permissions, and an atomic replace of the target (a
``.NAME.PID.RANDOM.partial`` file of this process and call, renamed at the end), so two builds of
the same sources are byte-identical, two builds at once do not race, and a failed build never
leaves a half-written archive under the target's name.
"""
from __future__ import annotations

import contextlib
import os
import secrets
import zipfile
from pathlib import Path
from typing import Callable, Mapping

__all__ = ["write_zip"]

_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def write_zip(target: str | os.PathLike, files: Mapping[str, bytes],
              executable: Callable[[str], bool] = lambda name: False,
              compressed: Callable[[str], bool] = lambda name: True) -> Path:
    """Write ``files`` ({archive name: bytes}) to ``target``.

    ``executable(name)`` says which entries get mode 755 (else 644), ``compressed(name)`` which
    are deflated (else stored).
    """
    target = Path(target)
    # a name of this process and call: two builds into one folder (dualarm simulate --out SAME) do not race
    partial = target.with_name(f".{target.name}.{os.getpid()}.{secrets.token_hex(4)}.partial")
    try:
        with zipfile.ZipFile(partial, "x") as archive:
            for name in sorted(files):
                info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
                info.compress_type = zipfile.ZIP_DEFLATED if compressed(name) else zipfile.ZIP_STORED
                info.create_system = 3  # Unix, so that the modes below are read
                info.external_attr = (0o100000 | (0o755 if executable(name) else 0o644)) << 16
                archive.writestr(info, files[name], compresslevel=9 if compressed(name) else None)
        os.replace(partial, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(partial)
        raise
    return target
