# SPDX-License-Identifier: BSD-3-Clause
"""The four tasks of the paper: which objects are tool and target, their ideal keyposes and success tests.

Every task has two steps. In step 1 the hand (the robot gripper at test time) is the tool and the object
to grasp is the target; in step 2 the grasped object is the tool and the other object the target.
Object poses are the poses of the object models' own frames (origin at the footprint centre on the
support, z up: see :mod:`catmanip.sim.types`); ``T_world_x`` 4x4 float64, metres, radians. The world has
z up with the table top at z = 0.

Hand frame convention (used for grasp keyposes): origin at the point between the fingertips where an
object is held, +z the approach direction (from the palm toward the object), +x the closing direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from catmanip._geometry import pose, rot_z
from catmanip.exceptions import InputError

TASKS = ("stack_small_on_large", "stack_large_on_small", "pour", "paint")

#: Categories of the agents that act in a scene: the demonstrator's hand and, in test scenes, the robot's
#: gripper standing where the robot will be. The agent is the tool of step 1; it is not an object to move.
AGENT_CATEGORIES = ("hand", "gripper")


@dataclass(frozen=True)
class TaskSpec:
    """What a task moves where.

    Attributes:
        name: One of :data:`TASKS`.
        tool_category: Category of the object grasped in step 1 and moved in step 2.
        target_category: Category of the object it is placed relative to.
        description: One sentence.
    """

    name: str
    tool_category: str
    target_category: str
    description: str


SPECS = {
    "stack_small_on_large": TaskSpec(
        "stack_small_on_large",
        "box",
        "box",
        "pick the smallest box and place it on the centre of the largest",
    ),
    "stack_large_on_small": TaskSpec(
        "stack_large_on_small",
        "box",
        "box",
        "pick the largest box and place it on the centre of the smallest",
    ),
    "pour": TaskSpec(
        "pour",
        "bottle",
        "cup",
        "grasp the bottle from the side and tilt it above the cup, pouring from the side it started on",
    ),
    "paint": TaskSpec(
        "paint",
        "brush",
        "box",
        "grasp the brush by its handle and touch the centre of a box top with the tip, perpendicular",
    ),
}

#: Success tolerances of the paper: 3 cm for stacking and painting, 5 cm above the desired pouring height.
STACK_TOLERANCE = 0.03
PAINT_TOLERANCE = 0.03
POUR_HEIGHT_MARGIN = 0.05
#: Pouring tilt: the bottle axis is this far below the horizontal, toward the cup (radians).
POUR_TILT = math.radians(25.0)
#: The bottle axis must point toward the cup within this angle (radians).
POUR_AXIS_TOLERANCE = math.radians(45.0)
#: The brush axis must be within this angle of the box-top normal (radians).
PAINT_AXIS_TOLERANCE = math.radians(20.0)


def spec(task: str) -> TaskSpec:
    """The :class:`TaskSpec` of ``task``; raises InputError listing the valid names."""
    if task not in SPECS:
        raise InputError(f"task: expected one of {list(TASKS)}, got {task!r}")
    return SPECS[task]


def _volume(params: dict[str, float]) -> float:
    return float(params.get("sx", 0.0) * params.get("sy", 0.0) * params.get("sz", 0.0))


def choose_pair(task: str, objects: dict[str, tuple[str, dict[str, float]]]) -> tuple[str, str]:
    """Tool and target names of ``task`` among ``objects``: {name: (category, params)}.

    Stacking compares boxes by volume (params ``sx``, ``sy``, ``sz``); pouring takes the bottle and the cup;
    painting the brush and the box (the largest box if there are several).

    Raises:
        InputError: the scene lacks the task's objects.
    """
    spec(task)
    by_cat: dict[str, list[str]] = {}
    for name, (category, _) in objects.items():
        by_cat.setdefault(category, []).append(name)
    boxes = sorted(by_cat.get("box", []), key=lambda n: _volume(objects[n][1]))
    if task.startswith("stack"):
        if len(boxes) < 2:
            raise InputError(f"{task}: expected at least two boxes in the scene, got {len(boxes)}")
        small, large = boxes[0], boxes[-1]
        return (small, large) if task == "stack_small_on_large" else (large, small)
    if task == "pour":
        if not by_cat.get("bottle") or not by_cat.get("cup"):
            raise InputError("pour: expected a bottle and a cup in the scene")
        return by_cat["bottle"][0], by_cat["cup"][0]
    if not by_cat.get("brush") or not boxes:
        raise InputError("paint: expected a brush and a box in the scene")
    return by_cat["brush"][0], boxes[-1]


def _yaw(T: np.ndarray) -> float:
    return math.atan2(T[1, 0], T[0, 0])


def place_pose(
    task: str,
    tool_params: dict[str, float],
    tool_keypoints: dict[str, np.ndarray],
    T_world_tool_start: np.ndarray,
    target_params: dict[str, float],
    target_height: float,
    T_world_target: np.ndarray,
) -> np.ndarray:
    """Ideal pose of the tool object's frame at the end of step 2 (``T_world_tool``).

    - stacking: the tool's base on the centre of the target's top, yaw aligned with the target;
    - pouring: the bottle tilted by :data:`POUR_TILT` below the horizontal with its opening toward the cup
      axis, coming from the side (left or right of the cup seen along the cup-to-bottle direction) the
      bottle started on, its body centre at the desired height (cup height + bottle radius);
    - painting: the brush vertical, tip down, the tip touching the centre of the box top.
    """
    spec(task)
    c_target = T_world_target[:3, 3]
    if task.startswith("stack"):
        t = np.array([c_target[0], c_target[1], c_target[2] + target_height])
        return pose(T_world_target[:3, :3] @ np.eye(3), t)
    if task == "pour":
        radius = float(tool_params.get("radius", tool_params.get("body_radius", 0.035)))
        desired = target_height + radius
        start = T_world_tool_start[:3, 3]
        d = start[:2] - c_target[:2]
        side = d / (np.linalg.norm(d) + 1e-12)  # horizontal direction from the cup toward the bottle's start
        bottom = np.asarray(tool_keypoints.get("bottom_center", [0, 0, 0]), float)
        opening = np.asarray(tool_keypoints.get("opening", [0, 0, 0.2]), float)
        half_length = 0.5 * float(np.linalg.norm(opening - bottom))
        # The bottle's axis (base to opening) points from its side toward the cup, tilted down.
        z = np.array([-side[0] * math.cos(POUR_TILT), -side[1] * math.cos(POUR_TILT), -math.sin(POUR_TILT)])
        x = np.cross([0.0, 0.0, 1.0], z)
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
        # Centre at the desired height plus half the margin, the opening right above the cup's axis.
        centre = np.array(
            [
                c_target[0] + side[0] * half_length * math.cos(POUR_TILT),
                c_target[1] + side[1] * half_length * math.cos(POUR_TILT),
                desired + POUR_HEIGHT_MARGIN / 2,
            ]
        )
        return pose(R, centre - R @ (0.5 * (bottom + opening)))
    # paint: brush long axis is object x with the tip at +x: point x down.
    tip = np.asarray(tool_keypoints.get("tip", [0.1, 0, 0.01]), float)
    R = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]) @ np.eye(3)  # x -> -z
    R = rot_z(_yaw(T_world_target)) @ R
    t = np.array([c_target[0], c_target[1], c_target[2] + target_height]) - R @ tip
    return pose(R, t)


@dataclass(frozen=True)
class Outcome:
    """Whether a step-2 pose satisfies the task, with the measured quantities (metres, radians)."""

    success: bool
    metrics: dict[str, float]


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    c = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b) + 1e-12))
    return math.acos(max(-1.0, min(1.0, c)))


def evaluate(
    task: str,
    tool_params: dict[str, float],
    tool_keypoints: dict[str, np.ndarray],
    tool_height: float,
    T_world_tool: np.ndarray,
    target_params: dict[str, float],
    target_height: float,
    T_world_target: np.ndarray,
) -> Outcome:
    """Judges the tool's pose against the task's success criterion (the paper's, see DESIGN).

    - stacking: the tool's centre within :data:`STACK_TOLERANCE` of the point above the target's centre at
      target height + half the tool's height;
    - pouring: the bottle's centre above the cup's rim and below desired + :data:`POUR_HEIGHT_MARGIN`
      (desired = cup height + bottle radius), its axis (base to opening) within
      :data:`POUR_AXIS_TOLERANCE` of the direction to the cup's rim centre, the opening within the cup's
      rim radius (horizontally);
    - painting: the tip within :data:`PAINT_TOLERANCE` of the box top's height, inside its footprint, the
      brush axis within :data:`PAINT_AXIS_TOLERANCE` of vertical, tip down.
    """
    spec(task)
    c_target = T_world_target[:3, 3]
    R = T_world_tool[:3, :3]
    if task.startswith("stack"):
        centre = T_world_tool[:3, 3] + R @ np.array([0.0, 0.0, tool_height / 2])
        ideal = c_target + np.array([0.0, 0.0, target_height + tool_height / 2])
        err = float(np.linalg.norm(centre - ideal))
        return Outcome(err < STACK_TOLERANCE, {"distance": err})
    if task == "pour":
        radius = float(tool_params.get("radius", tool_params.get("body_radius", 0.035)))
        cup_radius = float(target_params.get("radius", target_params.get("outer_radius", 0.04)))
        desired = target_height + radius
        body = np.asarray(tool_keypoints.get("bottom_center", [0, 0, 0]), float)
        opening = np.asarray(tool_keypoints.get("opening", [0, 0, 0.2]), float)
        centre_w = T_world_tool[:3, :3] @ (0.5 * (body + opening)) + T_world_tool[:3, 3]
        opening_w = R @ opening + T_world_tool[:3, 3]
        axis = R @ (opening - body)
        rim = c_target + np.array([0.0, 0.0, target_height])
        angle = _angle(axis, rim - centre_w)
        horiz = float(np.linalg.norm(opening_w[:2] - c_target[:2]))
        height = float(centre_w[2])
        ok = (
            target_height < height < desired + POUR_HEIGHT_MARGIN
            and angle < POUR_AXIS_TOLERANCE
            and horiz < cup_radius
        )
        return Outcome(
            bool(ok),
            {"height": height, "desired_height": desired, "axis_angle": angle, "opening_offset": horiz},
        )
    tip = np.asarray(tool_keypoints.get("tip", [0.1, 0, 0.01]), float)
    handle = np.asarray(tool_keypoints.get("handle", [-0.05, 0, 0.01]), float)
    tip_w = R @ tip + T_world_tool[:3, 3]
    axis = R @ (tip - handle)
    top = c_target[2] + target_height
    local = T_world_target[:3, :3].T @ (tip_w - c_target)
    half = np.array([target_params.get("sx", 0.0), target_params.get("sy", 0.0)]) / 2
    inside = bool(np.all(np.abs(local[:2]) <= half))
    tilt = _angle(axis, np.array([0.0, 0.0, -1.0]))
    dz = float(abs(tip_w[2] - top))
    ok = dz < PAINT_TOLERANCE and inside and tilt < PAINT_AXIS_TOLERANCE
    return Outcome(bool(ok), {"tip_height_error": dz, "axis_tilt": tilt, "inside_top": float(inside)})
