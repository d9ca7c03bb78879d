# SPDX-License-Identifier: BSD-3-Clause
"""``catmanip plan``: trajectory files, simulated execution, the meshcat preview seen in headless Chromium."""

from __future__ import annotations

import csv
import json
import re
import shutil

import numpy as np
import pytest

from catmanip.cli import main
from catmanip.io import read_color_png
from catmanip.io.outputs import LOCK_NAME, read_marker
from catmanip.io.recording import open_recording
from catmanip.robot import load_iiwa14
from catmanip.sim.demos import write_item
from catmanip.testing import color_mask, robot_link_color


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    path = tmp_path_factory.mktemp("plan") / "scene"
    write_item("stack_large_on_small", "test", 4, 0, path)
    return path


@pytest.fixture(scope="module")
def planned(scene, tmp_path_factory):
    out = tmp_path_factory.mktemp("plan_out")
    argv = ["plan", "--scene", str(scene), "--truth", "--json", str(out / "traj.json"), "--csv"]
    argv += [str(out / "traj.csv"), "--html", str(out / "plan.html"), "--record", str(out / "run")]
    return main(argv), out


def test_plan_writes_trajectory_files(planned, capsys):
    rc, out = planned
    assert rc == 0
    robot = load_iiwa14()
    data = json.loads((out / "traj.json").read_text())
    assert set(data) == {"joint_names", "t", "q", "qd", "qdd", "gripper"}
    assert data["joint_names"] == list(robot.joint_names)
    t = np.array(data["t"])
    q = np.array(data["q"])
    assert q.shape == (len(t), 7) and np.array(data["qd"]).shape == q.shape
    assert np.all(np.diff(t) > 0) and np.diff(t).max() <= 0.02
    assert np.all((q >= robot.q_min) & (q <= robot.q_max))
    g = np.array(data["gripper"])
    assert g[0] == 0 and g.max() == 1 and g[-1] == 0  # grasps, releases
    with (out / "traj.csv").open() as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "time_from_start" and rows[0][1:8] == list(robot.joint_names)
    assert rows[0][-1] == "gripper" and len(rows) == len(t) + 1
    # the execution was recorded in the demo format and met the criterion
    rec = open_recording(out / "run")
    assert rec.num_frames >= 0.9 * t[-1] / 0.1 and rec.T_world_camera is not None
    marker = read_marker(out / "run")  # a folder catmanip wrote, with the command that wrote it
    assert (
        marker is not None
        and marker["kind"] == "recording"
        and marker["arguments"]["record"] == str(out / "run")
    )
    assert not (out / "run.partial").exists() and not (out / "run" / LOCK_NAME).exists()


def test_plan_prints_segments_and_success(scene, tmp_path, capsys):
    assert main(["plan", "--scene", str(scene), "--truth", "--execute", "--robot", "panda"]) == 0
    text = capsys.readouterr().out
    for name in ("pre-grasp", "approach", "close", "lift", "carry", "place", "open", "retreat"):
        assert f"{name}:" in text
    assert "panda: box_large -> box_small" in text and "SUCCESS" in text
    assert "simulation: grasped box_large (held, moved" in text  # the physical gripper's grasp
    assert main(["plan", "--scene", str(scene), "--truth", "--execute", "--grasp", "weld"]) == 0
    text = capsys.readouterr().out
    assert "simulation: grasped box_large;" in text and "SUCCESS" in text


def test_plan_errors(scene, tmp_path, capsys):
    assert main(["plan", "--scene", str(scene), "--model", str(tmp_path / "m.pt")]) == 2
    err = capsys.readouterr().err
    assert "--model: checkpoint" in err and "does not exist; train one with catmanip train" in err
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    assert main(["plan", "--scene", str(scene), "--model", str(tmp_path / "bad.pt")]) == 2
    assert "truncated or not a catmanip checkpoint" in capsys.readouterr().err
    assert main(["plan", "--scene", str(tmp_path / "nowhere"), "--truth"]) == 2
    assert "does not exist" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("[1, 2")
    assert main(["plan", "--scene", str(scene), "--truth", "--placement", str(tmp_path / "bad.json")]) == 2
    assert "bad.json" in capsys.readouterr().err


@pytest.mark.skipif(shutil.which("chromium") is None, reason="needs Chromium (apt-get install chromium)")
def test_plan_preview_shows_the_robot_and_the_objects(planned, tmp_path):
    from catmanip.viz import screenshot

    _, out = planned
    html = (out / "plan.html").read_text()
    assert not re.search(r"(src|href)\s*=\s*[\"']https?://", html)  # self-contained: nothing fetched
    png = screenshot(out / "plan.html", tmp_path / "plan.png", width=800, height=600, wait_ms=1000)
    robot_px = color_mask(read_color_png(png), robot_link_color(load_iiwa14().urdf_path))
    assert robot_px.sum() > 800, f"only {robot_px.sum()} robot-coloured pixels"
    ys, xs = np.nonzero(robot_px)
    h, w = robot_px.shape
    assert 0.15 * w < xs.mean() < 0.85 * w and 0.1 * h < ys.mean() < 0.85 * h


def test_plan_live_preview_serves_until_enter(scene):
    import subprocess
    import sys
    import urllib.request

    proc = subprocess.Popen(
        [sys.executable, "-m", "catmanip", "plan", "--scene", str(scene), "--truth", "--live"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        url = None
        for line in proc.stdout:  # type: ignore[union-attr]
            if line.startswith("live preview at "):
                url = line.split()[3]
                break
        assert url is not None and url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=10) as page:  # the local meshcat server answers
            assert page.status == 200 and b"<html" in page.read().lower()
        proc.communicate("\n", timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0
