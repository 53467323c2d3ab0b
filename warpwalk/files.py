"""Atomic file output: write to a temporary file beside the target, fsync, rename.

A crash or an error mid-write never leaves a half-written file, and an
existing file is replaced only by a complete new one. Inside ``output_group()``
the renames wait for the end of the block: a command's outputs appear together,
or none of them if any fails. Errors name the target, never the temporary file.
``dir_lock`` holds an OS-level lock on a file in an output directory, so that two
processes never write into the same sweep directory.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import tempfile
from pathlib import Path

from .errors import UserError


def check_output_dir(path: str | Path) -> Path:
    """The directory of output file ``path``, if it exists and is writable (and ``path`` is not a
    directory); else UserError naming ``path``."""
    target = Path(path)
    if target.is_dir():
        raise UserError(f"{target}: is a directory, expected a file name")
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise UserError(f"{target}: directory {parent} does not exist")
    try:  # os.access trusts permission bits; only creating a file shows that one can be created
        fd, probe = tempfile.mkstemp(dir=parent, prefix=f".{target.name}.")
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise UserError(f"{target}: directory {parent} is not writable ({e.strerror or e})") from None
    return parent


def _naming(e: OSError, tmp: str, target: Path) -> OSError:
    """``e`` about the target instead of the temporary file ``tmp`` (or about no file)."""
    if e.filename in (None, tmp):
        return OSError(e.errno, e.strerror or str(e), str(target))
    return e


def _fsync_dir(directory: Path) -> None:
    dfd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(dfd)
    finally:
        os.close(dfd)


_group: list[tuple[str, Path]] | None = None  # (temporary, target) renames waiting for output_group's end


@contextlib.contextmanager
def output_group():
    """Defer the renames of every ``atomic_path`` inside the block to its end: all outputs appear
    together if the block succeeds; if it fails, none of them does (their temporaries are removed).
    Nested groups join the outermost one."""
    global _group
    if _group is not None:
        yield
        return
    _group = pending = []
    try:
        yield
        for tmp, target in pending:
            try:
                os.replace(tmp, target)
            except OSError as e:
                raise _naming(e, tmp, target) from None
        for parent in {target.parent for _, target in pending}:
            _fsync_dir(parent)
    finally:
        _group = None
        for tmp, _ in pending:
            if os.path.exists(tmp):
                os.unlink(tmp)


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str | None = None):
    """Yield a temporary path in the target's directory; on success fsync and rename it to ``path``."""
    target = Path(path)
    parent = check_output_dir(target)
    fd, tmp = tempfile.mkstemp(dir=parent, prefix=f".{target.name}.", suffix=suffix or target.suffix)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600: give the file the usual permissions
    deferred = False
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        if _group is not None:
            _group.append((tmp, target))
            deferred = True
        else:
            os.replace(tmp, target)
            _fsync_dir(parent)
    except OSError as e:
        raise _naming(e, tmp, target) from None
    finally:
        if not deferred and os.path.exists(tmp):
            os.unlink(tmp)


_TEMPORARY = re.compile(r"\.(.+)\.[a-z0-9_]{8}(\.[^.]+)?")  # mkstemp(prefix=".<name>.", suffix) names


def remove_temporaries(directory: str | Path) -> None:
    """Delete the temporary files (``.<name>.*``) that a process killed inside ``atomic_path`` left in ``directory``."""
    d = Path(directory)
    if d.is_dir():
        for p in d.iterdir():
            if p.is_file() and _TEMPORARY.fullmatch(p.name):
                p.unlink()


def atomic_write_bytes(path: str | Path, payload: bytes) -> None:
    """Write ``payload`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(payload)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


LOCK_FILE = "warpwalk.lock"  # in a sweep directory: flock'ed while a process writes there
_locks: dict[str, list] = {}  # real path of a held lock file -> [fd, depth] (re-entrant per process)


@contextlib.contextmanager
def dir_lock(directory: str | Path):
    """Hold an exclusive lock (flock) on ``directory/warpwalk.lock`` for the block; UserError at
    once if another process holds it. Re-entrant within a process; the OS releases it when the
    process ends, even by kill -9."""
    path = Path(directory) / LOCK_FILE
    key = os.path.realpath(path)
    held = _locks.get(key)
    if held is None:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise UserError(f"{directory}: another warpwalk process is writing into it (it holds {path}); "
                            "wait for it to finish or choose another directory") from None  # fmt: skip
        held = _locks[key] = [fd, 0]
    held[1] += 1
    try:
        yield
    finally:
        held[1] -= 1
        if held[1] == 0:
            del _locks[key]
            os.close(held[0])
