# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.labelling's core on a real simulated demonstration: the hand's grasp frame, the grasp, the
pairs and keyposes of a stacking demo against its truth, the truth-free rule, and bad demos."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from catmanip.exceptions import LabellingError
from catmanip.io.recording import open_recording
from catmanip.labelling import open_demo
from catmanip.labelling.hand import agent_grasp_frame
from catmanip.labelling.labeller import label_demo
from catmanip.labelling.quality import evaluate_demo
from catmanip.perception import depth_to_cloud, fit_plane
from catmanip.sim.demos import write_item


def _angle_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))


@pytest.fixture(scope="module")
def stack_demo(tmp_path_factory) -> Path:
    """One noisy stacking demonstration (seed 3, item 0), as catmanip generate writes it."""
    folder = tmp_path_factory.mktemp("demos") / "demo_0000"
    write_item("stack_small_on_large", "train", 3, 0, folder)
    return folder


@pytest.fixture(scope="module")
def stack_labels(stack_demo):
    return label_demo(stack_demo, task="stack_small_on_large", keep_pixels=True)


def test_hand_grasp_frame_matches_the_hands_model_frame(stack_demo):
    rec = open_recording(stack_demo)
    truth = rec.truth()
    frame = rec.frame(0)
    cloud = depth_to_cloud(frame.depth, frame.intrinsics)
    plane = fit_plane(cloud, max_iterations=1000)
    mask = rec.mask(0)
    hand = [o.name for o in truth.objects].index("hand")
    points = cloud[(mask == hand + 2) & np.isfinite(cloud).all(axis=2)]
    G = agent_grasp_frame(points, plane.normal)
    T_true = np.linalg.inv(rec.T_world_camera) @ truth.poses(0)["hand"]
    d = np.linalg.inv(T_true) @ G
    assert np.allclose(G[:3, :3].T @ G[:3, :3], np.eye(3), atol=1e-9)
    assert np.linalg.det(G[:3, :3]) == pytest.approx(1.0, abs=1e-9)
    assert np.linalg.norm(d[:3, 3]) < 0.01
    # the approach (+z) is exact up to the plane fit, the closing axis up to a half turn about it
    assert _angle_deg(d[:3, :3]) < 3.0 or abs(_angle_deg(d[:3, :3]) - 180.0) < 3.0
    assert float(G[:3, 2] @ T_true[:3, 2]) > np.cos(np.radians(2.0))


def test_stacking_demo_pairs_frames_and_keyposes(stack_labels, stack_demo):
    truth = open_recording(stack_demo).truth()
    labels = stack_labels
    assert labels.num_frames == truth.num_frames
    assert abs(labels.grasp_frame - truth.steps[0].key_frame) <= 1
    assert abs(labels.steps[1].key_frame - truth.steps[1].key_frame) <= 1
    s1, s2 = labels.steps
    assert s1.tool == s1.hand and s1.objects[s1.hand].is_hand
    assert s2.objects[s2.tool].track_id == s1.objects[s1.target].track_id  # the grasped object is the tool
    for step in labels.steps:
        assert sum(o.is_hand for o in step.objects) == 1
        for o in step.objects:
            assert o.points.shape == (1024, 3) and o.points.dtype == np.float32
            assert o.colors.shape == (1024, 3) and o.crop.shape == (64, 64, 3)
            R = o.T_camera_object[:3, :3]
            assert np.allclose(R.T @ R, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0.999
        R = step.T_target_tool[:3, :3]
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-6)
    quality = evaluate_demo(labels, open_demo(stack_demo))
    assert quality["pair_correct"] == [True, True]
    assert quality["track_objects"][s2.objects[s2.target].track_id] == "box_large"
    # the targets for a median demo: 1 cm and 5 degrees
    assert max(quality["keypose_error_mm"]) < 10.0
    assert max(quality["keypose_error_deg"]) < 5.0


def test_resting_objects_keep_their_frames(stack_labels):
    hand = next(t for t in stack_labels.tracks if t.is_hand)
    tool = stack_labels.steps[1].objects[stack_labels.steps[1].tool].track_id
    for t in stack_labels.tracks:
        if t.is_hand or t.track_id == tool:
            continue
        first = t.T_camera_track[t.first_frame]
        assert np.allclose(t.T_camera_track[t.first_frame :], first)  # no flip, no drift
    assert hand.visible[0]


def test_labels_do_not_read_truth_or_masks(stack_demo, stack_labels, tmp_path):
    copy = tmp_path / stack_demo.name
    shutil.copytree(stack_demo, copy)
    (copy / "truth.json").unlink()
    shutil.rmtree(copy / "masks")
    blind = label_demo(copy, task="stack_small_on_large")
    assert blind.grasp_frame == stack_labels.grasp_frame
    for a, b in zip(blind.steps, stack_labels.steps, strict=True):
        assert (a.frame, a.key_frame, a.tool, a.target, a.hand) == (
            b.frame,
            b.key_frame,
            b.tool,
            b.target,
            b.hand,
        )
        assert a.T_target_tool.tobytes() == b.T_target_tool.tobytes()
        assert len(a.objects) == len(b.objects)
        for x, y in zip(a.objects, b.objects, strict=True):
            for name in ("points", "colors", "crop", "T_camera_object", "extents"):
                assert getattr(x, name).tobytes() == getattr(y, name).tobytes()


def _demo_of_frames(src: Path, dst: Path, frames: list[int]) -> Path:
    (dst / "color").mkdir(parents=True)
    (dst / "depth").mkdir()
    shutil.copy(src / "camera.json", dst / "camera.json")
    for i, f in enumerate(frames):
        shutil.copy(src / "color" / f"{f:06d}.png", dst / "color" / f"{i:06d}.png")
        shutil.copy(src / "depth" / f"{f:06d}.png", dst / "depth" / f"{i:06d}.png")
    return dst


def test_a_demo_where_nothing_moves(stack_demo, tmp_path):
    demo = _demo_of_frames(stack_demo, tmp_path / "still", [0] * 6)
    with pytest.raises(LabellingError, match=r"demo 'still'.*no moving object"):
        label_demo(demo)


def test_a_demo_where_the_hand_never_grasps(stack_demo, tmp_path):
    demo = _demo_of_frames(stack_demo, tmp_path / "reach", list(range(10)))
    with pytest.raises(LabellingError, match=r"demo 'reach'.*never grasped"):
        label_demo(demo)


def test_too_few_frames_and_not_a_demo(stack_demo, tmp_path):
    demo = _demo_of_frames(stack_demo, tmp_path / "short", [0, 1])
    with pytest.raises(LabellingError, match=r"demo 'short'.*at least 3 frames"):
        label_demo(demo)
    (tmp_path / "empty").mkdir()
    with pytest.raises(LabellingError, match="empty"):
        label_demo(tmp_path / "empty")
