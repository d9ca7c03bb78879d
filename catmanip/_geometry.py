# SPDX-License-Identifier: BSD-3-Clause
"""Small rigid-body helpers shared by the modules (private). Poses are 4x4 float64 ``T_a_b``."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from catmanip.exceptions import InputError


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
    """Angle of the (3, 3) rotation ``R``, radians in [0, pi] (atan2 of its sine and cosine: exact for small
    angles too, where acos of the trace loses half the digits)."""
    c = (float(np.trace(R)) - 1.0) / 2.0
    s = 0.5 * float(np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]))
    return math.atan2(s, c)


def half_turn_z(T: np.ndarray) -> np.ndarray:
    """``T`` turned half a turn about its own z axis (x and y reversed): the same parallel-jaw grasp."""
    out = np.array(T, dtype=np.float64)
    out[:3, 0] *= -1.0
    out[:3, 1] *= -1.0
    return out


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


def quat_from_rotation(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a (3, 3) rotation."""
    m = np.asarray(R, dtype=np.float64)
    tr = np.trace(m)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = np.empty(4)
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def rotation_from_quat(q: np.ndarray) -> np.ndarray:
    """(3, 3) rotation of a quaternion (w, x, y, z), normalised first."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def look_at(eye: Sequence[float] | np.ndarray, target: Sequence[float] | np.ndarray) -> np.ndarray:
    """The pose of a camera at ``eye`` looking at ``target``, with no roll.

    The camera frame is OpenCV's: x right, y down, z forward. Camera +z points from the eye to the target;
    camera +y (image "down") is as close as possible to -z of the frame the points are given in, so that
    frame's "up" is at the top of the image. Looking straight up or down, camera +y is instead as close as
    possible to -y (looking straight down, image right is then +x).

    Args:
        eye: (3,) camera position, metres, in a frame ``world`` with z up (the world, or a table frame).
        target: (3,) point looked at, same frame; must differ from ``eye``.

    Returns:
        (4, 4) float64 ``T_world_camera`` (the camera in the frame of ``eye``); invert it for
        ``T_camera_world``.

    Raises:
        InputError: the points are not finite 3-vectors, or they coincide.
    """
    e = np.asarray(eye, dtype=np.float64).reshape(-1)
    t = np.asarray(target, dtype=np.float64).reshape(-1)
    if e.shape != (3,) or t.shape != (3,) or not (np.all(np.isfinite(e)) and np.all(np.isfinite(t))):
        raise InputError(f"eye and target: expected finite 3-vectors, got {e.tolist()} and {t.tolist()}")
    f = t - e
    if not np.linalg.norm(f) > 1e-12:
        raise InputError(f"eye and target: expected two different points, got both {e.tolist()}")
    z = f / np.linalg.norm(f)
    down = np.array([0.0, 0.0, -1.0])
    y = down - (down @ z) * z
    if np.linalg.norm(y) < 1e-9:  # looking straight up or down: -y instead of -z
        y = np.array([0.0, -1.0, 0.0]) + z[1] * z
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, e
    return T
