# SPDX-License-Identifier: BSD-3-Clause
"""The command line (`catmanip`, `python -m catmanip`) and the examples."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from catmanip.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_demo_writes_frame_and_finds_all_objects(tmp_path, capsys):
    assert main(["frame-demo", "--out", str(tmp_path / "demo"), "--seed", "1", "--objects", "4"]) == 0
    out = capsys.readouterr().out
    assert "4/4 objects found" in out
    data = json.loads((tmp_path / "demo" / "objects.json").read_text())
    assert len(data["objects"]) == 4
    for key in ("plane", "objects", "timings_ms"):
        assert key in data
    for name in ("depth/000000.png", "color/000000.png", "camera.json", "objects.png"):
        assert (tmp_path / "demo" / name).is_file()


def test_segment_depth_png_and_json_shape(tmp_path, capsys):
    assert main(["frame-demo", "--out", str(tmp_path), "--objects", "3"]) == 0
    capsys.readouterr()
    out_json = tmp_path / "seg.json"
    code = main(
        [
            "segment",
            str(tmp_path / "depth" / "000000.png"),
            "--color",
            str(tmp_path / "color" / "000000.png"),
            "--camera",
            str(tmp_path / "camera.json"),
            "--json",
            str(out_json),
        ]
    )
    assert code == 0
    table = capsys.readouterr().out
    assert table.splitlines()[0].split()[:2] == ["id", "points"]
    data = json.loads(out_json.read_text())
    assert len(data["plane"]) == 4 and len(data["objects"]) == 3
    o = data["objects"][0]
    assert {"id", "num_points", "centroid", "T_camera_object", "extents"} <= set(o)
    T = np.array(o["T_camera_object"])
    assert T.shape == (4, 4) and np.allclose(T[3], [0, 0, 0, 1])
    np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-9)
    assert data["timings_ms"]["total"] > 0


def test_segment_real_pcd(milk_pcd, tmp_path, capsys):
    args = ["segment", str(milk_pcd), "--max-depth", "1.4", "--json", str(tmp_path / "m.json")]
    assert main([*args, "--overlay", str(tmp_path / "m.png")]) == 0
    assert "3 objects" in capsys.readouterr().out
    from catmanip.io import read_color_png

    overlay = read_color_png(tmp_path / "m.png")
    assert overlay.shape == (480, 640, 3)
    assert len(json.loads((tmp_path / "m.json").read_text())["objects"]) == 3


def test_cli_errors_are_clear(tmp_path, capsys):
    assert main(["segment", str(tmp_path / "missing.pcd")]) == 2
    assert "does not exist" in capsys.readouterr().err
    (tmp_path / "depth.png").write_bytes(b"")
    assert main(["segment", str(tmp_path / "depth.png")]) == 2
    assert "--camera" in capsys.readouterr().err
    assert main(["segment", str(tmp_path / "x.ply")]) == 2
    assert "expected an organized .pcd" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["nonsense"])


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["segment", "x.png", "--json="], "argument --json: expected a value, got an empty string"),
        (["segment", "x.png", "--camera", " "], "argument --camera: expected a value, got an empty string"),
        (["segment", ""], "argument INPUT: expected a value, got an empty string"),
        (["plan", "--scene=", "--truth"], "argument --scene: expected a value, got an empty string"),
        (["frame-demo", "--out="], "argument --out: expected a value, got an empty string"),
        (["segment", "x.pcd", "--seed=--"], "argument --seed: expected one argument"),
        (["frame-demo", "--min-points=--"], "argument --min-points: expected one argument"),
    ],
)
def test_empty_values_and_a_lone_double_dash_are_refused(tmp_path, monkeypatch, capsys, args, expected):
    """An empty value names nothing (it was read as 'not given', or as the current folder) and a value '--'
    reached the command unconverted as [] (Python 3.11's argparse drops it): both are usage errors."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(args)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and expected in err
    assert not any(tmp_path.iterdir())


def test_python_dash_m_and_catmanip_segment_tool(milk_pcd, tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "catmanip", "segment", str(milk_pcd), "--max-depth", "1.4"],
        capture_output=True,
        text=True,
        check=False,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    assert "3 objects" in out.stdout


EXAMPLES = ROOT / "examples"


def _run_example(name: str, *args: Path, cwd: Path) -> list[str]:
    """Runs ``examples/<name>`` as a user would and returns its printed lines."""
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *map(str, args)],
        capture_output=True,
        text=True,
        check=False,
        cwd=cwd,
        timeout=120,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout.splitlines()


def _printed_array(text: str) -> np.ndarray:
    """The numbers of a printed numpy vector such as ``[ 0.006 -0.822 -0.57   0.464]``."""
    return np.array(text.strip("[]").split(), float)


def test_every_example_is_checked():
    checked = {
        "closed_loop.py",
        "label_demo.py",
        "plan_and_execute.py",
        "segment_real_pcd.py",
        "simulated_demonstration.py",
        "synthetic_frame_to_objects.py",
        "train_and_evaluate.py",
    }
    assert {p.name for p in EXAMPLES.glob("*.py")} == checked  # a new example needs its own test below


