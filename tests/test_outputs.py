# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.io.outputs: checks before the work, atomic and staged writes, foreign folders, folder locks."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from catmanip.exceptions import InputError, OutputError
from catmanip.io import outputs
from catmanip.io.outputs import (
    LOCK_NAME,
    MARKER_NAME,
    FolderLock,
    OutputFolder,
    OutputSet,
    check_file_target,
    check_folder_target,
    inspect_folder,
    read_marker,
    write_text_atomic,
)

ROOT_USER = hasattr(os, "geteuid") and os.geteuid() == 0


def _leftovers(folder):
    return sorted(
        p.name for p in folder.iterdir() if ".tmp" in p.name or p.name.startswith(".catmanip-probe")
    )


def test_output_error_is_an_input_error():
    assert issubclass(OutputError, InputError)


# -- checks before the work -----------------------------------------------------------------------------------


def test_file_target_checks(tmp_path):
    assert check_file_target(tmp_path / "a.json", "--json") == tmp_path / "a.json"
    with pytest.raises(OutputError, match=r"--json: .* is a folder"):
        check_file_target(tmp_path, "--json")
    with pytest.raises(OutputError, match="does not exist; create it first"):
        check_file_target(tmp_path / "new" / "a.json", "--json")
    assert check_file_target(tmp_path / "new" / "deeper" / "a.json", "--json", make_folders=True)
    assert not (tmp_path / "new").exists()  # a check makes nothing
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="is a file, not a folder"):
        check_file_target(tmp_path / "file" / "a.json", "--csv")
    with pytest.raises(OutputError, match="which is a file"):
        check_file_target(tmp_path / "file" / "sub" / "a.json", "--csv", make_folders=True)
    with pytest.raises(OutputError, match="not a regular file"):
        check_file_target("/dev/null", "--html")
    with pytest.raises(OutputError, match="empty path"):
        check_file_target("", "--json")
    assert _leftovers(tmp_path) == []


def test_folder_target_checks(tmp_path):
    assert check_folder_target(tmp_path / "a" / "b", "--out") == tmp_path / "a" / "b"
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match=r"--out: .*/f' is a file; expected a folder"):
        check_folder_target(tmp_path / "f", "--out")
    with pytest.raises(OutputError, match="which is a file"):
        check_folder_target(tmp_path / "f" / "sub", "--out")


