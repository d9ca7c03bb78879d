# SPDX-License-Identifier: BSD-3-Clause
"""A policy that reads the answer from a test scene's truth: for tests and benchmarks of what follows the
decisions (the closed loop's observing, planning, executing and judging), never for a figure of a learned
policy's quality.

:class:`TruthPolicy` has the face of :class:`catmanip.learn.policy.Policy` (``task``, ``labelling_params``,
``choose``). Its step-1 choice is the record nearest the truth's tool (by the visible centre of the object
against the record's centroid), with the truth's ideal grasp expressed in that record's frame; step 2 the
record nearest the truth's target, with the ideal place of the tool's record (the tool's record moves with the
tool's model frame) expressed in the target record's frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from catmanip.decision import HAND, Decision, decisions_from_truth
from catmanip.io.truth import SceneTruth
from catmanip.labelling.types import LabellingParams

__all__ = ["TruthPolicy"]


@dataclass(frozen=True)
class _Choice:
    decision: Decision
    tool: int
    target: int
    pairs: tuple[tuple[int, int], ...]
    probabilities: np.ndarray


class TruthPolicy:
    """The ideal decisions of one test scene (see the module docstring).

    Args:
        truth: The scene's truth; T_world_camera: its camera pose.
    """

    method = "truth"

    def __init__(self, truth: SceneTruth, T_world_camera: np.ndarray) -> None:
        self.truth = truth
        self.task = truth.task
        self.Tc = np.asarray(T_world_camera, dtype=np.float64)
        self.labelling_params = LabellingParams()
        self.grasp, self.place = decisions_from_truth(truth)
        self.poses = truth.poses(0)
        self._tool_record: np.ndarray | None = None  # frame-0 world frame of the tool's record

    def _world(self, record: Any) -> np.ndarray:
        return self.Tc @ np.asarray(record.T_camera_object, dtype=np.float64)

    def _nearest(self, scene: Any, name: str) -> int:
        o = self.truth.object(name)
        T = self.poses[name]
        centre = T[:3, 3] + T[:3, 2] * 0.5 * o.height
        best, best_d = -1, np.inf
        for k, r in enumerate(scene.objects):
            if k == scene.hand:
                continue
            c = self.Tc[:3, :3] @ np.asarray(r.points, np.float64).mean(axis=0) + self.Tc[:3, 3]
            d = float(np.linalg.norm(c - centre))
            if d < best_d:
                best, best_d = k, d
        return best

    def choose(
        self, scenes: Sequence[Any], step: int, tools: Sequence[int | None] | None = None
    ) -> list[_Choice]:
        out = []
        for k, scene in enumerate(scenes):
            if step == 1:
                j = self._nearest(scene, self.grasp.target)
                F = self._world(scene.objects[j])
                self._tool_record = F
                T_world_tcp = self.poses[self.grasp.target] @ self.grasp.T_target_tool
                T = np.linalg.inv(F) @ T_world_tcp
                d = Decision(self.task, 1, HAND, f"object_{j}", T, 1.0)
                out.append(_Choice(d, scene.hand, j, ((scene.hand, j),), np.ones(1)))
            else:
                tool = tools[k] if tools is not None else None
                assert tool is not None and self._tool_record is not None, "step 1 first, with the held tool"
                j = self._nearest(scene, self.place.target)
                F_target = self._world(scene.objects[j])
                T_world_model_place = self.poses[self.place.target] @ self.place.T_target_tool
                T_model_record = np.linalg.inv(self.poses[self.place.tool]) @ self._tool_record
                T = np.linalg.inv(F_target) @ T_world_model_place @ T_model_record
                d = Decision(self.task, 2, f"object_{tool}", f"object_{j}", T, 1.0)
                out.append(_Choice(d, tool, j, ((tool, j),), np.ones(1)))
        return out
