# SPDX-License-Identifier: BSD-3-Clause
"""Small rigid-body helpers shared by the modules (private). Poses are 4x4 float64 ``T_a_b``."""

from __future__ import annotations

import math

import numpy as np


def pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The (4, 4) transform with rotation ``R`` (3, 3) and translation ``t`` (3,)."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def rot_z(a: float) -> np.ndarray:
    """(3, 3) rotation by ``a`` radians about z."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` radians about ``axis`` (any non-zero length; Rodrigues' formula)."""
    k = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def rotation_angle(R: np.ndarray) -> float:
    """Angle of the (3, 3) rotation ``R``, radians in [0, pi]."""
    return math.acos(max(-1.0, min(1.0, (float(np.trace(R)) - 1) / 2)))


def translated(T: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``T`` with its origin moved by ``d`` (3,), in the frame ``T`` is expressed in."""
    out = T.copy()
    out[:3, 3] = T[:3, 3] + d
    return out


def interpolate_pose(A: np.ndarray, B: np.ndarray, s: float) -> np.ndarray:
    """Pose between ``A`` and ``B`` (``s`` in [0, 1]): linear in position, along the shortest rotation."""
    R_rel = A[:3, :3].T @ B[:3, :3]
    angle = rotation_angle(R_rel)
    if angle < 1e-9:
        R = A[:3, :3]
    else:
        axis = np.array([R_rel[2, 1] - R_rel[1, 2], R_rel[0, 2] - R_rel[2, 0], R_rel[1, 0] - R_rel[0, 1]])
        if np.linalg.norm(axis) < 1e-9:  # 180 degrees
            _, v = np.linalg.eigh(R_rel + np.eye(3))
            axis = v[:, -1]
        R = A[:3, :3] @ rotation_about(axis, s * angle)
    return pose(R, (1 - s) * A[:3, 3] + s * B[:3, 3])
