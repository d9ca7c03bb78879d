# SPDX-License-Identifier: BSD-3-Clause
"""User errors on the command line: one line on stderr naming the option or path and what to do, exit 2 for
a usage or input error, 1 for a failure, 130 after Ctrl-C, no traceback (unless ``--debug``), and nothing
written when the command refuses before it starts."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from catmanip.cli import main
from catmanip.exceptions import DataFileError, PlanningError


def catmanip(*args: object, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``python -m catmanip ARGS`` in a subprocess."""
    return subprocess.run(
        [sys.executable, "-m", "catmanip", *map(str, args)],
        capture_output=True,
        text=True,
        check=False,
        cwd=cwd,
        timeout=600,
    )


def one_line_error(proc: subprocess.CompletedProcess, code: int, *names: object) -> str:
    """Checks the exit status, one line on stderr without a traceback naming each of ``names``; returns it."""
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}:\n{proc.stderr}"
    assert proc.returncode == code, f"exit {proc.returncode}, expected {code}: {proc.stderr}"
    for name in names:
        assert str(name) in lines[0], f"{name!r} not named in: {lines[0]}"
    return lines[0]


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    from catmanip.sim.demos import write_item

    path = tmp_path_factory.mktemp("errors") / "scene"
    write_item("stack_large_on_small", "test", 4, 0, path)
    return path


@pytest.fixture
def a_file(tmp_path) -> Path:
    path = tmp_path / "a_file"
    path.write_text("not a folder\n")
    return path


def unwritable(a_file: Path) -> list[tuple[Path, str]]:
    """Paths no one may create (tests run as root, so chmod would not do): under a regular file, in /proc
    (no new files, ENOENT) and in /sys (EACCES even for root)."""
    return [
        (a_file / "sub", str(a_file)),
        (Path("/proc/catmanip-test"), "/proc"),
        (Path("/sys/catmanip-test"), "/sys"),
    ]


# ----------------------------------------------------------------------------------------- the handler


def test_usage_errors_are_one_line(tmp_path):
    for args, name in [
        (["segment"], "INPUT"),
        (["plan", "--scene", tmp_path, "--truth", "--timeout", "soon"], "--timeout"),
        (["segment", "x.pcd", "--no-such-option"], "--no-such-option"),
        (["nonsense"], "nonsense"),
    ]:
        line = one_line_error(catmanip(*args, cwd=tmp_path), 2, name)
        assert "--help" in line


def test_debug_prints_the_traceback_before_the_line(tmp_path):
    for args in (
        ["--debug", "segment", tmp_path / "none.pcd"],
        ["segment", tmp_path / "none.pcd", "--debug"],
    ):
        proc = catmanip(*args, cwd=tmp_path)
        assert proc.returncode == 2 and "Traceback" in proc.stderr
        assert proc.stderr.splitlines()[-1].startswith("catmanip segment: error: ")
    one_line_error(catmanip("segment", tmp_path / "none.pcd", cwd=tmp_path), 2, tmp_path / "none.pcd")


@pytest.mark.parametrize(
    ("raised", "code", "expected"),
    [
        (KeyboardInterrupt(), 130, "catmanip segment: interrupted"),
        (
            PermissionError(13, "Permission denied", "/some/where"),
            2,
            "'/some/where': Permission denied; choose",
        ),
        (IsADirectoryError(21, "Is a directory", "/tmp/.x.tmp", None, "/tmp/out"), 2, "'/tmp/out'"),
        (OSError(28, "No space left on device", "/disk/file"), 1, "'/disk/file': No space left on device"),
        (DataFileError("'f.json': bad\nnews"), 2, "error: 'f.json': bad news"),
        (PlanningError("no path"), 1, "error: no path"),
        (RuntimeError("oops"), 1, "internal error: RuntimeError: oops (rerun with --debug"),
    ],
    ids=["interrupt", "permission", "rename-onto-folder", "disk-full", "input", "planning", "internal"],
)
def test_main_turns_every_error_into_one_line(monkeypatch, capsys, raised, code, expected):
    from catmanip.cli import segment

    def run(_args):
        raise raised

    monkeypatch.setattr(segment, "run", run)
    assert main(["segment", "x.pcd"]) == code
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert expected in err
    assert main(["--debug", "segment", "x.pcd"]) == code
    assert "Traceback" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------- generate, demo


def test_generate_negative_seed_is_refused_before_anything_is_made(tmp_path):
    out = tmp_path / "g"
    args = ["generate", "--task", "paint", "--split", "test", "--count", "1", "--quiet"]
    one_line_error(catmanip(*args, "--seed", "-5", "--out", out, cwd=tmp_path), 2, "--seed", "-5")
    assert not out.exists()


