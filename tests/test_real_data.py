# SPDX-License-Identifier: BSD-3-Clause
"""The two real organized PCDs of ../shared/data/real segment into the objects a person sees there."""

from __future__ import annotations

import numpy as np

from catmanip.io import read_pcd
from catmanip.perception import SceneParams, observe_scene


def test_milk_scene_three_containers(milk_pcd):
    # A detergent bottle, a milk carton and a bleach bottle stand on a carpet in front of the camera;
    # a fourth container at the bottom edge is closer than the Kinect's 0.5 m range (no depth), and the
    # chair wheels and the far carpet beyond 1.4 m are outside the workspace.
    obs = observe_scene(read_pcd(milk_pcd), params=SceneParams(max_depth=1.4))
    assert len(obs.objects) == 3
    expected = {"detergent": (-0.22, 0.65), "milk": (-0.06, 0.77), "bleach": (0.17, 0.69)}  # (x, z) metres
    for name, (x, z) in expected.items():
        d = [np.hypot(o.centroid[0] - x, o.centroid[2] - z) for o in obs.objects]
        assert min(d) < 0.05, f"{name} not found"
    # The floor: normal toward the camera and "up" in the image (negative y).
    assert obs.plane.normal[1] < -0.7 and obs.plane.coefficients[3] > 0
    for o in obs.objects:
        assert o.min_height < 0.02  # standing on the floor
        assert 0.2 < o.max_height < 0.3  # 20-30 cm containers
        assert o.num_points > 8000
        assert o.crop is not None and o.crop.shape[2] == 3
    # The bleach bottle's handle is one object with the bottle.
    bleach = min(obs.objects, key=lambda o: abs(o.centroid[0] - 0.17))
    assert bleach.bbox[0] < 410 and bleach.bbox[2] > 490


def test_milk_scene_default_workspace_keeps_the_near_objects(milk_pcd):
    obs = observe_scene(read_pcd(milk_pcd))
    near = [o for o in obs.objects if o.centroid[2] < 1.4]
    assert len(near) == 3  # the far extras are all beyond the workspace limit of the test above
    assert obs.timings_ms["total"] > 0


def test_mug_scene_one_mug(mug_pcd):
    # Stereo depth: noisy and sparse; flying-pixel blobs along the rim are smaller than 300 points.
    obs = observe_scene(read_pcd(mug_pcd), params=SceneParams(min_points=300))
    assert len(obs.objects) == 1
    mug = obs.objects[0]
    np.testing.assert_allclose(mug.centroid, [0.064, 0.065, 0.755], atol=0.03)
    assert 0.08 < mug.max_height < 0.14
    assert 0.1 < mug.extents[0] < 0.16
