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
    assert main(["demo", "--out", str(tmp_path / "demo"), "--seed", "1", "--objects", "4"]) == 0
    out = capsys.readouterr().out
    assert "4/4 objects found" in out
    data = json.loads((tmp_path / "demo" / "objects.json").read_text())
    assert len(data["objects"]) == 4
    for key in ("plane", "objects", "timings_ms"):
        assert key in data
    for name in ("depth/000000.png", "color/000000.png", "camera.json", "objects.png"):
        assert (tmp_path / "demo" / name).is_file()


def test_segment_depth_png_and_json_shape(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--objects", "3"]) == 0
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


@pytest.mark.parametrize("script", sorted((ROOT / "examples").glob("*.py")), ids=lambda p: p.name)
def test_examples_run(script, tmp_path):
    out = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, check=False, cwd=tmp_path, timeout=120
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "object" in out.stdout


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
