# SPDX-License-Identifier: BSD-3-Clause
"""The hand-off between the policies and the robot: which object is the tool, which the target, and where
the tool goes relative to the target.

A :class:`Decision` is what the high-level policy (the (tool, target) pair) and the intermediate policy
(the keypose) produce for one step of a task, and what :mod:`catmanip.robot.task_plan` turns into motions.
Step 1: the tool is the hand (``tool == HAND``) and ``T_target_tool`` is the grasp frame of the gripper
(:mod:`catmanip.tasks`: +z approach, +x closing) in the grasped object's frame. Step 2: the tool is the
grasped object and ``T_target_tool`` is the tool object's frame in the target object's frame. For decisions
made on observations both frames are the objects' PCA frames (:func:`catmanip.perception.pca_frame`); for
decisions read from a simulator's truth they are the object models' frames.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from catmanip._checks import check_transform
from catmanip.exceptions import DataFileError, InputError
from catmanip.io.truth import SceneTruth, read_truth

__all__ = ["HAND", "Decision", "decisions_from_truth"]

#: The tool name of step 1 (the robot's gripper, a person's hand in demonstrations).
HAND = "hand"


def _check_transform(T: object, what: str) -> np.ndarray:
    return check_transform(T, what, readonly=True)


@dataclass(frozen=True)
class Decision:
    """One step of a task, decided.

    Attributes:
        task: A task name (:data:`catmanip.tasks.TASKS`).
        step: 1 (grasp: the tool is the hand) or 2 (the grasped object relative to the target).
        tool: Name of the tool: :data:`HAND` in step 1, an object name in step 2.
        target: Name of the target object.
        T_target_tool: (4, 4) float64 pose of the tool's frame in the target's frame, metres.
        score: The pair's score from the policy, if any.
    """

    task: str
    step: int
    tool: str
    target: str
    T_target_tool: np.ndarray
    score: float | None = None

    def __post_init__(self) -> None:
        from catmanip.tasks import spec

        spec(self.task)
        if self.step not in (1, 2):
            raise InputError(f"Decision.step: expected 1 or 2, got {self.step!r}")
        if not self.tool or not self.target or self.tool == self.target:
            raise InputError(
                f"Decision: expected two different non-empty names, got tool {self.tool!r}, "
                f"target {self.target!r}"
            )
        if self.step == 2 and self.tool == HAND:
            raise InputError("Decision: in step 2 the tool is the grasped object, not the hand")
        object.__setattr__(self, "T_target_tool", _check_transform(self.T_target_tool, "T_target_tool"))


def decisions_from_truth(truth: SceneTruth | str | Path) -> tuple[Decision, Decision]:
    """The ideal decisions of a simulated test scene (its ``truth.json`` ``steps``), in object-model frames.

    Args:
        truth: The scene's truth, or the path of a ``truth.json`` (or of the recording folder holding it).

    Raises:
        DataFileError: unreadable or malformed truth, or no two steps (grasp, then place) in it.
    """
    if not isinstance(truth, SceneTruth):
        truth = read_truth(truth)
    if len(truth.steps) != 2 or [s.step for s in truth.steps] != [1, 2]:
        raise DataFileError(
            f"truth: expected two steps (grasp, then place) with tool, target and T_target_tool, got "
            f"{len(truth.steps)} (steps {[s.step for s in truth.steps]}); is this a test scene "
            "(catmanip generate --split test)?"
        )
    out = []
    for s in truth.steps:
        try:
            tool = HAND if s.step == 1 else s.tool
            out.append(Decision(truth.task, s.step, tool, s.target, s.T_target_tool))
        except InputError as err:
            raise DataFileError(f"truth: a malformed step {s.step} ({err})") from None
    return out[0], out[1]
