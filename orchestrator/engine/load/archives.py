"""Checks on zip archives (FMUs, SSP) from other people before anything is extracted.

Refused: members with an absolute path, a drive letter or ``..`` (they would land outside the
extraction folder), symbolic links, more than ``MAX_ENTRIES`` members, and more than
``MAX_BYTES`` uncompressed in all (a zip bomb). The message names the archive and the member.
"""

from __future__ import annotations

import stat
import zipfile
from pathlib import Path, PurePosixPath

from ..errors import UserError

MAX_ENTRIES = 100_000
MAX_BYTES = 4 * 1024**3  # 4 GiB uncompressed


def check_archive(path: Path, what: str) -> None:
    """Raise :class:`UserError` if the zip ``path`` (an FMU or SSP, named ``what``) is unsafe."""
    try:
        with zipfile.ZipFile(path) as z:
            infos = z.infolist()
    except (zipfile.BadZipFile, OSError) as e:
        raise UserError(f"{what}: {path} is not a zip archive ({e})") from None
    if len(infos) > MAX_ENTRIES:
        raise UserError(f"{what}: {path} has {len(infos)} members (at most {MAX_ENTRIES} accepted)")
    total = 0
    for i in infos:
        name = i.filename.replace("\\", "/")
        parts = PurePosixPath(name).parts
        if name.startswith("/") or (parts and ":" in parts[0]) or ".." in parts:
            raise UserError(f"{what}: {path} has a member outside its folder: {i.filename!r}")
        if stat.S_ISLNK(i.external_attr >> 16):
            raise UserError(f"{what}: {path} has a symbolic link member: {i.filename!r}")
        total += i.file_size
        if total > MAX_BYTES:
            raise UserError(f"{what}: {path} unpacks to more than {MAX_BYTES / 1024**3:g} GiB")
