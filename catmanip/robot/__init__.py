# SPDX-License-Identifier: BSD-3-Clause
"""The robot: models (iiwa14, panda) with kinematics, limits and self-collision (:mod:`catmanip.robot.model`),
inverse kinematics with placo (:mod:`catmanip.robot.ik`), the collision world with coal
(:mod:`catmanip.robot.collision`), planning with OMPL (:mod:`catmanip.robot.planning`), retiming with toppra
(:mod:`catmanip.robot.retiming`), the timed trajectory they produce (:mod:`catmanip.robot.trajectory`), the
collision world of an observed scene (:mod:`catmanip.robot.obstacles`), and decisions turned into one
task trajectory (:mod:`catmanip.robot.task_plan`). Planning a recording end to end,
from its frames to the plan, is :mod:`catmanip.pipeline`.

The names below are loaded from their module on first use, so that importing one module of the package
(``catmanip.robot.trajectory`` needs numpy only) imports none of pinocchio, placo, OMPL or toppra.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from catmanip.robot.collision import Attachment, CollisionWorld, Obstacle
    from catmanip.robot.ik import IKResult, IKSolver, solve_ik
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
    from catmanip.robot.obstacles import scene_obstacles
    from catmanip.robot.planning import PLANNERS, plan_motion, plan_path
    from catmanip.robot.retiming import retime
    from catmanip.robot.task_plan import (
        DEFAULT_T_WORLD_BASE,
        RobotPlacement,
        Segment,
        TaskPlan,
        ToolSymmetry,
        plan_task,
        task_symmetry,
    )
    from catmanip.robot.trajectory import MAX_FILE_DT, JointTrajectory, sample_times

#: Each public name of the package and the module of the package that defines it. A module must not be named
#: like a name it exports: importing the module binds its name in the package, which would hide that name.
_EXPORTS: dict[str, str] = {
    "Attachment": "collision",
    "CollisionWorld": "collision",
    "Obstacle": "collision",
    "IKResult": "ik",
    "IKSolver": "ik",
    "solve_ik": "ik",
    "PANDA_FINGER_OPENING": "model",
    "ROBOTS_DIR": "model",
    "RobotModel": "model",
    "find_robot_data_share": "model",
    "find_robots_dir": "model",
    "load_iiwa14": "model",
    "load_panda": "model",
    "new_collision_data": "model",
    "PLANNERS": "planning",
    "plan_motion": "planning",
    "plan_path": "planning",
    "retime": "retiming",
    "DEFAULT_T_WORLD_BASE": "task_plan",
    "RobotPlacement": "task_plan",
    "Segment": "task_plan",
    "TaskPlan": "task_plan",
    "ToolSymmetry": "task_plan",
    "plan_task": "task_plan",
    "scene_obstacles": "obstacles",
    "task_symmetry": "task_plan",
    "MAX_FILE_DT": "trajectory",
    "JointTrajectory": "trajectory",
    "sample_times": "trajectory",
}
_SUBMODULES = frozenset(_EXPORTS.values())

__all__ = [
    "DEFAULT_T_WORLD_BASE",
    "MAX_FILE_DT",
    "PANDA_FINGER_OPENING",
    "PLANNERS",
    "ROBOTS_DIR",
    "Attachment",
    "CollisionWorld",
    "IKResult",
    "IKSolver",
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
    "sample_times",
    "scene_obstacles",
    "solve_ik",
    "task_symmetry",
]


def __getattr__(name: str) -> object:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
        globals()[name] = value  # the next lookup finds it without this hook
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS, *_SUBMODULES})
