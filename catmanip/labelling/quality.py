# SPDX-License-Identifier: BSD-3-Clause
"""How good the labels of a simulated demonstration are, against its truth (evaluation only).

This is the only module of :mod:`catmanip.labelling` that reads ``truth.json`` and ``masks/``; nothing on
the labelling path calls it.

- **Which track is which object**: a track is the object most of its pixels belong to in the frame it was
  created in (the instance masks say), where it is seen whole and at rest.
- **Pair accuracy**: a step's (tool, target) is correct when its tool's and its target's tracks are the
  truth step's tool and target.
- **Keypose error**: a label is a pose between two *observed* frames (PCA frames carried by tracking, and
  the hand's estimated grasp frame), the truth's between the object *models'* frames. Each observed frame
  is tied to its object's model by the offset ``T_model_track = inv(T_camera_model) @ T_camera_track``
  measured in the frame where the track was first seen (the truth pose there, through the true camera);
  the rigid object keeps that offset. The truth's keypose mapped into observed frames is then
  ``inv(T_model_track(target)) @ T_target_tool(truth) @ T_model_track(tool)``, compared with the label:
  translation error in millimetres, rotation error in degrees. The hand's model frame is its grasp frame,
  so its offset is the identity and step 1's error includes the error of the grasp-frame estimate. Grasps
  are compared up to a half turn about the approach (a parallel-jaw grasp is the same either way).
- **Id switches**: for every object, the track holding most of its pixels changes between two frames in
  which it is seen.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from catmanip._geometry import half_turn_z, rotation_angle
from catmanip.exceptions import LabellingError
from catmanip.labelling.sources import DemoSource
from catmanip.labelling.types import DemoLabels

#: A track counts in an object's identity vote in a frame with at least this many of its pixels.
MIN_VOTE_PIXELS = 20


def _angle_deg(R: np.ndarray) -> float:
    return math.degrees(rotation_angle(R))


def evaluate_demo(labels: DemoLabels, source: DemoSource) -> dict[str, Any]:
    """The quality of one demo's labels against its truth.

    Args:
        labels: From :func:`~catmanip.labelling.label_demo` with ``keep_pixels=True``.
        source: The same demo, a simulated recording with truth.json and masks/.

    Returns:
        ``{"pair_correct": [bool, bool], "keypose_error_mm": [float | None, ...], "keypose_error_deg":
        [...], "id_switches": int, "track_objects": {track_id: name}}``; errors are None for a step whose
        pair is wrong.

    Raises:
        LabellingError: labels without pixels, or a source without truth.
    """
    rec = source.recording
    if rec is None or not rec.has_truth:
        raise LabellingError(f"demo '{labels.demo}': no truth.json to evaluate against")
    if any(len(t.pixels) != labels.num_frames for t in labels.tracks):
        raise LabellingError(f"demo '{labels.demo}': evaluation needs labels made with keep_pixels=True")
    truth = rec.truth()
    names = [o.name for o in truth.objects]
    T_world_camera = rec.T_world_camera
    if T_world_camera is None:
        raise LabellingError(f"demo '{labels.demo}': camera.json has no T_world_camera to evaluate with")
    T_camera_world = np.linalg.inv(T_world_camera)
    masks = [rec.mask(f).reshape(-1).astype(np.int64) for f in range(labels.num_frames)]
    votes: dict[int, np.ndarray] = {t.track_id: np.zeros(len(names), dtype=np.int64) for t in labels.tracks}
    per_frame: list[dict[int, np.ndarray]] = []
    for f in range(labels.num_frames):
        counts = {}
        for t in labels.tracks:
            px = t.pixels[f]
            if len(px) == 0:
                continue
            values = masks[f][px] - 2
            values = values[(values >= 0) & (values < len(names))]
            c = np.bincount(values, minlength=len(names))
            if f == t.first_frame:
                votes[t.track_id] += c
            counts[t.track_id] = c
        per_frame.append(counts)
    identity = {tid: (names[int(np.argmax(v))] if v.sum() > 0 else None) for tid, v in votes.items()}
    switches = 0
    for k in range(len(names)):
        previous = None
        for counts in per_frame:
            holders = {tid: c[k] for tid, c in counts.items() if c[k] >= MIN_VOTE_PIXELS}
            if not holders:
                continue
            holder = max(holders, key=lambda tid: holders[tid])
            if previous is not None and holder != previous:
                switches += 1
            previous = holder
    by_id = {t.track_id: t for t in labels.tracks}

    def offset(track_id: int) -> np.ndarray:
        t = by_id[track_id]
        if t.is_hand:
            return np.eye(4)
        name = identity[track_id]
        assert name is not None
        f = t.first_frame
        T_camera_model = T_camera_world @ truth.poses(f)[name]
        return np.linalg.inv(T_camera_model) @ t.T_camera_track[f]

    pair_correct: list[bool] = []
    err_mm: list[float | None] = []
    err_deg: list[float | None] = []
    for step, tstep in zip(labels.steps, truth.steps, strict=False):
        tool_id = step.objects[step.tool].track_id
        target_id = step.objects[step.target].track_id
        ok = identity[tool_id] == tstep.tool and identity[target_id] == tstep.target
        pair_correct.append(bool(ok))
        if not ok:
            err_mm.append(None)
            err_deg.append(None)
            continue
        true_K = np.linalg.inv(offset(target_id)) @ tstep.T_target_tool @ offset(tool_id)
        candidates = [step.T_target_tool] + ([half_turn_z(step.T_target_tool)] if step.step == 1 else [])
        best = min(
            (
                (
                    float(np.linalg.norm(K[:3, 3] - true_K[:3, 3])) * 1e3,
                    _angle_deg(K[:3, :3].T @ true_K[:3, :3]),
                )
                for K in candidates
            ),
            key=lambda e: e[1],
        )
        err_mm.append(best[0])
        err_deg.append(best[1])
    return {
        "pair_correct": pair_correct,
        "keypose_error_mm": err_mm,
        "keypose_error_deg": err_deg,
        "id_switches": int(switches),
        "track_objects": {int(k): v for k, v in identity.items()},
    }
