# SPDX-License-Identifier: BSD-3-Clause
"""Atomic file replacement shared by every writer of the package (standard library only, so that light
modules such as :mod:`catmanip.robot.trajectory` can use it without importing :mod:`catmanip.io`)."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path


def ordinary_mode() -> int:
    """The mode a newly created file gets under the process's umask (``mkstemp`` makes files private)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def finish_atomic_write(fd: int, tmp: str, dest: Path, text: str) -> None:
    """Writes ``text`` (UTF-8) into the temporary file ``fd``/``tmp`` made beside ``dest``, flushes it to disk,
    gives it an ordinary file's mode and renames it onto ``dest``: a reader sees the old file or the new one.
    The temporary is removed on any error, Ctrl-C included."""
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, ordinary_mode())
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
