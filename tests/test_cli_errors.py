# SPDX-License-Identifier: BSD-3-Clause
"""User errors on the command line: one line on stderr naming the option or path and what to do, exit 2 for
a usage or input error, 1 for a failure, 130 after Ctrl-C, no traceback (unless ``--debug``), and nothing
written when the command refuses before it starts."""

from __future__ import annotations

import argparse
import ast
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from catmanip.cli import build_parser, main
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
        one_line_error(catmanip("frame-demo", "--out", out, cwd=tmp_path), 2, "--out", where)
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
    assert main(["frame-demo", "--out", str(out), "--objects", "2"]) in (0, 1)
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


# ------------------------------------------------------------------------ options checked before work


PLAN_OPTIONS = [
    (["--planner", "Foo"], ["--planner", "'Foo'", "RRTConnect"]),
    (["--timeout", "0"], ["--timeout", "0"]),
    (["--timeout", "-1"], ["--timeout", "-1"]),
    (["--timeout", "nan"], ["--timeout", "nan"]),
    (["--timeout", "inf"], ["--timeout", "inf"]),
    (["--seed", "-1"], ["--seed", "-1"]),
    (["--seed", str(2**32)], ["--seed", str(2**32)]),
    (["--frame", "2"], ["--frame", "0..1", "2 frames"]),
    (["--frame", "-1"], ["--frame", "-1"]),
]


@pytest.mark.parametrize(("args", "names"), PLAN_OPTIONS, ids=[" ".join(a) for a, _ in PLAN_OPTIONS])
def test_plan_options_are_checked_before_work(scene, tmp_path, args, names):
    proc = catmanip("plan", "--scene", scene, "--truth", *args, "--json", tmp_path / "t.json", cwd=tmp_path)
    one_line_error(proc, 2, *names)
    assert not (tmp_path / "t.json").exists()


def test_plan_robot_and_placement_must_agree(scene, tmp_path):
    from catmanip.robot import RobotPlacement

    placement = RobotPlacement(robot="panda").to_json(tmp_path / "placement.json")
    proc = catmanip(
        "plan", "--scene", scene, "--truth", "--robot", "iiwa14", "--placement", placement, cwd=tmp_path
    )
    one_line_error(proc, 2, "--robot iiwa14", "--placement", placement, "'panda'")
    proc = catmanip("plan", "--scene", scene, "--truth", "--placement", tmp_path / "none.json", cwd=tmp_path)
    one_line_error(proc, 2, "--placement", tmp_path / "none.json", "does not exist")
    one_line_error(
        catmanip("plan", "--scene", tmp_path / "none", "--truth", cwd=tmp_path), 2, "--scene", "none"
    )
    no_camera = tmp_path / "no_camera"
    shutil.copytree(scene, no_camera)
    (no_camera / "camera.json").unlink()
    line = one_line_error(
        catmanip("plan", "--scene", no_camera, "--truth", cwd=tmp_path), 2, "--scene", "camera.json"
    )
    assert "--camera" not in line  # plan has no --camera


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("--threshold", "nan"),
        ("--threshold", "0"),
        ("--tolerance", "inf"),
        ("--tolerance", "-0.01"),
        ("--min-points", "0"),
        ("--min-points", "-3"),
        ("--max-depth", "nan"),
        ("--max-depth", "-1"),
        ("--seed", "-1"),
        ("--seed", str(2**32)),
    ],
)
def test_segmentation_numbers_are_checked_before_work(demo_frame, tmp_path, option, value):
    depth = demo_frame / "depth" / "000000.png"
    out = tmp_path / "out.json"
    one_line_error(catmanip("segment", depth, option, value, "--json", out, cwd=tmp_path), 2, option, value)
    one_line_error(
        catmanip("frame-demo", "--out", tmp_path / "demo", option, value, cwd=tmp_path), 2, option, value
    )
    assert not out.exists() and not (tmp_path / "demo").exists()


def test_demo_and_segment_options(demo_frame, tmp_path):
    for n in ("-1", "40"):
        one_line_error(
            catmanip("frame-demo", "--out", tmp_path / "d", "--objects", n, cwd=tmp_path), 2, "--objects", n
        )
    assert not (tmp_path / "d").exists()
    depth = demo_frame / "depth" / "000000.png"
    overlay = tmp_path / "overlay.xyz"
    one_line_error(catmanip("segment", depth, "--overlay", overlay, cwd=tmp_path), 2, "--overlay", overlay)


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("--count", "0"),
        ("--count", "nan"),
        ("--workers", "0"),
        ("--workers", "-2"),
        ("--distractors", "9"),
        ("--distractors", "-1"),
        ("--same-category", "5"),
        ("--same-category", "-1"),
        ("--seed", "-1"),
        ("--seed", "1.5"),
    ],
)
def test_generate_numbers_are_checked_before_anything_is_made(tmp_path, option, value):
    args = {"--task": "paint", "--split": "test", "--count": "1", "--out": str(tmp_path / "g")} | {
        option: value
    }
    proc = catmanip("generate", *[x for kv in args.items() for x in kv], "--quiet", cwd=tmp_path)
    one_line_error(proc, 2, option, value)
    assert not (tmp_path / "g").exists()