def test_generate_and_demo_refuse_an_out_they_cannot_write(tmp_path, a_file):
    generate = ["generate", "--task", "paint", "--split", "test", "--count", "1", "--quiet"]
    for out, where in [(a_file, a_file), *unwritable(a_file)]:
        one_line_error(catmanip(*generate, "--out", out, cwd=tmp_path), 2, "--out", where)
        one_line_error(catmanip("demo", "--out", out, cwd=tmp_path), 2, "--out", where)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
    assert a_file.read_text() == "not a folder\n"


# ----------------------------------------------------------------------------------------------- plan


@pytest.mark.parametrize(
    ("truth", "expected"),
    [([1, 2, 3], "a JSON object"), ({}, "missing"), ("no frames", "frames")],
    ids=["list", "empty", "no-frames"],
)
def test_plan_malformed_truth(scene, tmp_path, truth, expected):
    copy = tmp_path / "scene"
    shutil.copytree(scene, copy)
    if truth == "no frames":
        truth = json.loads((scene / "truth.json").read_text())
        truth["frames"] = []
    (copy / "truth.json").write_text(json.dumps(truth))
    one_line_error(
        catmanip("plan", "--scene", copy, "--truth", cwd=tmp_path), 2, copy / "truth.json", expected
    )


@pytest.mark.slow  # a dozen catmanip processes
def test_plan_refuses_outputs_it_cannot_write_before_planning(scene, tmp_path, a_file):
    folder = tmp_path / "folder"
    folder.mkdir()
    plan = ["plan", "--scene", scene, "--truth"]
    for option in ("--json", "--csv", "--html"):
        one_line_error(catmanip(*plan, option, folder, cwd=tmp_path), 2, option, folder, "is a folder")
        for out, where in unwritable(a_file):
            one_line_error(catmanip(*plan, option, out / "t.out", cwd=tmp_path), 2, option, where)
        one_line_error(
            catmanip(*plan, option, tmp_path / "no" / "t.out", cwd=tmp_path), 2, option, "create it"
        )
    one_line_error(catmanip(*plan, "--record", folder, cwd=tmp_path), 2, "--record", folder, "already exists")
    one_line_error(catmanip(*plan, "--record", "/proc/rec", cwd=tmp_path), 2, "--record", "/proc")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "folder"]
    assert not any(folder.iterdir())


# ---------------------------------------------------------------------------- numbers in the JSON files


@pytest.fixture(scope="module")
def demo_frame(tmp_path_factory) -> Path:
    """A depth frame in the on-disk format (catmanip demo), with its camera.json."""
    out = tmp_path_factory.mktemp("demo") / "demo"
    assert main(["demo", "--out", str(out), "--objects", "2"]) in (0, 1)
    return out


@pytest.mark.parametrize(
    ("key", "value"), [("fx", True), ("fx", "615"), ("width", "640"), ("depth_scale", False)]
)
def test_segment_refuses_a_camera_json_with_booleans_or_strings(demo_frame, tmp_path, key, value):
    camera = tmp_path / "camera.json"
    camera.write_text(json.dumps(json.loads((demo_frame / "camera.json").read_text()) | {key: value}))
    proc = catmanip("segment", demo_frame / "depth" / "000000.png", "--camera", camera, cwd=tmp_path)
    one_line_error(proc, 2, camera, f'"{key}"', json.dumps(value))


def test_plan_refuses_a_placement_with_strings_or_a_list(scene, tmp_path):
    placement = tmp_path / "placement.json"
    eye = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    for data, names in [
        ([1, 2, 3], ["a list of 3"]),
        (
            {"robot": "iiwa14", "T_world_base": [[1, 0, 0, "-0.55"], *eye[1:]]},
            ["T_world_base[0][3]", '"-0.55"'],
        ),
        ({"robot": True}, ["robot", "true (a boolean)"]),
    ]:
        placement.write_text(json.dumps(data))
        proc = catmanip("plan", "--scene", scene, "--truth", "--placement", placement, cwd=tmp_path)
        one_line_error(proc, 2, placement, *names)


# ---------------------------------------------------------------------------------------- named paths


def test_segment_uses_the_camera_it_is_given_or_none(demo_frame, tmp_path):
    depth = demo_frame / "depth" / "000000.png"
    assert (demo_frame / "camera.json").is_file()  # another camera.json that must not be used instead
    for camera, why in [(tmp_path / "missing.json", "does not exist"), (tmp_path, "is a folder")]:
        one_line_error(
            catmanip("segment", depth, "--camera", camera, cwd=tmp_path), 2, "--camera", camera, why
        )
    missing = tmp_path / "depth" / "000000.png"
    one_line_error(catmanip("segment", missing, cwd=tmp_path), 2, "INPUT", missing, "does not exist")
    one_line_error(catmanip("segment", depth, "--color", missing, cwd=tmp_path), 2, missing, "does not exist")
