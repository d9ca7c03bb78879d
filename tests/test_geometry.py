# SPDX-License-Identifier: BSD-3-Clause
"""catmanip._geometry: known answers and invariants of the shared pose helpers."""

from __future__ import annotations

import math

import numpy as np

from catmanip._geometry import interpolate_pose, pose, rot_z, rotation_about, rotation_angle, translated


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