def test_example_synthetic_frame_to_objects(tmp_path):
    from catmanip.io import DEFAULT_INTRINSICS, read_camera_json, read_depth_png, read_rgbd
    from catmanip.perception import observe_scene
    from catmanip.testing import synthetic

    out = tmp_path / "out"
    lines = _run_example("synthetic_frame_to_objects.py", out, cwd=tmp_path)
    # The written frame is the example's scene (seed 3, four objects) rendered with its noise, in mm.
    scene = synthetic.default_scene(seed=3, num_objects=4)
    frame = synthetic.render(scene, noise_std=0.002, seed=3)
    depth = read_depth_png(out / "depth" / "000000.png")
    np.testing.assert_array_equal(depth, np.round(frame.depth * 1000).astype(np.uint16))
    intrinsics, T_world_camera = read_camera_json(out / "camera.json")
    assert intrinsics == DEFAULT_INTRINSICS
    np.testing.assert_allclose(T_world_camera, np.linalg.inv(scene.T_camera_table), atol=1e-12)
    # What it prints is what the frame read back gives.
    obs = observe_scene(
        read_rgbd(out / "depth" / "000000.png", out / "camera.json", out / "color" / "000000.png")
    )
    assert len(obs.objects) == 4
    assert lines[0].startswith("4 of 4 objects found in ")
    assert len(lines) == 1 + len(obs.objects)
    for line, o in zip(lines[1:], obs.objects, strict=True):
        head, extents, rest = line.replace("extents [", "|").replace("] m, ", "|").split("|")
        assert head.strip() == f"object {o.id}:"
        np.testing.assert_allclose(_printed_array(extents), o.extents, atol=5e-4)
        assert rest == f"crop {o.crop.shape}, resampled to (512, 3)"


def test_example_segment_real_pcd(milk_pcd, tmp_path):
    from catmanip.io import read_pcd
    from catmanip.perception import SceneParams, observe_scene

    lines = _run_example("segment_real_pcd.py", milk_pcd, cwd=tmp_path)
    obs = observe_scene(read_pcd(milk_pcd), params=SceneParams(max_depth=1.4))
    assert len(obs.objects) == 3  # the milk carton and the two bottles
    name, plane, rest = lines[0].replace(": plane [", "|").replace("], ", "|").split("|")
    assert name == milk_pcd.name and rest.startswith("3 objects, ")
    np.testing.assert_allclose(_printed_array(plane), obs.plane.coefficients, atol=5e-4)
    assert len(lines) == 4
    for line, o in zip(lines[1:], obs.objects, strict=True):
        fields = line.replace("centroid [", "|").replace("], height ", "|").replace(" m, main axis [", "|")
        head, centroid, height, axis = fields.rstrip("]").split("|")
        assert head.strip() == f"object {o.id}: {o.num_points} points,"
        np.testing.assert_allclose(_printed_array(centroid), o.centroid, atol=5e-4)
        assert abs(float(height) - o.max_height) <= 5e-4
        np.testing.assert_allclose(_printed_array(axis), o.T_camera_object[:3, 0], atol=5e-3)


def test_example_simulated_demonstration(tmp_path):
    from catmanip.io import open_recording
    from catmanip.perception import observe_scene

    out = tmp_path / "out"
    lines = _run_example("simulated_demonstration.py", out, cwd=tmp_path)
    rec = open_recording(out / "demo_0000")
    truth = rec.truth()
    assert rec.num_frames > 1
    assert len(list((out / "demo_0000" / "depth").glob("*.png"))) == rec.num_frames
    assert len(list((out / "demo_0000" / "color").glob("*.png"))) == rec.num_frames
    found = len(observe_scene(rec.frame(0)).objects)
    assert found == len(truth.objects)
    assert lines[0] == f"pour demonstration: {rec.num_frames} frames, task criterion met: True"
    assert lines[1] == f"frame 0: {found} objects segmented, {len(truth.objects)} in the scene"
    # The pour: the hand takes the bottle, then the bottle is brought over the cup.
    assert [(s.tool, s.target) for s in truth.steps] == [("hand", "bottle"), ("bottle", "cup")]
    assert lines[2:] == [
        f"  step {s.step}: tool {s.tool} -> target {s.target} at frame {s.key_frame}" for s in truth.steps
    ]


