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
    assert main(["demo", "--out", str(out), "--objects", "2"]) == 0
    marker = read_marker(out)
    assert marker is not None and marker["kind"] == "demo" and marker["arguments"]["objects"] == 2
    before = _tree(out)
    capsys.readouterr()
    assert main(["demo", "--out", str(out), "--objects", "3", "--seed", "4"]) == 2
    line = _one_line(capsys.readouterr().err)
    assert str(out) in line and "already holds data" in line and "--overwrite" in line
    assert _tree(out) == before
    assert main(["demo", "--out", str(out), "--objects", "3", "--seed", "4", "--overwrite"]) == 0
    assert _tree(out) != before and read_marker(out)["arguments"]["seed"] == 4
    assert json.loads((out / "objects.json").read_text())["input"] == str(out / "depth" / "000000.png")


def test_demo_never_writes_into_the_users_folder(tmp_path, capsys):
    mine = tmp_path / "mine"
    (mine / "depth").mkdir(parents=True)
    (mine / "depth" / "000000.png").write_bytes(b"my own depth image")
    (mine / "notes.txt").write_text("precious")
    before = _tree(mine)
    for extra in ([], ["--overwrite"]):
        assert main(["demo", "--out", str(mine), *extra]) == 2
        line = _one_line(capsys.readouterr().err)
        assert str(mine) in line and "did not write" in line and "even with --overwrite" in line
        assert _tree(mine) == before


def test_demo_out_that_is_a_file_or_under_one(tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    for out in (tmp_path / "f", tmp_path / "f" / "demo"):
        assert main(["demo", "--out", str(out)]) == 2
        line = _one_line(capsys.readouterr().err)
        assert "--out" in line and "is a file" in line
    assert _tree(tmp_path) == {"f": b"x"}


def test_demo_replaces_a_folder_an_older_version_wrote(tmp_path, capsys):
    out = tmp_path / "old"
    assert main(["demo", "--out", str(out), "--objects", "2"]) == 0
    (out / MARKER_NAME).unlink()  # as written before demo folders were marked
    assert main(["demo", "--out", str(out), "--objects", "2"]) == 2
    assert main(["demo", "--out", str(out), "--objects", "2", "--overwrite"]) == 0
    assert read_marker(out) is not None


def test_demo_never_replaces_the_current_folder(tmp_path, capsys, monkeypatch):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--objects", "2"]) == 0
    before = _tree(out)
    monkeypatch.chdir(out)
    capsys.readouterr()
    assert main(["demo", "--out", ".", "--objects", "2", "--overwrite"]) == 2
    assert "refusing to replace" in _one_line(capsys.readouterr().err)
    assert _tree(out) == before


def test_demo_that_fails_writes_nothing(tmp_path, capsys, monkeypatch):
    import catmanip.perception

    def broken(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(catmanip.perception, "observe_scene", broken)
    assert main(["demo", "--out", str(tmp_path / "demo")]) == 130
    assert list(tmp_path.iterdir()) == []  # no folder, no temporaries, no lock
    (tmp_path / "empty").mkdir()
    assert main(["demo", "--out", str(tmp_path / "empty")]) == 130
    assert list((tmp_path / "empty").iterdir()) == []


@pytest.mark.parametrize("existing", [False, True])
def test_demo_into_an_empty_or_new_folder(tmp_path, capsys, existing):
    out = tmp_path / "d"
    if existing:
        out.mkdir()
    assert main(["demo", "--out", str(out), "--objects", "2"]) == 0
    assert sorted(_tree(out)) == sorted(
        [MARKER_NAME, "camera.json", "color/000000.png", "depth/000000.png", "objects.json", "objects.png"]
    )
