# SPDX-License-Identifier: BSD-3-Clause
"""A trained policy: pick the (tool, target) pair of a scene and the keypose, as a
:class:`catmanip.decision.Decision`.

``Policy.load(path)`` reads a checkpoint (:func:`catmanip.learn.train.load_checkpoint`);
``policy.decide(scene, step)`` scores every candidate pair of an observed scene
(:class:`catmanip.learn.observe.ObservedScene`, or a labelled step) with the step's high-level policy, takes
the most probable, and predicts its keypose with the intermediate policy. Step 1's tool is the hand; step 2's
tool may be fixed (``tool=``: the object the robot grasped), else the pair is chosen among all. Objects are
named by their index in the scene (``"object_3"``); the hand is :data:`catmanip.decision.HAND`. Decisions
are deterministic (evaluation mode, no sampling).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from catmanip.decision import HAND, Decision
from catmanip.exceptions import InputError
from catmanip.labelling.types import LabellingParams
from catmanip.learn.data import candidate_pairs, keypose_matrix, make_batch, record_keypose, record_tensors
from catmanip.learn.train import load_checkpoint


def scene_up(scene: Any) -> np.ndarray | None:
    """The support plane's normal (toward the camera) of an observed scene (``plane``) or a labelled step
    (``T_camera_plane``), or None."""
    plane = getattr(scene, "plane", None)
    if plane is not None:
        return np.asarray(plane, dtype=np.float64)[:3]
    T = getattr(scene, "T_camera_plane", None)
    return None if T is None else np.asarray(T, dtype=np.float64)[:3, 2]


def object_name(index: int) -> str:
    """The name a decision gives the object of ``index`` in its scene."""
    return f"object_{index}"


@dataclass(frozen=True)
class Choice:
    """A decided step with the scene's indices: ``decision``, ``tool`` and ``target`` indices, and the
    probabilities of every candidate pair (``pairs``, ``probabilities``)."""

    decision: Decision
    tool: int
    target: int
    pairs: tuple[tuple[int, int], ...]
    probabilities: np.ndarray


class Policy:
    """Both steps' networks of a checkpoint, for one task."""

    def __init__(self, checkpoint: dict[str, Any]) -> None:
        self.checkpoint = checkpoint
        self.method: str = checkpoint["method"]
        self.task: str = checkpoint["task"]
        self.network = checkpoint["network"]
        self.models = checkpoint["models"]

    @property
    def labelling_params(self) -> LabellingParams:
        """The records' settings of the dataset it was trained on (scenes are observed with them)."""
        return LabellingParams.from_fingerprint(self.checkpoint.get("labelling") or {})

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, method: str | None = None) -> Policy:
        """Reads a checkpoint; raises CheckpointError for a missing, damaged, foreign or mismatched one."""
        return cls(load_checkpoint(path, method=method))

    def choose(
        self, scenes: Sequence[Any], step: int, *, tools: Sequence[int | None] | None = None
    ) -> list[Choice]:
        """The decisions of several scenes of one step at once (one forward pass)."""
        if step not in (1, 2):
            raise InputError(f"Policy.choose: expected step 1 or 2, got {step!r}")
        if not scenes:
            return []
        tools = list(tools) if tools is not None else [None] * len(scenes)
        if len(tools) != len(scenes):
            raise InputError(f"Policy.choose: {len(scenes)} scenes but {len(tools)} tools")
        tensors = [record_tensors(s.objects, s.hand, self.network.points, up=scene_up(s)) for s in scenes]
        for k, t in enumerate(tensors):
            if not candidate_pairs(t, step):
                raise InputError(f"scene {k}: no candidate pair for step {step} (objects: {t.num_objects})")
        batch = make_batch(tensors, step)
        model = self.models[step]
        with torch.no_grad():
            logp, keys = model(batch)
        out = []
        for b, (t, fixed) in enumerate(zip(tensors, tools, strict=True)):
            sel = (batch.pair_scene == b).nonzero().squeeze(-1)
            pairs = tuple(candidate_pairs(t, step))
            p = logp[sel].exp().numpy().astype(np.float64)
            allowed = np.ones(len(pairs), dtype=bool)
            if step == 2 and fixed is not None:
                allowed = np.array([i == fixed for i, _ in pairs])
                if not allowed.any():
                    raise InputError(
                        f"scene {b}: tool {fixed} is not a step-2 candidate (the hand, or out of range)"
                    )
            k = int(np.argmax(np.where(allowed, p, -1.0)))
            i, j = pairs[k]
            K = record_keypose(t, i, j, keypose_matrix(keys[sel[k]].numpy()))
            decision = Decision(
                task=self.task,
                step=step,
                tool=HAND if step == 1 else object_name(i),
                target=object_name(j),
                T_target_tool=K,
                score=float(p[k]),
            )
            out.append(Choice(decision, i, j, pairs, p))
        return out

    def decide(self, scene: Any, step: int, *, tool: int | None = None) -> Decision:
        """The decision of one scene (see the module docstring)."""
        return self.choose([scene], step, tools=[tool])[0].decision
