# SPDX-License-Identifier: BSD-3-Clause
"""meshcat robot previews: the URDF visual geometry of the iiwa14, drawn, moved and animated."""

from __future__ import annotations

import base64
import re
import shutil

import numpy as np
import pytest

from catmanip import InputError
from catmanip.io import read_color_png
from catmanip.robot.trajectory import JointTrajectory
from catmanip.testing import color_mask, robot_link_color
from catmanip.viz import Preview, screenshot


def _payload(html: str) -> bytes:
    """The scene commands a static meshcat page carries (base64 msgpack data URIs), concatenated."""
    chunks = re.findall(r"base64,([A-Za-z0-9+/=]+)", html)
    return b"".join(base64.b64decode(c) for c in chunks)


def test_add_robot_static_html(iiwa, tmp_path):
    with Preview() as preview:
        preview.add_robot(iiwa, iiwa.q_home)
        preview.set_robot_configuration(iiwa, iiwa.q_home + 0.1)
        html = preview.save_html(tmp_path / "robot.html").read_text()
    data = _payload(html)
    assert b"iiwa_link_1_0" in data and b"iiwa_link_7" in data
    assert b"CylinderGeometry" in data and b"SphereGeometry" in data
    assert b"MeshLambertMaterial" in data


@pytest.mark.skipif(shutil.which("chromium") is None, reason="needs Chromium (apt-get install chromium)")
def test_robot_screenshot_shows_orange_links(iiwa, tmp_path):
    with Preview() as preview:
        preview.add_robot(iiwa, iiwa.q_home)
        preview.set_camera(eye=(1.8, -1.8, 1.2), target=(0.0, 0.0, 0.6))
        html = preview.save_html(tmp_path / "robot.html")
    png = screenshot(html, tmp_path / "robot.png", width=640, height=480)
    mask = color_mask(read_color_png(png), robot_link_color(iiwa.urdf_path))
    assert mask.sum() > 500, f"only {mask.sum()} orange pixels"
    ys, xs = np.nonzero(mask)
    h, w = mask.shape
    cx, cy = 0.5 * (xs.min() + xs.max()), 0.5 * (ys.min() + ys.max())
    assert 0.2 * w < cx < 0.8 * w and 0.2 * h < cy < 0.8 * h, (cx, cy, w, h)


def test_animate_trajectory(iiwa, tmp_path):
    t = np.linspace(0.0, 1.0, 11)
    q = iiwa.q_home + np.outer(t, np.full(7, 0.3))
    traj = JointTrajectory(t=t, q=q, qd=np.zeros_like(q), qdd=np.zeros_like(q))
    with Preview() as preview:
        preview.animate_trajectory(iiwa, traj, fps=10)
        html = preview.save_html(tmp_path / "anim.html").read_text()
        with pytest.raises(InputError, match="trajectory"):
            preview.animate_trajectory(iiwa, JointTrajectory(t=t, q=q[:, :3], qd=q[:, :3], qdd=q[:, :3]))
        with pytest.raises(InputError, match="fps"):
            preview.animate_trajectory(iiwa, traj, fps=0)
    data = _payload(html)
    assert b"set_animation" in data and b"animations" in data
    assert b"quaternion" in data and b"iiwa_link_7" in data


def test_bad_q_raises(iiwa):
    with Preview() as preview:
        with pytest.raises(InputError, match="shape"):
            preview.add_robot(iiwa, np.zeros(3))
        with pytest.raises(InputError, match="finite"):
            preview.add_robot(iiwa, np.full(7, np.nan))
        with pytest.raises(InputError, match="add_robot"):
            preview.set_robot_configuration(iiwa, iiwa.q_home, name="nobody")
        preview.add_robot(iiwa, iiwa.q_home)
        with pytest.raises(InputError, match="shape"):
            preview.set_robot_configuration(iiwa, np.zeros(8))
        with pytest.raises(InputError, match="pose"):
            preview.add_robot(iiwa, iiwa.q_home, name="other", T_world_base=np.eye(3))
