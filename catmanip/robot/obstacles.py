# SPDX-License-Identifier: BSD-3-Clause
"""The collision world of an observed scene: the table and one convex hull per segmented object.

What the robot must not run into comes from what the camera saw (a
:class:`~catmanip.perception.SceneObservation` of one frame), put in the world frame by the camera's pose.
The obstacles (:class:`~catmanip.robot.collision.Obstacle`, world frame) are named, so that a task plan can
attach the grasped one to the hand and allow the contacts a motion needs (:func:`~catmanip.robot.plan_task`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from catmanip._checks import check_transform
from catmanip.exceptions import InputError
from catmanip.perception import SceneObservation
from catmanip.robot.collision import Obstacle

__all__ = ["scene_obstacles"]


def scene_obstacles(
    observation: SceneObservation,
    T_world_camera: np.ndarray,
    *,
    names: Mapping[int, str] | None = None,
    cloud: np.ndarray | None = None,
    table_thickness: float = 0.05,
    table_margin: float = 0.3,
    below_tolerance: float = 0.01,
) -> list[Obstacle]:
    """Collision obstacles (world frame) from a segmented frame: the table and one hull per object.

    Each object becomes the convex hull of its observed points together with their projections on the
    support plane (the camera sees only the front of an object; the hull reaches down to the table so the
    arm does not pass under it). The table is a box ``table_thickness`` thick under the plane, spanning the
    plane's inlier points when ``cloud`` is given (the points the observation was made from), else the
    objects' footprint enlarged by ``table_margin`` on every side.

    Args:
        observation: A :class:`~catmanip.perception.SceneObservation`.
        T_world_camera: (4, 4) camera pose.
        names: Obstacle name per object id (default ``"object_<id>"``); the table is ``"table"``.
        cloud: (H, W, 3) or (N, 3) camera-frame points the observation came from, or None.

    Raises:
        InputError: An object reaches more than ``below_tolerance`` below the table plane (its points are
            not on the table: wrong plane or wrong camera pose), an object with too few points for a hull,
            or a bad argument.
    """
    if not isinstance(observation, SceneObservation):
        raise InputError(f"observation: expected a SceneObservation, got {type(observation).__name__}")
    T_world_camera = check_transform(T_world_camera, "T_world_camera", tol=1e-5)
    names = dict(names or {})
    n_c = observation.plane.normal
    d_c = float(observation.plane.coefficients[3])
    R, t = T_world_camera[:3, :3], T_world_camera[:3, 3]
    normal = R @ n_c  # world, toward the camera (up)
    out: list[Obstacle] = []
    footprint = []
    for o in observation.objects:
        name = names.get(o.id, f"object_{o.id}")
        if o.min_height < -below_tolerance:
            raise InputError(
                f"object {name!r} reaches {-o.min_height * 100:.1f} cm below the table plane: it cannot "
                "intersect the table; check the plane fit and the camera pose"
            )
        P = np.asarray(o.points, dtype=np.float64)
        h = observation.plane.signed_distance(P)
        base = P - np.outer(h, n_c)
        pts = np.vstack([P, base]) @ R.T + t
        if len(pts) < 8:
            raise InputError(f"object {name!r} has {len(o.points)} points: too few for a hull")
        try:
            out.append(Obstacle.hull(pts, name=name))
        except InputError as err:
            raise InputError(f"object {name!r}: {err}") from None
        footprint.append(base @ R.T + t)
    support = None
    if cloud is not None:
        C = np.asarray(cloud, dtype=np.float64).reshape(-1, 3)
        inl = np.asarray(observation.plane.inliers).reshape(-1)
        if inl.shape[0] != C.shape[0]:
            raise InputError(
                f"cloud: expected the {inl.shape[0]} points the observation was made from, got {C.shape[0]}"
            )
        support = C[inl] @ R.T + t
    origin = R @ (-d_c * n_c) + t  # the point of the plane nearest the camera origin
    table = _table(normal, origin, support, footprint, table_margin, table_thickness)
    return [table, *out]


def _table(
    normal: np.ndarray,
    origin: np.ndarray,
    support: np.ndarray | None,
    footprint: Sequence[np.ndarray],
    table_margin: float,
    table_thickness: float,
) -> Obstacle:
    """The table: a box ``table_thickness`` thick under the support plane (world frame).

    Args:
        normal: (3,) the plane's unit normal, world frame, up.
        origin: (3,) the point of the plane nearest the camera.
        support: (N, 3) world points the box spans (the plane's inliers), or None: the objects' footprint
            enlarged by ``table_margin`` on every side.
        footprint: (K, 3) world points of each object projected on the plane.
    """
    # table frame: z along the normal, x along the world x projected into the plane
    x = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, 1.0, 0.0]) - normal[1] * normal
    x /= np.linalg.norm(x)
    y = np.cross(normal, x)
    if support is not None:
        margin = 0.0
    else:
        support = np.vstack(footprint) if footprint else origin[None]
        margin = table_margin
    uv = (support - origin) @ np.column_stack([x, y])
    lo, hi = uv.min(axis=0) - margin, uv.max(axis=0) + margin
    centre_uv = 0.5 * (lo + hi)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, normal])
    T[:3, 3] = origin + centre_uv[0] * x + centre_uv[1] * y - 0.5 * table_thickness * normal
    half = (0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1]), 0.5 * table_thickness)
    return Obstacle.box(half, T, name="table")
