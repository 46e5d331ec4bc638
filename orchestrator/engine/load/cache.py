"""Cache folders that cannot be poisoned, and cached files verified before use.

What the tool caches runs as code (FMUs, the compiled stepping loop), so a cache folder must be
the user's own: :func:`private_folder` creates it with mode 0700 and refuses, with one line, a
folder that another user owns or that others may write into. Each cached file has its SHA-256
beside it (``<file>.sha256``, written by :func:`install`); :func:`cached` uses a file only while
it still has it, so a damaged or replaced file is rebuilt instead of used.

Processes that need the same missing file at once (two runs started together, a sweep's workers,
parallel test workers) build it once: :func:`cached` builds while holding an exclusive lock on
``<file>.lock`` (POSIX ``flock``; where there is none, each may build, and the last install wins,
which is correct but repeats the work), and looks again once it holds the lock.
"""

from __future__ import annotations

import hashlib
import os
import stat
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

try:
    import fcntl
except ImportError:  # (Windows)
    fcntl = None  # type: ignore[assignment]

from ..errors import UserError


def private_folder(path: Path, what: str) -> Path:
    """``path`` created (mode 0700, parents as the umask says) if missing, and checked: a
    directory owned by this user that neither its group nor others may write. ``what`` names it
    in the error (e.g. "FMU cache ($AMB_COSIM_FMU_DIR)")."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.mkdir(mode=0o700, exist_ok=True)
        st = path.stat()
    except OSError as e:
        raise UserError(f"{what} {path}: cannot create it ({e.strerror or e})") from None
    if not stat.S_ISDIR(st.st_mode):
        raise UserError(f"{what} {path} is not a directory")
    if hasattr(os, "getuid"):  # (POSIX; on Windows the folder's ACL decides)
        if st.st_uid != os.getuid():
            raise UserError(
                f"{what} {path} belongs to another user (uid {st.st_uid}): refusing to run or write "
                "what it holds; use a folder of your own"
            )
        if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
            raise UserError(
                f"{what} {path} is writable by other users (mode {stat.S_IMODE(st.st_mode):o}): refusing to "
                f"run what it holds; `chmod go-w {path}` or use a folder of your own"
            )
    return path


def _sidecar(file: Path) -> Path:
    return file.with_name(file.name + ".sha256")


def sha256(file: Path) -> str:
    h = hashlib.sha256()
    with open(file, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def install(built: Path, file: Path) -> None:
    """Move the freshly built ``built`` to ``file`` with its SHA-256 stored beside it (the hash
    first, then the file, each replaced at once: a concurrent reader sees a mismatch at worst,
    and rebuilds)."""
    part = _sidecar(built)
    part.write_text(sha256(built) + "\n")
    os.replace(part, _sidecar(file))
    os.replace(built, file)


def verified(file: Path) -> bool:
    """True when ``file`` exists and still has the SHA-256 stored beside it."""
    try:
        return file.is_file() and _sidecar(file).read_text().strip() == sha256(file)
    except OSError:
        return False


@contextmanager
def exclusive(file: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``<file>.lock`` (created if missing, never removed: removing it
    would let a third process lock a new file while the second still holds the old one)."""
    if fcntl is None:
        yield
        return
    with open(file.with_name(file.name + ".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def cached(file: Path, build: Callable[[Path], None]) -> Path:
    """``file``, verified; else (missing, without its hash, or changed since) ``build(tmp)``
    writes it anew into the temporary path ``tmp`` beside it, which is then installed. Another
    process building the same file meanwhile is waited for, and its file used."""
    if verified(file):
        return file
    with exclusive(file):
        if not verified(file):
            tmp = file.with_name(f".{file.name}.{os.getpid()}.part")
            try:
                build(tmp)
                install(tmp, file)
            finally:
                tmp.unlink(missing_ok=True)
                _sidecar(tmp).unlink(missing_ok=True)
    return file