@pytest.mark.skipif(ROOT_USER, reason="root writes into read-only folders")
def test_unwritable_folder_is_found_before_the_work(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(OutputError, match="takes no new files"):
            check_file_target(ro / "a.json", "--json")
        with pytest.raises(OutputError, match="takes no new files"):
            check_folder_target(ro / "out", "--out")
    finally:
        ro.chmod(0o755)


# -- one file, atomically -------------------------------------------------------------------------------------


def test_atomic_write_failing_half_way_leaves_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "index.json"
    write_text_atomic(path, "old\n")
    assert path.read_text() == "old\n"

    def broken_fsync(fd):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(outputs.os, "fsync", broken_fsync)
    with pytest.raises(OSError):
        write_text_atomic(path, "new\n" * 1000)
    assert path.read_text() == "old\n" and _leftovers(tmp_path) == []

    def interrupted(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(outputs.os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_text_atomic(path, "new\n")
    assert path.read_text() == "old\n" and _leftovers(tmp_path) == []
    monkeypatch.undo()
    write_text_atomic(path, "new\n")
    assert path.read_text() == "new\n" and oct(path.stat().st_mode & 0o777) != oct(0o600)


# -- several files, together or not at all --------------------------------------------------------------------


def test_staged_files_appear_only_on_commit(tmp_path):
    (tmp_path / "a.json").write_text("old a")
    with OutputSet() as out:
        a = out.file(tmp_path / "a.json", "--json")
        b = out.file(tmp_path / "sub" / "b.csv", "--csv", make_folders=True)
        assert a.parent == tmp_path and a.suffix == ".json" and b.suffix == ".csv"
        a.write_text("new a")
        b.write_text("new b")
        assert (tmp_path / "a.json").read_text() == "old a" and not (tmp_path / "sub" / "b.csv").exists()
        out.commit()
    assert (tmp_path / "a.json").read_text() == "new a" and (
        tmp_path / "sub" / "b.csv"
    ).read_text() == "new b"
    assert _leftovers(tmp_path) == [] and _leftovers(tmp_path / "sub") == []
    assert (tmp_path / "a.json").stat().st_mode & 0o777 != 0o600  # an ordinary file mode, not mkstemp's


def test_second_target_unwritable_leaves_neither_written(tmp_path):
    (tmp_path / "a.json").write_text("old a")
    (tmp_path / "blocker").write_text("a file where a folder should be")
    with pytest.raises(OutputError, match="--csv"), OutputSet() as out:
        out.file(tmp_path / "a.json", "--json")
        out.file(tmp_path / "blocker" / "b.csv", "--csv")  # found before any work
        pytest.fail("the second target was accepted")
    assert (tmp_path / "a.json").read_text() == "old a" and _leftovers(tmp_path) == []


def test_a_failure_during_the_commit_puts_everything_back(tmp_path):
    (tmp_path / "a.json").write_text("old a")
    out = OutputSet()
    a = out.file(tmp_path / "a.json", "--json")
    b = out.file(tmp_path / "b.csv", "--csv")
    a.write_text("new a")
    b.write_text("new b")
    (tmp_path / "b.csv").mkdir()  # the second target becomes unwritable after the checks
    (tmp_path / "b.csv" / "x").write_text("x")
    with pytest.raises(OutputError, match=r"b\.csv"):
        out.commit()
    assert (tmp_path / "a.json").read_text() == "old a" and _leftovers(tmp_path) == []


def test_rename_failing_half_way_restores_the_first(tmp_path, monkeypatch):
    (tmp_path / "a.json").write_text("old a")
    out = OutputSet()
    out.file(tmp_path / "a.json", "--json").write_text("new a")
    out.file(tmp_path / "c.txt", "--txt").write_text("new c")
    out.file(tmp_path / "b.csv", "--csv").write_text("new b")
    real = os.replace
    calls = []

    def flaky(src, dst):
        calls.append(dst)
        if str(dst).endswith("b.csv"):
            raise OSError(28, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(outputs.os, "replace", flaky)
    with pytest.raises(OSError, match="No space"):
        out.commit()
    monkeypatch.undo()
    assert (tmp_path / "a.json").read_text() == "old a" and not (tmp_path / "c.txt").exists()
    assert _leftovers(tmp_path) == []


def test_failed_work_and_ctrl_c_replace_nothing(tmp_path):
    for exc in (RuntimeError("planning failed"), KeyboardInterrupt()):
        with pytest.raises(type(exc)), OutputSet() as out:
            out.file(tmp_path / "new" / "a.json", "--json", make_folders=True).write_text("a")
            raise exc
        assert sorted(p.name for p in tmp_path.iterdir()) == []  # the folder it made is gone too


def test_self_staging_outputs_commit_and_discard(tmp_path):
    log = []
    with OutputSet() as out:
        out.add(lambda: log.append("commit"), lambda: log.append("discard"))
    assert log == ["discard"]
    with OutputSet() as out:
        out.add(lambda: log.append("commit"), lambda: log.append("discard"))
        out.commit()
    assert log == ["discard", "commit"]
    with pytest.raises(OutputError, match="committed"):
        out.file(tmp_path / "x", "--x")


def test_two_outputs_naming_one_file(tmp_path):
    with pytest.raises(OutputError, match="distinct"), OutputSet() as out:
        out.file(tmp_path / "a.json", "--json")
        out.file(tmp_path / "a.json", "--csv")


# -- folders written in place ---------------------------------------------------------------------------------


def test_foreign_folder_is_never_replaced(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("precious")
    with OutputFolder(tmp_path / "mine", "--out", kind="demo") as folder:
        assert folder.state.state == "foreign"
        for overwrite in (False, True):
            with pytest.raises(OutputError, match=r"did not write.*even with --overwrite"):
                folder.check_writable(overwrite)
    assert sorted(p.name for p in (tmp_path / "mine").iterdir()) == ["thesis.tex"]


def test_marked_folder_is_replaced_only_with_overwrite(tmp_path):
    with OutputFolder(
        tmp_path / "d", "--out", kind="demo", arguments={"seed": 1}, command="catmanip demo"
    ) as f:
        assert f.state.state == "missing" or f.state.state == "empty"
        f.check_writable(False)
        f.file("depth/000000.png").write_bytes(b"png")
        f.commit()
    assert (tmp_path / "d" / "depth" / "000000.png").read_bytes() == b"png"
    marker = read_marker(tmp_path / "d")
    assert marker == {
        "written_by": "catmanip",
        "kind": "demo",
        "command": "catmanip demo",
        "arguments": {"seed": 1},
    }
    assert not (tmp_path / "d" / LOCK_NAME).exists()
    with OutputFolder(tmp_path / "d", "--out", kind="demo") as f:
        assert f.state.state == "ours"
        with pytest.raises(OutputError, match=r"already holds data.*--overwrite"):
            f.check_writable(False)
        f.check_writable(True)
    with OutputFolder(tmp_path / "d", "--out", kind="dataset") as f:
        assert f.state.state == "other"
        with pytest.raises(OutputError, match="holds a catmanip demo, not a dataset"):
            f.check_writable(True)


def test_recognised_layout_counts_as_ours(tmp_path):
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "index.json").write_text("{}")
    state = inspect_folder(tmp_path / "old", "dataset", lambda p: (p / "index.json").is_file())
    assert state.state == "ours"
    assert inspect_folder(tmp_path / "old", "dataset").state == "foreign"


def test_current_home_and_parent_folders_are_never_replaced(tmp_path, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    (work / MARKER_NAME).write_text(json.dumps({"written_by": "catmanip", "kind": "demo"}))
    monkeypatch.chdir(work)
    for path in (".", work, tmp_path):
        f = OutputFolder(path, "--out", kind="demo")
        f.state = outputs.FolderState("ours", "demo")
        with pytest.raises(OutputError, match="refusing to replace"):
            f.check_writable(True)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    (tmp_path / "home").mkdir()
    assert outputs.is_protected(tmp_path / "home") and not outputs.is_protected(work / "sub")


def test_discarded_folder_is_removed_when_this_writer_made_it(tmp_path):
    with pytest.raises(RuntimeError), OutputFolder(tmp_path / "a" / "b", "--out", kind="demo") as f:
        f.file("x.json").write_text("{}")
        raise RuntimeError("the work failed")
    assert list(tmp_path.iterdir()) == []


# -- locks ----------------------------------------------------------------------------------------------------

_HOLDER = textwrap.dedent(
    """
    import sys
    from catmanip.io.outputs import FolderLock
    lock = FolderLock(sys.argv[1], command="holder").acquire()
    print("locked", flush=True)
    sys.stdin.readline()
    lock.release()
    """
)


def test_lock_contention_across_two_processes(tmp_path):
    holder = subprocess.Popen(
        [sys.executable, "-c", _HOLDER, str(tmp_path)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(OutputError, match=f"pid {holder.pid}"):
            FolderLock(tmp_path).check_free()  # a check before the work, without taking the lock
        with pytest.raises(OutputError) as err:
            FolderLock(tmp_path, option="--out").acquire()
        msg = str(err.value)
        assert str(tmp_path) in msg and f"pid {holder.pid}" in msg and "holder" in msg and "\n" not in msg
        holder.communicate("\n", timeout=30)
    finally:
        if holder.poll() is None:
            holder.kill()
            holder.communicate()
    assert not (tmp_path / LOCK_NAME).exists()
    with FolderLock(tmp_path) as lock:
        assert lock.held and json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()
    assert not (tmp_path / LOCK_NAME).exists()


def test_lock_of_a_killed_process_is_taken_over(tmp_path):
    holder = subprocess.Popen(
        [sys.executable, "-c", _HOLDER, str(tmp_path)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert holder.stdout.readline().strip() == "locked"
    holder.kill()
    holder.communicate()
    assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == holder.pid  # left behind
    FolderLock(tmp_path).check_free()
    assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == holder.pid  # a check changes nothing
    with FolderLock(tmp_path) as lock:
        assert lock.held and json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()


def test_one_process_two_writers(tmp_path):
    with FolderLock(tmp_path):
        with pytest.raises(OutputError, match=f"pid {os.getpid()}"):
            FolderLock(tmp_path).acquire()


def test_lock_files_without_flock(tmp_path, monkeypatch):
    monkeypatch.setattr(outputs, "fcntl", None)
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    (tmp_path / LOCK_NAME).write_text(json.dumps({"pid": int(dead.stdout), "command": "gone"}))
    with FolderLock(tmp_path) as lock:  # a stale lock of a dead pid is taken over
        assert lock.held and json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()
    assert not (tmp_path / LOCK_NAME).exists()
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (tmp_path / LOCK_NAME).write_text(json.dumps({"pid": sleeper.pid, "command": "alive"}))
        with pytest.raises(OutputError, match=f"pid {sleeper.pid}, alive"):
            FolderLock(tmp_path).acquire()
        with pytest.raises(OutputError, match=f"pid {sleeper.pid}, alive"):
            FolderLock(tmp_path).check_free()
    finally:
        sleeper.kill()
        sleeper.wait()


def test_locked_folder_refuses_a_second_output_folder(tmp_path):
    with OutputFolder(tmp_path / "d", "--out", kind="demo", command="catmanip demo"):
        with pytest.raises(
            OutputError, match=r"being written by another catmanip run \(pid \d+, catmanip demo\)"
        ):
            OutputFolder(tmp_path / "d", "--out", kind="demo").open()
        assert (tmp_path / "d").is_dir()  # the refused writer leaves the first one's folder alone
    assert not (tmp_path / "d").exists()  # nothing was committed: the folder it made is gone


def test_folder_that_takes_no_files_is_found_before_the_work(tmp_path, monkeypatch):
    # Read-only folders as root cannot be made (root writes anyway): a refused probe file stands for one.
    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(outputs.tempfile, "mkstemp", refuse)
    with pytest.raises(OutputError, match=r"--json: cannot write .*a\.json.*Permission denied.*--json"):
        check_file_target(tmp_path / "a.json", "--json")
    with pytest.raises(OutputError, match=r"--out: cannot write .*Permission denied"):
        check_folder_target(tmp_path / "out", "--out")
