# SPDX-License-Identifier: BSD-3-Clause
"""meshcat previews: a static HTML file of a segmented scene that headless Chromium draws."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import catmanip.perception as P
from catmanip import InputError
from catmanip.io import DEFAULT_INTRINSICS, read_color_png
from catmanip.testing import synthetic
from catmanip.viz import PALETTE, Preview, screenshot


@pytest.fixture
def observed_scene():
    scene = synthetic.default_scene(seed=3, num_objects=3)
    frame = synthetic.render(scene)
    cloud = P.depth_to_cloud(frame.depth, DEFAULT_INTRINSICS)
    T_world_camera = np.linalg.inv(scene.T_camera_table)
    return P.observe_scene(cloud), cloud, T_world_camera


def test_static_html_is_self_contained(observed_scene, tmp_path):
    obs, cloud, T_world_camera = observed_scene
    with Preview() as preview:
        preview.add_observation(obs, T_world_camera)
        preview.add_points("table", cloud.reshape(-1, 3)[::50], T_world_frame=T_world_camera)
        preview.add_keypose("keypose", T_world_camera @ obs.objects[0].T_camera_object)
        preview.add_path("path", np.array([[0, 0, 0.3], [0.1, 0.0, 0.35], [0.2, 0.1, 0.3]]))
        preview.set_camera(eye=(0.0, -0.9, 0.8), target=(0.0, 0.0, 0.0))
        assert preview.url().startswith("http://127.0.0.1:")
        html = preview.save_html(tmp_path / "scene.html").read_text()
    assert "<html" in html and len(html) > 100_000
    assert "https://" not in html and "http://" not in html.replace("http://www.w3.org", "")  # no network
    with Preview() as p, pytest.raises(InputError, match="pose"):
        p.add_frame("bad", np.eye(3))
    with Preview() as p, pytest.raises(InputError, match="path"):
        p.add_path("bad", np.zeros((1, 3)))


@pytest.mark.skipif(
    shutil.which("chromium") is None, reason="Chromium (Debian package chromium) is not installed"
)
def test_chromium_draws_the_objects(observed_scene, tmp_path):
    obs, _, T_world_camera = observed_scene
    with Preview() as preview:
        preview.add_observation(obs, T_world_camera, point_size=0.012)
        preview.set_camera(eye=(0.0, -0.6, 0.6), target=(0.0, 0.0, 0.0))
        preview.save_html(tmp_path / "scene.html")
    image = read_color_png(screenshot(tmp_path / "scene.html", tmp_path / "scene.png", width=640, height=480))
    assert image.shape == (480, 640, 3)
    for o in obs.objects:  # pixels close to each object's palette colour are on screen
        d = np.abs(image.astype(int) - PALETTE[o.id].astype(int)).sum(axis=2)
        assert (d < 60).sum() > 50, f"object {o.id} not drawn"
