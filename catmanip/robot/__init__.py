# SPDX-License-Identifier: BSD-3-Clause
"""The robot: models (iiwa14, panda) with kinematics, limits and self-collision (:mod:`catmanip.robot.model`),
inverse kinematics with placo (:mod:`catmanip.robot.ik`), the collision world with coal
(:mod:`catmanip.robot.collision`), planning with OMPL and retiming with toppra
(:mod:`catmanip.robot.planning`), and decisions turned into one task trajectory
(:mod:`catmanip.robot.task_plan`). Planning a recording end to end, from its
frames to the plan, is :mod:`catmanip.pipeline`."""

from __future__ import annotations

from catmanip.robot.collision import Attachment, CollisionWorld, Obstacle
from catmanip.robot.ik import IKResult, solve_ik
from catmanip.robot.model import (
    PANDA_FINGER_OPENING,
    ROBOTS_DIR,
    RobotModel,
    find_robot_data_share,
    find_robots_dir,
    load_iiwa14,
    load_panda,
    new_collision_data,
)
from catmanip.robot.planning import (
    MAX_FILE_DT,
    PLANNERS,
    JointTrajectory,
    plan_motion,
    plan_path,
    retime,
)
from catmanip.robot.task_plan import (
    DEFAULT_T_WORLD_BASE,
    RobotPlacement,
    Segment,
    TaskPlan,
    ToolSymmetry,
    plan_task,
    scene_obstacles,
    task_symmetry,
)

__all__ = [
    "DEFAULT_T_WORLD_BASE",
    "MAX_FILE_DT",
    "PANDA_FINGER_OPENING",
    "PLANNERS",
    "ROBOTS_DIR",
    "Attachment",
    "CollisionWorld",
    "IKResult",
    "JointTrajectory",
    "Obstacle",
    "RobotModel",
    "RobotPlacement",
    "Segment",
    "TaskPlan",
    "ToolSymmetry",
    "find_robot_data_share",
    "find_robots_dir",
    "load_iiwa14",
    "load_panda",
    "new_collision_data",
    "plan_motion",
    "plan_path",
    "plan_task",
    "retime",
    "scene_obstacles",
    "solve_ik",
    "task_symmetry",
]
