# SPDX-License-Identifier: BSD-3-Clause
"""A learned policy's two decisions on a test scene, in the form the robot planner takes
(:func:`catmanip.pipeline.plan_recording`): the pipeline behind ``catmanip plan --model``.

Step 1 is decided on frame 0 (the scene before the grasp); step 2 on the scene's grasped frame (the
gripper holding the tool, lifted by :data:`catmanip.sim.demos.GRASPED_LIFT`), seen as
:func:`catmanip.learn.observe.carried_scene` makes it, its tool the object the gripper holds. The plan starts from frame 0, so both decisions are carried into frame-0 world frames: the
target does not move between the two frames, and the held tool moved with the gripper (by the lift the
robot made, which it knows from its own motion). Truth is read only for the gripper's state
(:func:`catmanip.learn.evaluate.gripper_state`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from catmanip._geometry import translated
from catmanip.decision import HAND, Decision
from catmanip.exceptions import DataFileError, InputError, PolicyError
from catmanip.io.recording import open_recording
from catmanip.learn.evaluate import gripper_state, lift_motion, observe_frame
from catmanip.learn.observe import carried_scene, source_index

#: The names the decisions give the tool and the target.
TOOL, TARGET = "tool", "target"


@dataclass(frozen=True, eq=False)
class SceneDecisions:
    """Both decisions of a test scene, in frame-0 world frames.

    Attributes:
        grasp, place: The step-1 and step-2 decisions (tool :data:`TOOL`, target :data:`TARGET`).
        frames: (4, 4) world frames of :data:`TOOL` and :data:`TARGET` the decisions are expressed in.
        pixels: Frame-0 pixel indices of the tool and the target (to find them among other segmentations).
        gripper_pixels: Frame-0 pixels of the scene's own gripper (the robot takes its place).
        scores: The two pairs' probabilities.
        symmetry: The tool's turns that leave the task unchanged, in its decided frame (see
            :func:`observed_symmetry`).
    """

    grasp: Decision
    place: Decision
    frames: dict[str, np.ndarray]
    pixels: dict[str, np.ndarray]
    gripper_pixels: np.ndarray
    scores: tuple[float, float]
    symmetry: Any = None


def observed_symmetry(task: str, F_tool: np.ndarray, T_world_tcp: np.ndarray) -> Any:
    """The tool's symmetry (:func:`catmanip.robot.task_plan.task_symmetry`'s turns) about its observed axis.

    The axis passes through the gripper's tcp: a parallel-jaw grasp centres a box, a bottle or a brush handle
    between its pads. Its direction: the vertical for a box and a bottle (held upright), the observed frame's
    long axis (x) for a brush.
    """
    from catmanip.robot.task_plan import ToolSymmetry, task_symmetry

    turns = task_symmetry(task)
    assert turns is not None
    R = F_tool[:3, :3]
    axis = np.array([1.0, 0.0, 0.0]) if task == "paint" else R.T @ np.array([0.0, 0.0, 1.0])
    point = (np.linalg.inv(F_tool) @ np.r_[T_world_tcp[:3, 3], 1.0])[:3]
    return ToolSymmetry(axis, point, turns.grasp_angles, turns.place_angles)


def decide_scene(policy: Any, path: str | Path) -> SceneDecisions:
    """Decides both steps of a test scene (see the module docstring).

    Raises:
        DataFileError: not a test scene with a grasped frame and the gripper's state.
        InputError: a frame the policy cannot see (no gripper in view, nothing but the gripper).
        PolicyError: no candidate pair, or a step-1 choice other than the object the grasped frame shows
            held (a static scene cannot show what would follow another grasp: run the policy closed loop).
    """
    from catmanip.sim.demos import GRASPED_LIFT

    rec = open_recording(path)
    truth = rec.truth()
    if truth.grasped_frame is None:
        raise DataFileError(
            f"'{rec.path}': no grasped frame to decide step 2 on (a test scene of an older catmanip, or not a "
            "test scene); generate it again with catmanip generate --split test"
        )
    if truth.task != policy.task:
        raise PolicyError(f"'{rec.path}' is a scene of {truth.task!r}; the model is for {policy.task!r}")
    params = policy.labelling_params
    before, T_world_camera = observe_frame(rec, truth, 0, params)
    after, _ = observe_frame(rec, truth, truth.grasped_frame, params)
    try:
        carried = carried_scene(before, after, lift_motion(T_world_camera))
    except InputError as err:
        raise PolicyError(f"'{rec.path}': {err} (frame {truth.grasped_frame})") from None
    try:
        c1 = policy.choose([before], 1)[0]
        c2 = policy.choose([carried], 2, tools=[carried.held])[0]
    except InputError as err:  # no candidate pair
        raise PolicyError(f"'{rec.path}': {err}") from None
    assert carried.held is not None
    held = source_index(before, carried, carried.held)
    if c1.target != held:
        raise PolicyError(
            f"'{rec.path}': step 1 chose to grasp object {c1.target}, the grasped frame shows object {held} held; "
            "a static scene cannot show what follows another grasp (run the policy closed loop)"
        )
    # the held tool's frame is its frame-0 record's (the carried scene moved that record by the lift), the
    # one step 1's keypose is in: both decisions are in frame-0 frames as they stand
    F_tool = T_world_camera @ np.asarray(before.objects[held].T_camera_object, np.float64)
    F_target = T_world_camera @ np.asarray(carried.objects[c2.target].T_camera_object, np.float64)
    T_world_tcp = translated(
        gripper_state(truth, truth.grasped_frame)[0], np.array([0.0, 0.0, -GRASPED_LIFT])
    )
    grasp = Decision(
        task=policy.task, step=1, tool=HAND, target=TOOL, T_target_tool=c1.decision.T_target_tool,
        score=c1.decision.score,
    )  # fmt: skip
    place = Decision(
        task=policy.task, step=2, tool=TOOL, target=TARGET, T_target_tool=c2.decision.T_target_tool,
        score=c2.decision.score,
    )  # fmt: skip
    return SceneDecisions(
        grasp=grasp,
        place=place,
        frames={TOOL: F_tool, TARGET: F_target},
        pixels={
            TOOL: before.pixels[c1.target],
            TARGET: before.pixels[source_index(before, carried, c2.target)],
        },
        gripper_pixels=before.pixels[before.hand],
        scores=(float(c1.decision.score or 0.0), float(c2.decision.score or 0.0)),
        symmetry=observed_symmetry(policy.task, F_tool, T_world_tcp),
    )