def test_generate_refuses_objects_json_with_booleans_or_strings(tmp_path):
    mesh = tmp_path / "cube.obj"
    corners = [(x, y, z) for x in (0, 0.05) for y in (0, 0.05) for z in (0, 0.05)]
    faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
    mesh.write_text(
        "".join(f"v {x} {y} {z}\n" for x, y, z in corners)
        + "".join(f"f {a} {b} {c} {d}\n" for a, b, c, d in faces)
    )
    spec = tmp_path / "OBJECTS.json"
    generate = [
        "generate",
        "--task",
        "pour",
        "--split",
        "test",
        "--count",
        "1",
        "--quiet",
        "--out",
        tmp_path / "g",
    ]
    for entry, names in [
        ({"path": "cube.obj", "category": "box", "scale": "1"}, ["'scale'", "'1'"]),
        ({"path": "cube.obj", "category": "box", "scale": True}, ["'scale'", "True"]),
        ({"path": "cube.obj", "category": "box", "color": [255, 0, True]}, ["'color'"]),
        ({"path": "cube.obj", "category": 7}, ["'category'"]),
        (
            {"path": "cube.obj", "category": "box", "scale": 0.01},
            ["cube.obj", "at least 1 cm", "[0.5, 0.5, 0.5] mm"],
        ),
    ]:
        spec.write_text(json.dumps([entry]))
        one_line_error(catmanip(*generate, "--objects", spec, cwd=tmp_path), 2, spec, *names)
    assert not (tmp_path / "g").exists()


# ------------------------------------------------------------------- messages name options that exist

#: The commands that can raise the messages of a module naming command-line options. A library module not
#: listed here must not name options (the Python API has none), and a message that names another command
#: (``catmanip generate --split test``) is checked against that command.
MESSAGE_COMMANDS = {
    "cli/__init__.py": (
        "segment",
        "generate",
        "plan",
        "run",
        "demo",
        "frame-demo",
        "label",
        "train",
        "evaluate",
        "study",
    ),
    "cli/common.py": ("segment", "frame-demo"),  # the segmentation options and the outputs of both
    "cli/segment.py": ("segment",),
    "cli/generate.py": ("generate",),
    "cli/plan.py": ("plan",),
    "cli/demo.py": ("demo",),
    "cli/frame_demo.py": ("frame-demo",),
    "cli/run.py": ("run",),
    "cli/label.py": ("label",),
    "cli/train.py": ("train",),
    "cli/evaluate.py": ("evaluate",),
    "cli/study.py": ("study",),
    "sim/generate.py": ("generate",),  # the engine of catmanip generate, whose options it checks
    "sim/demos.py": ("generate",),  # write_item, reached from generate only
    # --overwrite: OutputFolder.check_writable, used by all that write a folder in place
    "io/outputs.py": ("generate", "frame-demo", "label"),
    "labelling/batch.py": ("label",),  # the engine of catmanip label
}
_OPTION = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")
_COMMAND = re.compile(r"\bcatmanip (segment|generate|plan|run|frame-demo|demo|label|train|evaluate|study)\b")


def _messages(tree: ast.AST) -> list[ast.Constant]:
    """String constants of messages: in a raise statement, a print call, or an option name passed to a call."""
    found: list[ast.Constant] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Raise) and node.exc is not None:
            found += [
                n for n in ast.walk(node.exc) if isinstance(n, ast.Constant) and isinstance(n.value, str)
            ]
        elif isinstance(node, ast.Call):
            if isinstance(node.func, ast.Name) and node.func.id == "print":
                found += [
                    n for n in ast.walk(node) if isinstance(n, ast.Constant) and isinstance(n.value, str)
                ]
            else:
                found += [
                    a
                    for a in [*node.args, *(k.value for k in node.keywords)]
                    if isinstance(a, ast.Constant) and isinstance(a.value, str) and _OPTION.fullmatch(a.value)
                ]
    return found


def test_messages_name_only_options_their_command_has():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    options = {name: set(p._option_string_actions) for name, p in sub.choices.items()}
    package = Path(main.__code__.co_filename).parents[1]  # the catmanip package
    problems, checked = [], 0
    for path in sorted(package.rglob("*.py")):
        module = path.relative_to(package).as_posix()
        for node in _messages(ast.parse(path.read_text())):
            for match in _OPTION.finditer(node.value):
                before = node.value[: match.start()]
                if "pip install" in before:  # another program's option
                    continue
                named = _COMMAND.findall(before)
                commands = named[-1:] or MESSAGE_COMMANDS.get(module)
                where = f"{module}:{node.lineno}: {match.group()}"
                if commands is None:
                    problems.append(f"{where}: a library message names a command-line option")
                    continue
                checked += 1
                problems += [
                    f"{where}: catmanip {c} has no such option"
                    for c in commands
                    if match.group() not in options[c]
                ]
    assert not problems, "\n".join(problems)
    assert checked > 30  # the scan sees the messages


def test_the_message_scan_finds_what_it_should():
    bad = ast.parse(
        'raise InputError("pass --camera camera.json")\nprint("see --overwrite", file=sys.stderr)\n'
    )
    assert [n.value for n in _messages(bad)] == ["pass --camera camera.json", "see --overwrite"]
    assert [n.value for n in _messages(ast.parse('check_file_target(p, "--json")\nrun(["--headless"])'))] == [
        "--json"
    ]
