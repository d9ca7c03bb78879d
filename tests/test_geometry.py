# SPDX-License-Identifier: BSD-3-Clause
"""catmanip._geometry: known answers and invariants of the shared pose helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from catmanip._geometry import (
    interpolate_pose,
    look_at,
    pose,
    rot_z,
    rotation_about,
    rotation_angle,
    translated,
)
from catmanip.exceptions import InputError


def test_rotation_about_known_answers_and_invariants():
    assert np.allclose(rotation_about(np.array([0.0, 0.0, 2.0]), 0.3), rot_z(0.3))
    R = rotation_about(np.array([1.0, 2.0, -0.5]), 1.1)
    assert np.allclose(R.T @ R, np.eye(3)) and math.isclose(np.linalg.det(R), 1.0)
    assert math.isclose(rotation_angle(R), 1.1)
    assert np.allclose(R @ np.array([1.0, 2.0, -0.5]), [1.0, 2.0, -0.5])  # the axis is fixed


def test_interpolate_pose_ends_middle_and_half_turn():
    A = pose(rot_z(0.2), np.array([0.1, 0.0, 0.3]))
    B = pose(rotation_about(np.array([1.0, 1.0, 0.0]), 0.9) @ rot_z(0.2), np.array([0.5, -0.2, 0.1]))
    assert np.allclose(interpolate_pose(A, B, 0.0), A) and np.allclose(interpolate_pose(A, B, 1.0), B)
    M = interpolate_pose(A, B, 0.5)
    assert np.allclose(M[:3, 3], [0.3, -0.1, 0.2])
    assert math.isclose(rotation_angle(A[:3, :3].T @ M[:3, :3]), 0.45, abs_tol=1e-9)
    C = pose(rot_z(math.pi), np.zeros(3))  # 180 degrees: the axis comes from the eigenvector
    H = interpolate_pose(np.eye(4), C, 0.5)
    assert math.isclose(rotation_angle(H[:3, :3]), math.pi / 2, abs_tol=1e-9)
    assert np.allclose(translated(A, np.array([0.0, 0.0, 0.1]))[:3, 3], [0.1, 0.0, 0.4])


def test_look_at_is_rigid_and_points_at_target():
    eye = np.array([0.1, -0.7, 0.6])
    target = np.array([0.05, 0.02, 0.0])
    T_world_camera = look_at(eye, target)
    assert T_world_camera.shape == (4, 4) and T_world_camera.dtype == np.float64
    np.testing.assert_allclose(T_world_camera[:3, 3], eye, atol=1e-12)  # the camera sits at the eye
    np.testing.assert_allclose(T_world_camera[3], [0.0, 0.0, 0.0, 1.0])
    T = np.linalg.inv(T_world_camera)  # T_camera_world
    R = T[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    # The eye maps to the camera origin, the target onto the optical axis (camera +z, forward).
    np.testing.assert_allclose(T[:3, :3] @ eye + T[:3, 3], 0.0, atol=1e-12)
    p = T[:3, :3] @ target + T[:3, 3]
    np.testing.assert_allclose(p[:2], 0.0, atol=1e-12)
    assert p[2] == pytest.approx(np.linalg.norm(target - eye), abs=1e-12)
    # Camera x (right) is horizontal (no roll) and camera +y (down) has a component along world -z.
    R_world_camera = T_world_camera[:3, :3]
    assert R_world_camera[2, 0] == pytest.approx(0.0, abs=1e-12)
    assert R_world_camera[2, 1] < 0.0


def test_look_at_straight_down():
    # Looking straight down, image right is world +x and image down world -y.
    T = look_at((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    expected = np.array([[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, 1.0], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(T, expected, atol=1e-12)
    T_world_camera_up = look_at(
        (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    )  # straight up: image down is world -y as well
    np.testing.assert_allclose(T_world_camera_up[:3, 1], [0.0, -1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(T_world_camera_up[:3, 2], [0.0, 0.0, 1.0], atol=1e-12)


def test_look_at_rejects_bad_points():
    with pytest.raises(InputError, match="expected"):
        look_at((0.0, 0.0, 1.0), (0.0, 0.0, 1.0))
    with pytest.raises(InputError, match="expected finite 3-vectors"):
        look_at((0.0, 0.0, math.nan), (0.0, 0.0, 0.0))
    with pytest.raises(InputError, match="expected finite 3-vectors"):
        look_at((0.0, 1.0), (0.0, 0.0, 0.0))
