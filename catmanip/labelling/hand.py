# SPDX-License-Identifier: BSD-3-Clause
"""The grasp frame of an agent (a demonstrator's hand, a robot's parallel-jaw gripper) from its points.

The grasp keypose of step 1 is the hand's frame in the grasped object's frame; at test time the robot's
gripper plays the hand, so the same computation on the gripper's points must give its tool centre point.
A plain PCA frame cannot do this: the default gripper is about 0.099 x 0.049 x 0.098 m (x and z nearly
equal) and a hand about 0.11 x 0.08 x 0.09 m, so the order of their PCA axes is left to chance. Instead
:func:`agent_grasp_frame` uses what the two share (see :mod:`catmanip.tasks` for the frame convention):

- **+z, the approach**, points into the support plane (against its normal): an agent is seen first at rest
  above the table, pointing down at it (the demonstrator's hand before it reaches, the robot's gripper in
  its home pose);
- **+x, the closing direction**, is the principal axis of the points seen along z (a hand's palm is longer
  from thumb to fingers than across them, a gripper's fingers stand apart along its closing direction); it
  points to the side with more points below the palm (a hand's fingers, rather than its thumb; either side
  for a symmetric gripper, which is the same grasp);
- **the origin** lies on the vertical axis of the footprint's box, :data:`PALM_TO_GRASP` below the palm's
  underside. The underside is where the points near that axis end: between the fingers there is nothing,
  so the lowest points near the axis are the palm's (a hand holds an object about 0.6 finger lengths below
  its palm, 3.6-4.3 cm for the hands of the training split; a gripper's tool centre point is 0.75 finger
  lengths below it, 3.4-4.4 cm).

The correspondence is measured in tests/test_labelling_hand.py: a hand and a gripper put at the same grasp
pose give frames that differ by a few millimetres along the approach and a few degrees.
"""

from __future__ import annotations

import numpy as np

from catmanip.exceptions import LabellingError

#: Distance from the deepest points seen back to the grasp centre along the approach (metres). A hand holds
#: an object 0.4 finger lengths behind its fingertips (2.4-2.9 cm for the training split's hands); a camera
#: above the table sees the tips' ends short by about 6 mm.
TIPS_TO_GRASP = 0.020


def _footprint_axis(flat: np.ndarray, x0: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The long side of the smallest rectangle around the points seen along z (near the PCA axis ``x0``).

    A visible partial surface biases a principal axis by the faces the camera happens to see; the smallest
    enclosing rectangle follows the footprint's straight edges instead.
    """
    y0 = np.cross(z, x0)
    uv = np.column_stack([flat @ x0, flat @ y0])
    angles = np.radians(np.arange(-45.0, 45.0, 0.5))
    c, s = np.cos(angles), np.sin(angles)
    R = np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=1)  # (A, 2, 2), one per angle
    # every angle at once, each rotation the same 2-D product as one at a time, and their percentiles
    lo, hi = np.percentile(uv @ R, [1.0, 99.0], axis=1)  # (A, 2) each
    ext = hi - lo
    areas = ext[:, 0] * ext[:, 1]
    k = int(np.argmin(areas))  # the first of equal areas, as the scan with a strict < keeps it
    best = angles[k] if ext[k, 0] >= ext[k, 1] else angles[k] + np.pi / 2
    x = np.cos(best) * x0 + np.sin(best) * y0
    return x / np.linalg.norm(x)


def agent_grasp_frame(points: np.ndarray, plane_normal: np.ndarray) -> np.ndarray:
    """Grasp frame (+z approach, +x closing, origin where an object is held) of an agent seen at rest.

    Args:
        points: (N, 3) float points of the agent, camera frame, metres (N >= 30).
        plane_normal: (3,) unit normal of the support plane, toward the camera (the agent's side).

    Returns:
        (4, 4) float64 ``T_camera_grasp``.

    Raises:
        LabellingError: too few points, or points with no extent across the approach.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 30 or not np.all(np.isfinite(p)):
        raise LabellingError(
            f"agent grasp frame: expected at least 30 finite (N, 3) points of the hand, got shape "
            f"{getattr(p, 'shape', None)}"
        )
    n = np.asarray(plane_normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    z = -n
    c = p.mean(axis=0)
    q = p - c
    flat = q - np.outer(q @ z, z)
    cov = flat.T @ flat / len(flat)
    w, v = np.linalg.eigh(cov)
    x = v[:, 2] - np.dot(v[:, 2], z) * z
    if np.linalg.norm(x) < 1e-9 or w[2] < 1e-8:
        raise LabellingError("agent grasp frame: the hand's points have no extent across the approach")
    x /= np.linalg.norm(x)
    x = _footprint_axis(flat, x, z)
    y = np.cross(z, x)
    R = np.column_stack([x, y, z])
    local = q @ R
    lo, hi = local.min(axis=0), local.max(axis=0)
    mid = 0.5 * (lo + hi)
    tips = float(np.percentile(local[:, 2], 99.0))
    low = local[:, 2] > lo[2] + 0.6 * (tips - lo[2])
    if low.sum() >= 10 and np.mean(local[low, 0] - mid[0]) < 0.0:
        R = R @ np.diag([-1.0, -1.0, 1.0])
    return grasp_frame_with_axes(p, R)


def grasp_frame_with_axes(points: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The grasp frame of an agent whose axes ``R`` ((3, 3) columns x, y, z, camera frame) are known: the
    origin on the axis of the points' box across z, :data:`TIPS_TO_GRASP` back from the deepest points.

    Args:
        points: (N, 3) points of the agent, camera frame, metres (N >= 10).
        R: (3, 3) rotation, the grasp frame's axes.

    Returns:
        (4, 4) float64 ``T_camera_grasp``.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 10:
        raise LabellingError(f"agent grasp frame: expected at least 10 (N, 3) points, got {p.shape}")
    c = p.mean(axis=0)
    local = (p - c) @ R
    lo, hi = np.percentile(local, 1.0, axis=0), np.percentile(local, 99.0, axis=0)
    mid = 0.5 * (lo + hi)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = c + R @ np.array([mid[0], mid[1], hi[2] - TIPS_TO_GRASP])
    return T
