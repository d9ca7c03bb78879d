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
    pv.add_observation(observation, T_world_camera)
    for name, T in plan.keyposes.items():
        pv.add_keypose(f"keyposes/{name}", T)
    pv.add_frame("tool_place", plan.T_world_tool_place, length=0.08)
    pv.add_path("tcp_path", plan.tcp_path(robot, every=2), color=TCP_PATH_COLOR)
    pv.animate_trajectory(robot, plan.trajectory, fps=fps, T_world_base=plan.T_world_base)
    # look at the table from the camera's side, raised, with the robot in view
    centre = np.mean([T[:3, 3] for T in plan.keyposes.values()], axis=0)
    side = T_world_camera[:3, 3] - centre
    side[2] = 0.0
    side = side / (np.linalg.norm(side) + 1e-12)
    eye = centre + 1.3 * side + np.array([0.0, 0.0, 1.3])
    pv.set_camera(eye, centre)
    return pv