def test_example_plan_and_execute(tmp_path):
    from catmanip.io import open_recording
    from catmanip.robot import JointTrajectory

    out = tmp_path / "out"
    lines = _run_example("plan_and_execute.py", out, cwd=tmp_path)
    truth = open_recording(out / "scene").truth()
    step = truth.steps[-1]  # the smallest box onto the largest
    assert lines[0].endswith(f" objects observed; moving {step.tool} onto {step.target}")
    assert int(lines[0].split()[0]) == len(truth.objects)
    segments = [line.split(":")[0].strip() for line in lines[1:9]]
    assert segments == ["pre-grasp", "approach", "close", "lift", "carry", "place", "open", "retreat"]
    printed_duration = sum(float(line.split(":")[1].split()[0]) for line in lines[1:9])
    trajectory = JointTrajectory.from_json(out / "trajectory.json")
    assert abs(trajectory.duration - printed_duration) <= 8 * 0.005  # each printed to 10 ms
    assert lines[9].startswith(f"executed: grasped object {step.tool}, success True ")
    assert lines[10] == f"wrote {out / 'trajectory.json'} and {out / 'plan.html'}"
    assert "<html" in (out / "plan.html").read_text()[:2000].lower()


@pytest.mark.slow
def test_example_label_demo(tmp_path):
    from catmanip.io.recording import open_recording
    from catmanip.labelling.labeller import label_demo

    lines = _run_example("label_demo.py", tmp_path / "out", cwd=tmp_path)
    labels = label_demo(tmp_path / "out" / "demo", task="pour")
    truth = open_recording(tmp_path / "out" / "demo").truth()
    assert lines[0] == f"demo: {labels.num_frames} frames, grasp at frame {labels.grasp_frame}"
    assert lines[1].startswith("step 1: hand -> object ") and lines[1].endswith("truth: hand -> bottle")
    assert lines[2].endswith(f"truth: {truth.steps[1].tool} -> {truth.steps[1].target}")


@pytest.mark.slow
def test_example_train_and_evaluate(tmp_path):
    import re

    lines = _run_example("train_and_evaluate.py", tmp_path / "out", "3", "2", cwd=tmp_path)
    assert lines[0].startswith("trained on 3 demos (6 labelled steps): proposed.pt")
    m = re.fullmatch(r"2 test scenes: pair accuracy step 1 (\S+), step 2 (\S+); task success (\S+)", lines[1])
    assert m and all(float(v) in (0.0, 0.5, 1.0) for v in m.groups())
    assert (tmp_path / "out" / "proposed.pt").is_file()


@pytest.mark.slow
def test_example_closed_loop(tmp_path):
    from catmanip.closed_loop import FAILURES, STAGES

    lines = [
        ln for ln in _run_example("closed_loop.py", tmp_path / "out", cwd=tmp_path) if not ln.startswith("[")
    ]
    verdict = lines[0]
    assert verdict.startswith("scene_0000: SUCCESS") or any(f"FAILURE ({r})" in verdict for r in FAILURES)
    stages = [part.split()[0] for part in lines[1].removeprefix("stages: ").split(", ")]
    assert stages == list(STAGES[: len(stages)]) and len(stages) >= 3


def test_cpp_tool_writes_the_same_json(milk_pcd, tmp_path):
    tool = ROOT / "build" / "cpp" / "catmanip-segment"
    if not tool.is_file():
        pytest.skip("the standalone C++ build (scripts/test.sh builds build/cpp first) is absent")
    cpp_json, py_json = tmp_path / "cpp.json", tmp_path / "py.json"
    out = subprocess.run(
        [str(tool), str(milk_pcd), "--max-depth", "1.4", "--json", str(cpp_json)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert main(["segment", str(milk_pcd), "--max-depth", "1.4", "--json", str(py_json)]) == 0
    a, b = json.loads(cpp_json.read_text()), json.loads(py_json.read_text())
    np.testing.assert_allclose(a["plane"], b["plane"], atol=1e-6)
    assert len(a["objects"]) == len(b["objects"]) == 3
    for oa, ob in zip(a["objects"], b["objects"], strict=True):
        assert oa["num_points"] == ob["num_points"]
        np.testing.assert_allclose(oa["T_camera_object"], ob["T_camera_object"], atol=1e-6)
        np.testing.assert_allclose(oa["extents"], ob["extents"], atol=1e-6)
    bad = subprocess.run([str(tool), str(tmp_path / "none.pcd")], capture_output=True, text=True, check=False)
    assert bad.returncode == 1 and "does not exist" in bad.stderr


def test_generate_command(tmp_path, capsys):
    args = [
        "generate",
        "--task",
        "paint",
        "--split",
        "test",
        "--count",
        "2",
        "--seed",
        "1",
        "--out",
        str(tmp_path / "g"),
        "--quiet",
    ]
    assert main(args) == 0
    assert "2/2 written, 0 failed" in capsys.readouterr().out
    assert sorted(p.name for p in (tmp_path / "g").iterdir()) == ["index.json", "scene_0000", "scene_0001"]
    assert main(args) == 2
    assert "already holds data" in capsys.readouterr().err
    assert main([*args, "--overwrite"]) == 0
    with pytest.raises(SystemExit):
        main(
            ["generate", "--task", "juggle", "--split", "test", "--count", "1", "--out", str(tmp_path / "h")]
        )
    assert (
        main(["generate", "--task", "pour", "--split", "test", "--count", "0", "--out", str(tmp_path / "h")])
        == 2
    )
    assert "--count" in capsys.readouterr().err
