"""This process's scratch folder: where FMUs and SSP archives are unpacked.

One folder per process, ``amb-cosim-<pid>-<random>`` in the temporary directory, removed when
the process exits. A process killed outright (SIGKILL, an FMU calling ``_exit``) cannot remove
it; the next process that needs one removes the folders of processes that no longer exist
(only the user's own).
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

PREFIX = "amb-cosim-"

_folder: tuple[int, Path] | None = None  # (pid, folder): a forked child makes its own


def scratch() -> Path:
    """This process's scratch folder, made (and the leftovers of dead processes removed) on first use."""
    global _folder
    if _folder is None or _folder[0] != os.getpid():
        reap()
        d = Path(tempfile.mkdtemp(prefix=f"{PREFIX}{os.getpid()}-"))
        atexit.register(shutil.rmtree, d, True)
        _folder = (os.getpid(), d)
    return _folder[1]


def reap() -> list[Path]:
    """Remove the scratch folders of this user's processes that no longer exist; returns them."""
    removed = []
    for d in Path(tempfile.gettempdir()).glob(f"{PREFIX}*-*"):
        pid = d.name[len(PREFIX) :].split("-", 1)[0]
        try:
            mine = d.is_dir() and not d.is_symlink() and d.stat().st_uid == os.getuid()
        except OSError:  # removed meanwhile
            continue
        if pid.isdigit() and mine and not _alive(int(pid)):
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d)
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True
