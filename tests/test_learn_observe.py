# SPDX-License-Identifier: BSD-3-Clause
"""A test scene's frames as the policies see them: the gripper found from its known pose and geometry (the
robot's own state), the held tool split from it, every other segment one object (checked against masks)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from catmanip.exceptions import InputError
from catmanip.io.images import RGBDFrame
from catmanip.io.recording import open_recording
from catmanip.learn.observe import observe_scene_records
from catmanip.sim.demos import write_item
from catmanip.sim.families import make_gripper


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scene") / "s"
    write_item("pour", "test", 3, 0, folder)
    return folder


def _setup(folder, frame):
    import cv2

    rec = open_recording(folder)
    truth = json.loads((folder / "truth.json").read_text())
    g = next(o for o in truth["objects"] if o["category"] == "gripper")
    boxes = [
        (b.vertices.min(axis=0), b.vertices.max(axis=0))
        for b in make_gripper("gripper", g["params"]).collision
    ]
    T_camera_gripper = np.linalg.inv(np.array(truth["camera"]["T_world_camera"])) @ np.array(
        truth["frames"][frame]["gripper"]
    )
    mask = cv2.imread(str(folder / "masks" / f"{frame:06d}.png"), cv2.IMREAD_UNCHANGED).reshape(-1)
    names = {o["mask_value"]: o["name"] for o in truth["objects"]}
    return rec.frame(frame), T_camera_gripper, boxes, mask, names, truth


@pytest.mark.parametrize("frame", [0, 1])
def test_records_of_a_test_scene(scene, frame) -> None:
    image, T, boxes, mask, names, truth = _setup(scene, frame)
    obs = observe_scene_records(image, T, boxes)
    owners = []
    for k, pix in enumerate(obs.pixels):
        v, c = np.unique(mask[pix], return_counts=True)
        top = int(np.argmax(c))
        owners.append(names.get(int(v[top])))
        share = c[top] / c.sum()
        if k == obs.hand:
            assert owners[-1] == "gripper" and share > 0.85
        else:
            assert share > 0.9, (k, dict(zip(v.tolist(), c.tolist(), strict=True)))
    assert obs.objects[obs.hand].is_hand and sum(o.is_hand for o in obs.objects) == 1
    assert len(set(owners)) == len(owners)  # one record an object
    for o in obs.objects:
        assert o.points.shape == (1024, 3) and o.crop.shape == (64, 64, 3)
        R = o.T_camera_object[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-6)
        assert np.linalg.det(R) > 0.999
    if frame == 1:  # the held tool is an object of its own, apart from the gripper
        assert truth["grasped"]["tool"] in owners


def test_bad_observations(scene) -> None:
    image, T, boxes, *_ = _setup(scene, 0)
    far = T.copy()
    far[:3, 3] += [5.0, 0.0, 0.0]
    with pytest.raises(InputError, match="gripper is not in view"):
        observe_scene_records(image, far, boxes)
    with pytest.raises(InputError, match="no colour"):
        observe_scene_records(RGBDFrame(depth=image.depth, intrinsics=image.intrinsics), T, boxes)
    with pytest.raises(InputError, match=r"\(4, 4\)"):
        observe_scene_records(image, np.full((4, 4), np.nan), boxes)


def test_the_held_brush_is_found_apart_from_the_gripper(tmp_path) -> None:
    folder = tmp_path / "paint"
    write_item("paint", "test", 3, 0, folder)
    image, T, boxes, mask, names, truth = _setup(folder, 1)
    obs = observe_scene_records(image, T, boxes)
    assert obs.held is not None
    v, c = np.unique(mask[obs.pixels[obs.held]], return_counts=True)
    assert names.get(int(v[np.argmax(c)])) == truth["grasped"]["tool"]
