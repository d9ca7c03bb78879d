# SPDX-License-Identifier: BSD-3-Clause
"""Executing a planned task in the simulated world of the scene it was planned on, and judging it.

A simulated test scene's ``truth.json`` holds every object (category, parameters, colour) and its pose per
frame; :func:`scene_world` rebuilds those objects at the poses of one frame, leaves the scene's own gripper
or hand out (the robot takes its place) and adds the robot's kinematic bodies
(:func:`catmanip.sim.execute.build_world`). :func:`execute_plan` replays a :class:`~catmanip.robot.task_plan.TaskPlan`
there and judges the task on the final physical state (:func:`catmanip.sim.execute.judge`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from catmanip.exceptions import InputError
from catmanip.io.recording import RecordingWriter, open_recording
from catmanip.io.truth import SceneTruth
from catmanip.sim.execute import ExecutionResult, build_world, execute, judge
from catmanip.sim.types import ObjectModel
from catmanip.tasks import Outcome

if TYPE_CHECKING:
    from catmanip.robot.model import RobotModel
    from catmanip.robot.task_plan import TaskPlan
    from catmanip.sim.world import World

__all__ = ["ExecutedPlan", "execute_plan", "scene_models", "scene_world"]


def _truth(truth: SceneTruth | str | Path) -> SceneTruth:
    if isinstance(truth, SceneTruth):
        return truth
    return open_recording(truth).truth()


def scene_models(
    truth: SceneTruth | str | Path, frame: int = 0
) -> tuple[list[ObjectModel], list[np.ndarray]]:
    """The scene's objects (agents left out) and their (4, 4) world poses at ``frame``: procedural objects
    from their parameters, user meshes from their files (as ``catmanip generate`` loaded them, with the scale
    truth.json records).

    Args:
        truth: The scene's truth, or a recording folder holding ``truth.json``.
        frame: Index of the frame whose poses are taken.

    Raises:
        DataFileError: An unreadable or malformed truth, or a user mesh whose file is gone or unreadable.
        InputError: A frame out of range.
    """
    from catmanip.exceptions import DataFileError
    from catmanip.sim.families import object_from_params
    from catmanip.sim.meshio import user_object

    t = _truth(truth)
    poses = t.poses(frame)
    models, out_poses = [], []
    for o in t.objects:
        if o.is_agent:
            continue
        if o.source == "procedural":
            m = object_from_params(o.category, dict(o.params), o.color, o.name)
        else:
            scale = float(dict(o.params).get("scale", 1.0))
            try:
                m = user_object(o.source, o.category, scale=scale, color=o.color, name=o.name)
            except DataFileError as err:
                raise DataFileError(
                    f"object {o.name!r} of the user mesh '{o.source}': {err}; the scene needs its mesh file"
                ) from None
        models.append(m)
        out_poses.append(poses[o.name])
    return models, out_poses


def scene_world(
    truth: SceneTruth | str | Path,
    robot: RobotModel,
    T_world_base: np.ndarray,
    q0: Any = None,
    frame: int = 0,
    *,
    grasp: str = "friction",
) -> World:
    """The scene's world at ``frame`` with the robot in it (camera as recorded); ``grasp`` as
    :func:`~catmanip.sim.execute.build_world`."""
    t = _truth(truth)
    models, poses = scene_models(t, frame)
    kw: dict[str, Any] = {}
    if t.T_world_camera is not None:
        kw["T_world_camera"] = t.T_world_camera
        kw["intrinsics"] = t.intrinsics
    return build_world(models, poses, robot, T_world_base, q0, grasp=grasp, **kw)


@dataclass(frozen=True, eq=False)
class ExecutedPlan:
    """A plan executed in simulation.

    Attributes:
        result: What physics did (:class:`~catmanip.sim.execute.ExecutionResult`).
        outcome: The task's criterion on the final state.
        grasped_tool: Whether the planned tool was the object grasped.
    """

    result: ExecutionResult
    outcome: Outcome
    grasped_tool: bool

    @property
    def success(self) -> bool:
        """The tool was grasped and the criterion holds."""
        return self.grasped_tool and self.outcome.success


def execute_plan(
    truth: SceneTruth | str | Path,
    plan: TaskPlan,
    robot: RobotModel,
    *,
    frame: int = 0,
    writer: RecordingWriter | None = None,
    settle_time: float = 1.0,
    frame_period: float = 0.1,
    grasp: str = "friction",
) -> ExecutedPlan:
    """Replays ``plan`` in the scene's world and judges the task on the physical result.

    Args:
        truth: The scene's truth, or its recording folder.
        plan: From :func:`~catmanip.pipeline.plan_recording` / :func:`~catmanip.robot.task_plan.plan_task`.
        robot: The robot it was planned for.
        frame: The frame whose object poses start the execution (the one planned on).
        writer: Write the execution's rendered frames (demo format) there.
        settle_time, frame_period: See :func:`~catmanip.sim.execute.execute_trajectory`.
        grasp: ``"friction"`` (the physical gripper) or ``"weld"`` (:func:`~catmanip.sim.execute.build_world`).
    """
    t = _truth(truth)
    world = scene_world(t, robot, plan.T_world_base, plan.trajectory.q[0], frame, grasp=grasp)
    try:
        result = execute(
            world, robot, plan.T_world_base, plan.trajectory, writer=writer, settle_time=settle_time,
            frame_period=frame_period,
        )  # fmt: skip
        by_name = {m.name: m for m in world.models}
        if plan.tool not in by_name or plan.target not in by_name:
            raise InputError(f"the plan moves {plan.tool!r} onto {plan.target!r}, not objects of this scene")
        outcome = judge(t.task, result, by_name[plan.tool], by_name[plan.target])
    finally:
        world.close()
    return ExecutedPlan(result, outcome, result.grasped == plan.tool)
