# SPDX-License-Identifier: BSD-3-Clause
"""Robot models (iiwa14, panda): kinematics, limits, self-collision (:mod:`catmanip.robot.model`) and
inverse kinematics with placo (:mod:`catmanip.robot.ik`), collision-free motion
planning and retiming (:mod:`catmanip.robot.planning`)."""

from __future__ import annotations

from catmanip.robot.collision import CollisionWorld, Obstacle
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
    JointTrajectory,
    plan_motion,
    plan_path,
    retime,
)

__all__ = [
    "PANDA_FINGER_OPENING",
    "ROBOTS_DIR",
    "CollisionWorld",
    "IKResult",
    "JointTrajectory",
    "Obstacle",
    "RobotModel",
    "find_robot_data_share",
    "find_robots_dir",
    "load_iiwa14",
    "load_panda",
    "new_collision_data",
    "plan_motion",
    "plan_path",
    "retime",
    "solve_ik",
]
