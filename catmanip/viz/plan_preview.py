# SPDX-License-Identifier: BSD-3-Clause
"""A planned task in meshcat: what the camera saw, the decisions, the tcp path and the animated robot."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from catmanip.viz.meshcat_preview import Preview

if TYPE_CHECKING:
    from catmanip.perception import SceneObservation
    from catmanip.robot.model import RobotModel
    from catmanip.robot.task_plan import TaskPlan

__all__ = ["show_plan"]

#: Colours of the keypose names (RGB) are those of the frame triads; the tcp path is orange.
TCP_PATH_COLOR = (255, 140, 0)


def show_plan(
    plan: TaskPlan,
    observation: SceneObservation,
    T_world_camera: np.ndarray,
    robot: RobotModel,
    preview: Preview | None = None,
    *,
    fps: float = 30,
) -> Preview:
    """Draws a task plan with the observation it was planned on (a new local preview when None).

    Nodes: ``observation/object_<id>`` (points coloured by object, as the segmentation overlay) with
    ``observation/frame_<id>`` (PCA frames); ``keyposes/<name>`` (the tcp keyposes: pre_grasp, grasp, lift,
    pre_place, place, retreat); ``tool_place`` (the tool's frame at its keypose); ``tcp_path`` (the planned
    tcp positions); ``robot`` (the arm, animated along the whole trajectory, kept in the static HTML).

    Args:
        plan: The plan (:func:`~catmanip.robot.plan_task`).
        observation: The segmented frame the plan's collision world came from (camera frame).
        T_world_camera: (4, 4) camera pose of that frame.
        robot: The robot the plan is for.
        preview: Draw into this preview; None: a new local one.
        fps: Frame rate of the robot's animation.

    Returns:
        The preview (save it with :meth:`~catmanip.viz.Preview.save_html`; close it when done).
    """
    pv = preview if preview is not None else Preview()
    T_world_camera = np.asarray(T_world_camera, dtype=np.float64)
    world_pts = [
        o.points.astype(np.float64) @ T_world_camera[:3, :3].T + T_world_camera[:3, 3]
        for o in observation.objects
    ]
    world_pts = [p[np.all(np.isfinite(p), axis=1)] for p in world_pts if len(p)]
    pts = np.concatenate(world_pts) if world_pts else np.array([T[:3, 3] for T in plan.keyposes.values()])
    # the table: the support plane (camera frame n . p + d = 0) carried into the world, under the objects
    n, d = np.asarray(observation.plane.coefficients[:3], float), float(observation.plane.coefficients[3])
    foot = T_world_camera[:3, :3] @ (-d * n) + T_world_camera[:3, 3]  # the plane's point nearest the camera
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    n_w = T_world_camera[:3, :3] @ n
    centre[2] = float(foot[2]) if abs(n_w[2]) > 0.9 else float(lo[2])  # a level table, else the lowest point
    span = float(max(hi[0] - lo[0], hi[1] - lo[1], 0.3))
    pv.vis["/Grid"].set_property("visible", False)  # the table stands for it
    pv.add_table(centre, (span + 0.3, span + 0.3))
    pv.add_hulls(observation, T_world_camera, floor=float(centre[2]))
    pv.add_observation(observation, T_world_camera, point_size=0.006)
    for name, T in plan.keyposes.items():
        pv.add_keypose(f"keyposes/{name}", T)
    pv.add_frame("tool_place", plan.T_world_tool_place, length=0.08)
    pv.add_path("tcp_path", plan.tcp_path(robot, every=2), color=TCP_PATH_COLOR)
    pv.animate_trajectory(robot, plan.trajectory, fps=fps, T_world_base=plan.T_world_base)
    # framed from above on the camera's side: the objects fill the middle of the view
    side = T_world_camera[:3, 3] - centre
    side[2] = 0.0
    side = side / (np.linalg.norm(side) + 1e-12)
    dist = 1.1 * span + 0.35
    eye = centre + dist * (0.55 * side + np.array([0.0, 0.0, 0.85]))
    pv.set_camera(eye, centre)
    return pv
