"""Atomic file writes: a temp file in the same folder, fsync, then ``os.replace``.

A reader (or a resumed run) sees either the old file or the new one, never half of one.
The file gets the ordinary permissions of a new file (``0o666`` less the umask), not the
``0o600`` that ``tempfile.mkstemp`` gives its temp files.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically; no temp file is left on error."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8, no newline translation) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))
