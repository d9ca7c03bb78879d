# SPDX-License-Identifier: BSD-3-Clause
"""How catmanip writes its outputs: checked before the work, whole or not at all, never over what it did not
write, one writer per folder.

Every command that writes files goes through this module (the coming ones too):

- :func:`check_file_target` and :func:`check_folder_target` say before any work whether a path can be written:
  the folder exists (or can be made) and takes new files, and a file is not a folder (or a folder not a file).
- :class:`OutputSet` stages several outputs: each file is written to a temporary name in its final folder, and
  :meth:`OutputSet.commit` renames them all once the work has succeeded; on an error, Ctrl-C included, the
  temporaries are removed and nothing was replaced.
- :func:`write_text_atomic` writes one file through a temporary name and a rename (flushed to disk), for a
  file rewritten while a run goes on, such as a dataset's ``index.json``.
- :class:`FolderLock` is an exclusive lock on a folder being written (a lock file holding the writer's pid and
  command): a second writer is refused, naming the folder and the pid; the lock of a process that died is
  taken over.
- :class:`OutputFolder` is a folder a command writes in place (``demo --out``): checked, locked, and marked
  with :data:`MARKER_NAME` (the kind of output and the command's arguments). A folder that is not empty and
  was not written by catmanip is never replaced or deleted, not even with ``--overwrite``; the current folder,
  its parents and the home folder are never replaced.

Errors are :class:`~catmanip.exceptions.OutputError`, one line naming the option, the path and what to do.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from catmanip._files import finish_atomic_write, ordinary_mode
from catmanip.exceptions import OutputError

try:
    import fcntl
except ImportError:  # not POSIX: lock files made with O_EXCL, and a pid check for stale ones
    fcntl = None  # type: ignore[assignment]  # the module or None: code checks for None before use

__all__ = [
    "LOCK_NAME",
    "MARKER_NAME",
    "FolderLock",
    "FolderState",
    "OutputFolder",
    "OutputSet",
    "check_file_target",
    "check_folder_target",
    "folder_digest",
    "inspect_folder",
    "is_protected",
    "marker_text",
    "read_marker",
    "remove_entries",
    "write_text_atomic",
]

#: The marker file in folders catmanip writes in place: JSON ``{"written_by": "catmanip", "kind", "command",
#: "arguments"}``.
MARKER_NAME = ".catmanip"
#: The lock file of a folder being written: JSON ``{"pid", "command"}``; removed when the writer finishes.
LOCK_NAME = ".catmanip.lock"
_TMP_TAG = ".tmp"


def _reason(err: OSError) -> str:
    return err.strerror or str(err)


def _existing_ancestor(path: Path) -> Path:
    """The nearest folder (or file) on the way up from ``path`` that exists (``path`` itself if it exists)."""
    path = path.absolute()
    while not os.path.lexists(path) and path != path.parent:
        path = path.parent
    return path


def _probe(folder: Path, option: str, target: Path) -> None:
    """Proves that ``folder`` takes new files by making and removing one (``os.access`` says yes to root)."""
    if not folder.is_dir():
        raise OutputError(
            f"{option}: '{target}' lies under '{folder}', which is a file, not a folder; choose another {option}"
        )
    try:
        fd, probe = tempfile.mkstemp(prefix=".catmanip-probe-", dir=folder)
    except OSError as err:
        raise OutputError(
            f"{option}: cannot write '{target}': the folder '{folder}' takes no new files ({_reason(err)}); "
            f"choose another {option}"
        ) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)


def check_file_target(path: str | os.PathLike[str], option: str, *, make_folders: bool = False) -> Path:
    """Checks, before any work, that a file can be written at ``path``; returns the path to write.

    Args:
        path: The file to write. A symbolic link to a file is written through (the link stays).
        option: The option or argument that named it (for the message), e.g. ``"--json"``.
        make_folders: The missing folders on the way may be made (else the folder must exist).

    Returns:
        ``path`` (or the file a symbolic link points to).

    Raises:
        OutputError: ``path`` is a folder or not a regular file, its folder is missing (without
            ``make_folders``) or lies under a file, or the folder takes no new files.
    """
    p = Path(path)
    if str(path) == "":
        raise OutputError(f"{option}: expected the name of a file to write, got an empty path")
    if p.is_symlink() and p.is_file():
        p = Path(os.path.realpath(p))
    if p.is_dir():
        raise OutputError(f"{option}: '{p}' is a folder; expected the name of a file to write (in it, say)")
    if os.path.lexists(p) and not p.is_file():
        raise OutputError(f"{option}: '{p}' exists and is not a regular file; choose another {option}")
    folder = p.parent
    if not make_folders and not folder.is_dir():
        if os.path.lexists(folder):
            raise OutputError(f"{option}: '{folder}' is a file, not a folder; choose another {option}")
        raise OutputError(f"{option}: the folder '{folder}' of '{p}' does not exist; create it first")
    _probe(_existing_ancestor(folder), option, p)
    return p


def check_folder_target(path: str | os.PathLike[str], option: str) -> Path:
    """Checks, before any work, that ``path`` is a folder, or can be made one, that takes new files.

    Raises:
        OutputError: ``path`` is a file, lies under a file, or its nearest existing folder takes no new files.
    """
    p = Path(path)
    if str(path) == "":
        raise OutputError(f"{option}: expected a folder, got an empty path")
    if os.path.lexists(p) and not p.is_dir():
        raise OutputError(
            f"{option}: '{p}' is a file; expected a folder (made if missing); choose another {option}"
        )
    _probe(_existing_ancestor(p), option, p)
    return p


def is_protected(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is the current folder, one of its parents, the home folder or one of its parents:
    folders that no command replaces."""
    resolved = Path(path).resolve()
    bases = [Path.cwd().resolve()]
    with contextlib.suppress(RuntimeError, KeyError):
        bases.append(Path.home().resolve())
    return any(resolved == b or resolved in b.parents for b in bases)


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Writes ``text`` (UTF-8) to ``path`` through a temporary file in the same folder, flushed to disk, and a
    rename: a reader sees the old file or the new one, never half of one. The temporary is removed on any
    error, Ctrl-C included.

    Raises:
        OutputError: The folder does not exist or takes no new files.
    """
    dest = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=_TMP_TAG + dest.suffix, dir=dest.parent)
    except OSError as err:
        raise OutputError(f"cannot write '{dest}': {_reason(err)}; check its folder") from None
    finish_atomic_write(fd, tmp, dest, text)
    return dest


def folder_digest(folder: str | os.PathLike[str]) -> str:
    """SHA-256 (hex) of every file under ``folder``: relative paths and contents, in sorted order."""
    root = Path(folder)
    h = hashlib.sha256()
    for p in sorted(q for q in root.rglob("*") if q.is_file()):
        h.update(p.relative_to(root).as_posix().encode() + b"\0")
        with p.open("rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        h.update(b"\0")
    return h.hexdigest()


# -- locks ----------------------------------------------------------------------------------------------------


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return pid > 0
    return True


def _read_holder(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return {}
    return data if isinstance(data, dict) else {}


class FolderLock:
    """An exclusive lock on a folder being written: the file :data:`LOCK_NAME` in it, holding the writer's pid
    and command, locked with ``flock`` while the writer runs (without ``flock``: made with ``O_EXCL``).

    A second writer is refused with an :class:`~catmanip.exceptions.OutputError` naming the folder and the
    holder's pid. The lock of a process that has died (its ``flock`` went with it; without ``flock``: its pid
    is gone) is taken over. :meth:`release` removes the lock file. Use as a context manager.

    Args:
        folder: The folder (it must exist).
        option: The option that named the folder, for the message.
        command: What is writing (put in the lock file and in the message a second writer gets).
    """

    def __init__(self, folder: str | os.PathLike[str], *, option: str = "--out", command: str = "") -> None:
        self.folder = Path(folder)
        self.option = option
        self.command = command
        self._fd: int | None = None

    @property
    def path(self) -> Path:
        """The lock file."""
        return self.folder / LOCK_NAME

    @property
    def held(self) -> bool:
        return self._fd is not None

    def _busy(self, holder: Mapping[str, Any]) -> OutputError:
        pid = holder.get("pid", "unknown")
        what = f", {holder['command']}" if holder.get("command") else ""
        return OutputError(
            f"{self.option}: '{self.folder}' is being written by another catmanip run (pid {pid}{what}); "
            f"wait for it to finish or choose another {self.option}"
        )

    def _info(self) -> bytes:
        return (json.dumps({"pid": os.getpid(), "command": self.command}) + "\n").encode()

    def acquire(self) -> FolderLock:
        """Takes the lock (at once or not at all).

        Raises:
            OutputError: Another live process holds it, or the folder takes no lock file.
        """
        if self._fd is not None:
            return self
        for _ in range(100):  # the lock file may be replaced between open and flock: then try again
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as err:
                raise OutputError(
                    f"{self.option}: cannot lock '{self.folder}' ({_reason(err)}); choose another {self.option}"
                ) from None
            if fcntl is None:
                os.close(fd)
                return self._acquire_exclusive()
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise self._busy(_read_holder(self.path)) from None
            except OSError:  # this file system has no flock
                os.close(fd)
                return self._acquire_exclusive()
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.path))
            except FileNotFoundError:
                same = False
            if not same:  # its holder removed it while we opened it: lock the new one
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.pwrite(fd, self._info(), 0)
            self._fd = fd
            return self
        raise OutputError(
            f"{self.option}: cannot lock '{self.folder}': its lock file keeps changing; try again"
        )

    def _acquire_exclusive(self) -> FolderLock:
        for _ in range(100):
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                holder = _read_holder(self.path)
                pid = holder.get("pid")
                if isinstance(pid, int) and pid != os.getpid() and _pid_alive(pid):
                    raise self._busy(holder) from None
                with contextlib.suppress(FileNotFoundError):  # stale: its writer is gone
                    os.unlink(self.path)
                continue
            except OSError as err:
                raise OutputError(
                    f"{self.option}: cannot lock '{self.folder}' ({_reason(err)}); choose another {self.option}"
                ) from None
            os.write(fd, self._info())
            self._fd = fd
            return self
        raise OutputError(
            f"{self.option}: cannot lock '{self.folder}': its lock file keeps changing; try again"
        )

    def check_free(self) -> None:
        """Raises if another live process holds the lock (without taking it or changing the lock file).

        Raises:
            OutputError: The folder is being written by another run.
        """
        if self._fd is not None or not self.path.is_file():
            return
        holder = _read_holder(self.path)
        if fcntl is not None:
            try:
                fd = os.open(self.path, os.O_RDONLY)
            except OSError:
                return
            try:
                fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            except BlockingIOError:
                raise self._busy(holder) from None
            except OSError:  # no flock here: judge by the pid
                pass
            else:
                return
            finally:
                os.close(fd)
        pid = holder.get("pid")
        if isinstance(pid, int) and pid != os.getpid() and _pid_alive(pid):
            raise self._busy(holder)

    def moved_to(self, folder: str | os.PathLike[str]) -> None:
        """Tells the lock that its folder was renamed to ``folder`` (the lock file went with it)."""
        self.folder = Path(folder)

    def release(self) -> None:
        """Removes the lock file (if it is still this lock's) and unlocks. Idempotent."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            with contextlib.suppress(OSError):
                if os.path.samestat(os.fstat(fd), os.stat(self.path)):
                    os.unlink(self.path)
        finally:
            os.close(fd)

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


# -- staged outputs -------------------------------------------------------------------------------------------


def _keep_old(final: Path) -> Path | None:
    """A hard link to the file at ``final`` (None if there is none or the file system has no hard links), so
    that a commit that fails half-way can put it back."""
    if not final.is_file():
        return None
    backup = final.with_name(f".{final.name}.{os.getpid()}.old{_TMP_TAG}")
    with contextlib.suppress(FileNotFoundError):
        os.unlink(backup)
    try:
        os.link(final, backup)
    except OSError:
        return None
    return backup


@dataclass
class _Staged:
    commit: Callable[[], object]
    discard: Callable[[], None]


@dataclass
class OutputSet:
    """Outputs written together or not at all.

    :meth:`file` checks a target before any work and returns a temporary file in the target's folder to write
    instead; :meth:`add` joins an output that stages itself (a :class:`~catmanip.io.RecordingWriter`: its
    ``close`` and ``discard``). :meth:`commit` finishes them all once the work has succeeded (the outputs that
    stage themselves first, then the renames of the files, each flushed to disk); :meth:`discard` removes
    every temporary (and the folders :meth:`file` made), so a failure or Ctrl-C before the commit replaces
    nothing. Leaving the ``with`` block without a commit discards.

    Example::

        with OutputSet() as outputs:
            tmp = outputs.file(args.json, "--json")
            ...  # the work
            trajectory.to_json(tmp)
            outputs.commit()
    """

    _files: list[tuple[Path, Path]] = field(default_factory=list)
    _others: list[_Staged] = field(default_factory=list)
    _made: list[Path] = field(default_factory=list)
    _state: Literal["open", "committed", "discarded"] = "open"

    def file(self, path: str | os.PathLike[str], option: str, *, make_folders: bool = False) -> Path:
        """Checks that ``path`` can be written (see :func:`check_file_target`) and reserves a temporary file
        beside it; returns the temporary, which keeps ``path``'s suffix (writers that choose the format by the
        suffix work).

        Raises:
            OutputError: ``path`` cannot be written, or another output of this set names it too.
        """
        self._check_open()
        final = check_file_target(path, option, make_folders=make_folders).absolute()
        if any(final == f for _, f in self._files):
            raise OutputError(f"{option}: '{path}' is named by another output too; choose distinct files")
        self._make_folders(final.parent)
        try:
            fd, tmp = tempfile.mkstemp(
                prefix=f".{final.name}.", suffix=_TMP_TAG + final.suffix, dir=final.parent
            )
        except OSError as err:
            raise OutputError(
                f"{option}: cannot write '{path}' ({_reason(err)}); choose another {option}"
            ) from None
        os.close(fd)
        self._files.append((Path(tmp), final))
        return Path(tmp)

    def add(self, commit: Callable[[], object], discard: Callable[[], None]) -> None:
        """Joins an output that stages itself: ``commit`` finishes it, ``discard`` removes what it staged."""
        self._check_open()
        self._others.append(_Staged(commit, discard))

    def _make_folders(self, folder: Path) -> None:
        missing = []
        while not folder.exists():
            missing.append(folder)
            folder = folder.parent
        for f in reversed(missing):
            f.mkdir()
            self._made.append(f)

    def _check_open(self) -> None:
        if self._state != "open":
            raise OutputError(f"this set of outputs was {self._state} already")

    def commit(self) -> None:
        """Finishes every output: the self-staging ones, then the files (flushed, renamed onto their names,
        given an ordinary file mode). Everything was written before the first rename."""
        self._check_open()
        mode = ordinary_mode()
        done: list[tuple[Path, Path | None]] = []  # (final, hard link to the file it replaced)
        try:
            for tmp, final in self._files:
                if final.is_dir() or not final.parent.is_dir():  # changed since it was checked
                    raise OutputError(f"cannot write '{final}': it became a folder, or its folder went away")
                with open(tmp, "rb+") as f:
                    os.fsync(f.fileno())
                os.chmod(tmp, mode)
            for other in self._others:
                other.commit()
            self._others.clear()
            for tmp, final in self._files:
                backup = _keep_old(final)
                os.replace(tmp, final)
                done.append((final, backup))
        except BaseException:
            for final, backup in reversed(done):  # put back what the renames replaced
                with contextlib.suppress(OSError):
                    if backup is not None:
                        os.replace(backup, final)
                    else:
                        os.unlink(final)
            self.discard()
            raise
        for _, backup in done:
            if backup is not None:
                with contextlib.suppress(OSError):
                    os.unlink(backup)
        for folder in {final.parent for _, final in self._files}:
            _fsync_dir(folder)
        self._files.clear()
        self._made.clear()
        self._state = "committed"

    def discard(self) -> None:
        """Removes every temporary and every folder :meth:`file` made (if empty); replaces nothing."""
        if self._state == "committed":
            return
        for tmp, _ in self._files:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        for other in self._others:
            with contextlib.suppress(Exception):
                other.discard()
        for folder in reversed(self._made):
            with contextlib.suppress(OSError):
                folder.rmdir()
        self._files.clear()
        self._others.clear()
        self._made.clear()
        self._state = "discarded"

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._state == "open":
            self.discard()


# -- folders written in place ----------------------------------------------------------------------------------


def marker_text(kind: str, command: str = "", arguments: Mapping[str, Any] | None = None) -> str:
    """The text of a :data:`MARKER_NAME` marker: JSON ``{"written_by": "catmanip", "kind", "command",
    "arguments"}`` (values that are not JSON become strings)."""
    info = {"written_by": "catmanip", "kind": kind, "command": command, "arguments": dict(arguments or {})}
    return json.dumps(info, indent=1, sort_keys=True, default=str) + "\n"


def read_marker(folder: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The marker of a folder catmanip wrote (see :data:`MARKER_NAME`), or None."""
    path = Path(folder) / MARKER_NAME
    if not path.is_file():
        return None
    data = _read_holder(path)
    return data if data.get("written_by") == "catmanip" and isinstance(data.get("kind"), str) else None


@dataclass(frozen=True)
class FolderState:
    """What an output folder holds, as :func:`inspect_folder` found it.

    Attributes:
        state: ``"missing"``; ``"empty"`` (nothing but a lock file); ``"ours"`` (catmanip wrote it: a marker of
            this kind or a layout ``recognise`` knows); ``"other"`` (a catmanip marker of another kind);
            ``"foreign"`` (anything else: never replaced).
        kind: The kind named by the folder's marker, if any.
    """

    state: Literal["missing", "empty", "ours", "other", "foreign"]
    kind: str | None = None


def inspect_folder(
    path: str | os.PathLike[str], kind: str, recognise: Callable[[Path], bool] | None = None
) -> FolderState:
    """What ``path`` holds, for a command that writes outputs of ``kind`` there.

    Args:
        path: The folder.
        kind: The kind of output the command writes (``"demo"``, ``"dataset"``, ...).
        recognise: Optional test of a folder that catmanip wrote without a marker (a dataset's index.json, the
            layout an older version wrote).
    """
    p = Path(path)
    if not p.is_dir():
        return FolderState("missing")
    entries = [e for e in p.iterdir() if e.name != LOCK_NAME]
    if not entries:
        return FolderState("empty")
    marker = read_marker(p)
    if marker is not None:
        return FolderState("ours" if marker["kind"] == kind else "other", marker["kind"])
    if recognise is not None and recognise(p):
        return FolderState("ours", kind)
    return FolderState("foreign")


class OutputFolder:
    """A folder a command writes in place: checked, made, locked, and marked on commit.

    :meth:`open` checks the path (see :func:`check_folder_target`), makes the folder if missing, takes its
    :class:`FolderLock` and inspects it (:attr:`state`); :meth:`check_writable` then says whether the command
    may write there. Files go through :meth:`file` (staged, see :class:`OutputSet`); :meth:`commit` renames
    them all and writes the :data:`MARKER_NAME` marker. :meth:`close` discards what was not committed,
    releases the lock and removes the folder again if this writer made it and it is still empty. Use as a
    context manager (``open`` on entry, ``close`` on exit).

    Args:
        path: The folder.
        option: The option that named it (for messages), e.g. ``"--out"``.
        kind: What the command writes there (put in the marker).
        arguments: The command's arguments (put in the marker; JSON-serialisable values).
        command: The command, e.g. ``"catmanip demo"`` (marker, lock file).
        marker: Write the marker on commit (a dataset's index.json is its marker instead).
        recognise: See :func:`inspect_folder`.
        marked_by: What shows that catmanip wrote a folder, for the message about one it did not write
            (default: the marker).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        option: str,
        *,
        kind: str,
        arguments: Mapping[str, Any] | None = None,
        command: str = "",
        marker: bool = True,
        recognise: Callable[[Path], bool] | None = None,
        marked_by: str = f"{MARKER_NAME} marker",
    ) -> None:
        self.path = Path(path)
        self.marked_by = marked_by
        self.option = option
        self.kind = kind
        self.arguments = dict(arguments or {})
        self.command = command
        self.marker = marker
        self.recognise = recognise
        self.state = FolderState("missing")
        self._made: list[Path] = []
        self._lock = FolderLock(self.path, option=option, command=command)
        self._outputs = OutputSet()

    def open(self) -> OutputFolder:
        """Checks the path, makes the folder if missing, locks it and inspects it.

        Raises:
            OutputError: The path cannot be written, or another run holds the lock.
        """
        check_folder_target(self.path, self.option)
        try:
            missing = []
            folder = self.path.absolute()
            while not folder.exists():
                missing.append(folder)
                folder = folder.parent
            for f in reversed(missing):
                f.mkdir()
                self._made.append(f)
            self._lock.acquire()
            self.state = inspect_folder(self.path, self.kind, self.recognise)
        except BaseException:
            self.close()
            raise
        return self

    def peek(self) -> OutputFolder:
        """Checks the path, that no other run holds the folder's lock, and inspects the folder, without making
        or locking it (a check before the work; :meth:`open` checks again under the lock).

        Raises:
            OutputError: The path cannot be written, or another run is writing the folder.
        """
        check_folder_target(self.path, self.option)
        if self.path.is_dir():
            self._lock.check_free()
        self.state = inspect_folder(self.path, self.kind, self.recognise)
        return self

    def check_not_foreign(self) -> None:
        """Raises unless catmanip wrote what the folder holds (or it holds nothing).

        Raises:
            OutputError: The folder holds files catmanip did not write, or another kind of catmanip output.
        """
        if self.state.state == "foreign":
            raise OutputError(
                f"{self.option}: '{self.path}' already holds data that catmanip did not write (no "
                f"{self.marked_by}); catmanip never replaces it, even with --overwrite: choose another "
                f"{self.option} or empty the folder yourself"
            )
        if self.state.state == "other":
            raise OutputError(
                f"{self.option}: '{self.path}' holds a catmanip {self.state.kind}, not a {self.kind}; choose "
                f"another {self.option}"
            )

    def check_replace(self) -> None:
        """Raises if the folder is one that no command replaces (see :func:`is_protected`)."""
        if is_protected(self.path):
            raise OutputError(
                f"{self.option}: refusing to replace '{self.path}' (the current folder, one of its parents or "
                f"the home folder); choose a folder of its own for the {self.kind}"
            )

    def check_writable(self, overwrite: bool) -> None:
        """Raises unless the command may write here: the folder is new or empty, or catmanip wrote it, it
        may be replaced, and ``overwrite`` says to.

        Raises:
            OutputError: A foreign folder, another kind of output, data without ``overwrite``, or a protected
                folder.
        """
        self.check_not_foreign()
        if self.state.state == "ours":
            if not overwrite:
                raise OutputError(
                    f"{self.option}: '{self.path}' already holds data (a catmanip {self.kind}); pass --overwrite "
                    f"to replace it, or choose another {self.option}"
                )
            self.check_replace()

    def file(self, relative: str | os.PathLike[str]) -> Path:
        """A staged file at ``relative`` in the folder (its subfolders made): the temporary to write."""
        return self._outputs.file(self.path / relative, self.option, make_folders=True)

    def add(self, commit: Callable[[], object], discard: Callable[[], None]) -> None:
        """Joins an output that stages itself (see :meth:`OutputSet.add`)."""
        self._outputs.add(commit, discard)

    def commit(self) -> None:
        """Renames every staged file onto its name and writes the marker (if ``marker``)."""
        if self.marker:
            tmp = self._outputs.file(self.path / MARKER_NAME, self.option)
            tmp.write_text(marker_text(self.kind, self.command, self.arguments), encoding="utf-8")
        self._outputs.commit()
        self._made.clear()

    def close(self) -> None:
        """Discards what was not committed, releases the lock and removes the folders :meth:`open` made if
        they are still empty."""
        self._outputs.discard()
        self._lock.release()
        for f in reversed(self._made):
            with contextlib.suppress(OSError):
                f.rmdir()
        self._made.clear()

    def __enter__(self) -> OutputFolder:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()


def remove_entries(folder: Path, names: list[str]) -> None:
    """Removes the named files and folders of ``folder`` (missing ones are skipped)."""
    for name in names:
        p = folder / name
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
