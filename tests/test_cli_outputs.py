# SPDX-License-Identifier: BSD-3-Clause
"""What the commands write: checked before the work, together or not at all, never over the user's files
(``demo --out``, ``plan --json/--csv/--html/--record``, ``segment --json/--overlay``)."""

from __future__ import annotations

import json

import pytest

from catmanip.cli import main
from catmanip.io.outputs import MARKER_NAME, read_marker


def _tree(folder):
    return {
        p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


# -- demo --out -----------------------------------------------------------------------------------------------


def test_demo_refuses_its_own_folder_without_overwrite(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["frame-demo", "--out", str(out), "--objects", "2"]) == 0
    marker = read_marker(out)
    assert marker is not None and marker["kind"] == "demo" and marker["arguments"]["objects"] == 2
    before = _tree(out)
    capsys.readouterr()
    assert main(["frame-demo", "--out", str(out), "--objects", "3", "--seed", "4"]) == 2
    line = _one_line(capsys.readouterr().err)
    assert str(out) in line and "already holds data" in line and "--overwrite" in line
    assert _tree(out) == before
    assert main(["frame-demo", "--out", str(out), "--objects", "3", "--seed", "4", "--overwrite"]) == 0
    assert _tree(out) != before and read_marker(out)["arguments"]["seed"] == 4
    assert json.loads((out / "objects.json").read_text())["input"] == str(out / "depth" / "000000.png")


def test_demo_never_writes_into_the_users_folder(tmp_path, capsys):
    mine = tmp_path / "mine"
    (mine / "depth").mkdir(parents=True)
    (mine / "depth" / "000000.png").write_bytes(b"my own depth image")
    (mine / "notes.txt").write_text("precious")
    before = _tree(mine)
    for extra in ([], ["--overwrite"]):
        assert main(["frame-demo", "--out", str(mine), *extra]) == 2
        line = _one_line(capsys.readouterr().err)
        assert str(mine) in line and "did not write" in line and "even with --overwrite" in line
        assert _tree(mine) == before


def test_demo_out_that_is_a_file_or_under_one(tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    for out in (tmp_path / "f", tmp_path / "f" / "demo"):
        assert main(["frame-demo", "--out", str(out)]) == 2
        line = _one_line(capsys.readouterr().err)
        assert "--out" in line and "is a file" in line
    assert _tree(tmp_path) == {"f": b"x"}


def test_demo_replaces_a_folder_an_older_version_wrote(tmp_path, capsys):
    out = tmp_path / "old"
    assert main(["frame-demo", "--out", str(out), "--objects", "2"]) == 0
    (out / MARKER_NAME).unlink()  # as written before demo folders were marked
    assert main(["frame-demo", "--out", str(out), "--objects", "2"]) == 2
    assert main(["frame-demo", "--out", str(out), "--objects", "2", "--overwrite"]) == 0
    assert read_marker(out) is not None


def test_demo_never_replaces_the_current_folder(tmp_path, capsys, monkeypatch):
    out = tmp_path / "demo"
    assert main(["frame-demo", "--out", str(out), "--objects", "2"]) == 0
    before = _tree(out)
    monkeypatch.chdir(out)
    capsys.readouterr()
    assert main(["frame-demo", "--out", ".", "--objects", "2", "--overwrite"]) == 2
    assert "refusing to replace" in _one_line(capsys.readouterr().err)
    assert _tree(out) == before


def test_demo_that_fails_writes_nothing(tmp_path, capsys, monkeypatch):
    import catmanip.perception

    def broken(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(catmanip.perception, "observe_scene", broken)
    assert main(["frame-demo", "--out", str(tmp_path / "demo")]) == 130
    assert list(tmp_path.iterdir()) == []  # no folder, no temporaries, no lock
    (tmp_path / "empty").mkdir()
    assert main(["frame-demo", "--out", str(tmp_path / "empty")]) == 130
    assert list((tmp_path / "empty").iterdir()) == []


@pytest.mark.parametrize("existing", [False, True])
def test_demo_into_an_empty_or_new_folder(tmp_path, capsys, existing):
    out = tmp_path / "d"
    if existing:
        out.mkdir()
    assert main(["frame-demo", "--out", str(out), "--objects", "2"]) == 0
    assert sorted(_tree(out)) == sorted(
        [MARKER_NAME, "camera.json", "color/000000.png", "depth/000000.png", "objects.json", "objects.png"]
    )


# -- plan --json/--csv/--html/--record ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    from catmanip.sim.demos import write_item
    from catmanip.sim.gl import select_gl_backend

    select_gl_backend()
    path = tmp_path_factory.mktemp("plan") / "scene"
    write_item("stack_large_on_small", "test", 4, 0, path)
    return path


@pytest.fixture
def no_planning(monkeypatch):
    """Fails the test if planning starts."""
    import catmanip.pipeline

    def refuse(*args, **kwargs):
        pytest.fail("planning started before the outputs were checked")

    monkeypatch.setattr(catmanip.pipeline, "plan_recording", refuse)


def test_plan_finds_an_unwritable_output_before_planning(scene, tmp_path, capsys, no_planning):
    a = tmp_path / "a.json"
    a.write_text("old")
    (tmp_path / "blocker").write_text("a file")
    (tmp_path / "dir.csv").mkdir()
    for bad in (["--csv", str(tmp_path / "blocker" / "b.csv")], ["--csv", str(tmp_path / "dir.csv")]):
        assert main(["plan", "--scene", str(scene), "--truth", "--json", str(a), *bad]) == 2
        line = _one_line(capsys.readouterr().err)
        assert "--csv" in line
    assert main(["plan", "--scene", str(scene), "--truth", "--html", str(tmp_path / "no" / "p.html")]) == 2
    assert "create it first" in _one_line(capsys.readouterr().err)
    assert main(["plan", "--scene", str(scene), "--truth", "--record", str(scene)]) == 2
    assert "already exists" in _one_line(capsys.readouterr().err)
    assert a.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "blocker", "dir.csv"]


@pytest.mark.parametrize("failure", [RuntimeError("the preview failed"), KeyboardInterrupt()])
def test_plan_writes_its_outputs_together_after_the_work(scene, tmp_path, capsys, monkeypatch, failure):
    import catmanip.viz.plan_preview

    def broken(*args, **kwargs):
        raise failure

    monkeypatch.setattr(catmanip.viz.plan_preview, "show_plan", broken)
    (tmp_path / "a.json").write_text("old")
    argv = ["plan", "--scene", str(scene), "--truth", "--json", str(tmp_path / "a.json")]
    argv += ["--csv", str(tmp_path / "b.csv"), "--html", str(tmp_path / "c.html")]
    assert main(argv) == (130 if isinstance(failure, KeyboardInterrupt) else 1)
    out = capsys.readouterr().out
    assert "wrote" not in out and "samples" in out  # it planned, then wrote nothing
    assert (tmp_path / "a.json").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]


def test_plan_record_folder_being_written_is_refused(scene, tmp_path, capsys, no_planning):
    from catmanip.io.outputs import FolderLock

    partial = tmp_path / "run.partial"
    (partial / "depth").mkdir(parents=True)
    (partial / "depth" / "000000.png").write_bytes(b"another run's frame")
    with FolderLock(partial, command="catmanip plan"):
        assert main(["plan", "--scene", str(scene), "--truth", "--record", str(tmp_path / "run")]) == 2
        line = _one_line(capsys.readouterr().err)
        assert "--record" in line and "being written by another catmanip run" in line and "pid" in line
        assert (partial / "depth" / "000000.png").read_bytes() == b"another run's frame"  # left alone
    assert not (tmp_path / "run").exists()


# -- segment --json/--overlay ---------------------------------------------------------------------------------


@pytest.fixture
def depth_frame(tmp_path, capsys):
    assert main(["frame-demo", "--out", str(tmp_path / "frame"), "--objects", "2"]) == 0
    capsys.readouterr()
    return tmp_path / "frame" / "depth" / "000000.png"


def test_segment_finds_an_unwritable_output_before_reading(depth_frame, tmp_path, capsys, monkeypatch):
    import catmanip.perception

    def refuse(*args, **kwargs):
        pytest.fail("segmentation started before the outputs were checked")

    monkeypatch.setattr(catmanip.perception, "observe_scene", refuse)
    (tmp_path / "blocker").write_text("a file")
    argv = ["segment", str(depth_frame), "--json", str(tmp_path / "new" / "a.json")]
    assert main([*argv, "--overlay", str(tmp_path / "blocker" / "b.png")]) == 2
    assert "--overlay" in _one_line(capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocker", "frame"]  # not even the json's folder


def test_segment_writes_json_and_overlay_together(depth_frame, tmp_path, capsys, monkeypatch):
    import catmanip.cli.segment
    from catmanip.exceptions import InputError

    def broken(*args, **kwargs):
        raise InputError("--overlay needs an organized frame (a depth image or an organized PCD)")

    argv = [
        "segment",
        str(depth_frame),
        "--json",
        str(tmp_path / "a.json"),
        "--overlay",
        str(tmp_path / "b.png"),
    ]
    monkeypatch.setattr(catmanip.cli.segment, "write_overlay", broken)
    assert main(argv) == 2
    assert not (tmp_path / "a.json").exists() and not (tmp_path / "b.png").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frame"]
    monkeypatch.undo()
    capsys.readouterr()
    assert main(argv) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-2:] == [f"wrote {tmp_path / 'b.png'}", f"wrote {tmp_path / 'a.json'}"]
    assert (tmp_path / "a.json").is_file() and (tmp_path / "b.png").is_file()
