"""Atomic file output: write to a temporary file beside the target, fsync, rename.

A crash or an error mid-write never leaves a half-written file, and an
existing file is replaced only by a complete new one.
"""

from __future__ import annotations

import contextlib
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
    if not os.access(parent, os.W_OK):
        raise UserError(f"{target}: directory {parent} is not writable")
    return parent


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
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, target)
        dfd = os.open(parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    finally:
        if os.path.exists(tmp):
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
