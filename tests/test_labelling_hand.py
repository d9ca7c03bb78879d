# SPDX-License-Identifier: BSD-3-Clause
"""The hand's grasp frame estimated from its points, and the same computation on the robot's gripper: the
grasp error the correspondence introduces (both agents rendered at the same grasp pose in MuJoCo)."""

from __future__ import annotations

import numpy as np
import pytest

from catmanip._geometry import look_at, pose
from catmanip.exceptions import LabellingError
from catmanip.io.camera import DEFAULT_INTRINSICS
from catmanip.labelling.hand import agent_grasp_frame, grasp_frame_with_axes
from catmanip.perception import depth_to_cloud, fit_plane
from catmanip.sim.families import make_gripper, make_hand
from catmanip.sim.world import World

#: The agents' rest pose in a demonstration: fingers down, above the table.
G = pose(np.diag([1.0, -1.0, -1.0]), np.array([0.05, 0.02, 0.20]))
EYES = [(0.6, -0.5, 0.7), (-0.5, -0.6, 0.6), (0.1, 0.7, 0.8)]


def _angle_mod_half_turn(R: np.ndarray) -> float:
    a = float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))
    flipped = R @ np.diag([-1.0, -1.0, 1.0])
    b = float(np.degrees(np.arccos(np.clip((np.trace(flipped) - 1.0) / 2.0, -1.0, 1.0))))
    return min(a, b)


def _estimate(model, eye) -> np.ndarray:
    T_world_camera = look_at(np.array(eye), np.array([0.0, 0.0, 0.05]))
    with World([model], [G], T_world_camera=T_world_camera) as world:
        out = world.render()
    cloud = depth_to_cloud(out.depth, DEFAULT_INTRINSICS)
    plane = fit_plane(cloud, max_iterations=500)
    points = cloud[(out.instance == 1) & np.isfinite(cloud).all(axis=2)]
    return np.linalg.inv(G) @ T_world_camera @ agent_grasp_frame(points, plane.normal)


@pytest.fixture(scope="module")
def offsets() -> dict[str, list[np.ndarray]]:
    """Each agent's estimated grasp frame in its true grasp frame, seen from three cameras."""
    return {
        "hand": [_estimate(make_hand(), eye) for eye in EYES],
        "gripper": [_estimate(make_gripper(), eye) for eye in EYES],
    }


def test_estimated_grasp_frames_are_rigid_and_aligned(offsets):
    for name, ds in offsets.items():
        for d in ds:
            R = d[:3, :3]
            assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0.999999
            assert _angle_mod_half_turn(R) < 1.0, name  # +z approach exact, +x closing up to a half turn
            assert np.linalg.norm(d[:2, 3]) < 0.003, name  # on the agent's axis within 3 mm


def test_hand_and_gripper_correspondence(offsets):
    """Measured: the hand's estimate lies 3-5 mm deeper than its grasp centre, the gripper's 11-14 mm
    short of its tool centre point (the fingertips it is measured from stand 0.4 finger lengths past a
    hand's grasp centre, 0.25 past a gripper's tcp). A keypose labelled on the hand and executed with the
    gripper's estimate therefore puts the gripper's tcp about 1.5 cm deeper along the approach than the
    hand's grasp centre, with no lateral or angular error to speak of."""
    hand = np.array([d[2, 3] for d in offsets["hand"]])
    gripper = np.array([d[2, 3] for d in offsets["gripper"]])
    assert np.all((hand > 0.0) & (hand < 0.008)), hand
    assert np.all((gripper < -0.008) & (gripper > -0.018)), gripper
    depth_error = float(np.median(hand) - np.median(gripper))
    assert 0.010 < depth_error < 0.022, depth_error


def test_bad_points():
    with pytest.raises(LabellingError, match="at least 30"):
        agent_grasp_frame(np.zeros((5, 3)), np.array([0.0, 0.0, 1.0]))
    with pytest.raises(LabellingError, match="no extent"):
        agent_grasp_frame(np.zeros((50, 3)), np.array([0.0, 0.0, 1.0]))
    with pytest.raises(LabellingError, match="at least 10"):
        grasp_frame_with_axes(np.zeros((3, 3)), np.eye(3))


def test_footprint_axis_is_the_scan_over_angles_to_the_bit():
    """All angles at once (one stacked product, percentiles along the points) give exactly what the scan
    angle by angle gives: the same floats, so the same first minimum (a labelled hand's axis must not move
    with how it is computed)."""
    from catmanip.labelling.hand import _footprint_axis

    def scan(flat, x0, z):
        y0 = np.cross(z, x0)
        uv = np.column_stack([flat @ x0, flat @ y0])
        best, best_area = 0.0, np.inf
        for a in np.radians(np.arange(-45.0, 45.0, 0.5)):
            c, s = np.cos(a), np.sin(a)
            lo, hi = np.percentile(uv @ np.array([[c, -s], [s, c]]), [1.0, 99.0], axis=0)
            ext = hi - lo
            if ext[0] * ext[1] < best_area:
                best_area, best = float(ext[0] * ext[1]), (a if ext[0] >= ext[1] else a + np.pi / 2)
        x = np.cos(best) * x0 + np.sin(best) * y0
        return x / np.linalg.norm(x)

    rng = np.random.default_rng(1)
    x0, z = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    clouds = [rng.normal(size=(int(rng.integers(40, 3000)), 3)) * [rng.uniform(0.005, 0.1), rng.uniform(0.005, 0.1), 0.01]
              for _ in range(60)]  # fmt: skip
    # nearly square footprints (a palm seen from above), where a rounding difference would flip the axis
    for k in range(20):
        u = rng.uniform(-0.03, 0.03, size=(2000, 2)) * [1.0, 1.0 + 1e-3 * k]
        clouds.append(np.column_stack([u, rng.normal(0, 0.002, 2000)]))
    for pts in clouds:
        assert np.array_equal(_footprint_axis(pts, x0, z), scan(pts, x0, z))
