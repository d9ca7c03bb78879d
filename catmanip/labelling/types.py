# SPDX-License-Identifier: BSD-3-Clause
"""What labelling produces: per-step training records of a demonstration, and the demo's tracks.

Frames and units: points, poses and frames are in the camera frame of the recording, metres; poses are
4x4 float64 ``T_a_b`` (frame b in frame a). An object's frame is its PCA frame
(:func:`catmanip.perception.pca_frame`) observed while it rested, carried rigidly by the tracker as the
object moves (see :mod:`catmanip.labelling.tracking`); the hand's frame is the grasp frame estimated from
its points (see :mod:`catmanip.labelling.hand`): +z the approach, +x the closing direction, the origin
where an object is held, as :mod:`catmanip.tasks` defines it.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from catmanip.exceptions import InputError

#: The most points per object and the largest crop side :class:`LabellingParams` accepts.
MAX_POINTS = 65536
MAX_CROP_SIZE = 1024
#: Version of the dataset folder layout and of the records' fields (:mod:`catmanip.labelling.dataset`).
SCHEMA_VERSION = 1


@dataclass(frozen=True, eq=False)
class LabelledObject:
    """One object of a scene as a training record holds it.

    Attributes:
        track_id: The tracker's id of the object in its demo (stable over the demo's frames).
        points: (P, 3) float32 points resampled by farthest point sampling (P = the labelling's ``points``),
            camera frame, metres.
        colors: (P, 3) uint8 RGB of those points.
        crop: (S, S, 3) uint8 RGB crop of the object's pixel box, resized to S x S (S = ``crop_size``).
        T_camera_object: (4, 4) float64 the object's frame (see the module docstring).
        extents: (3,) float64 size along the frame's axes, metres.
        num_points: How many points the segment had before resampling.
        is_hand: Whether the object is the demonstrator's hand (the robot's gripper at test time).
    """

    track_id: int
    points: np.ndarray
    colors: np.ndarray
    crop: np.ndarray
    T_camera_object: np.ndarray
    extents: np.ndarray
    num_points: int
    is_hand: bool


@dataclass(frozen=True, eq=False)
class LabelledStep:
    """One step of a demonstration, labelled: the scene at the step's start and what the step did.

    Attributes:
        demo: The demo's folder name.
        task: The task demonstrated (:data:`catmanip.tasks.TASKS`), or None when unknown.
        step: 1 (the hand grasps an object) or 2 (the grasped object is placed relative to a target).
        frame: The frame the scene was observed in (step 1: the first frame; step 2: the grasp frame).
        key_frame: The frame at the end of the step, where the keypose is measured.
        objects: Every object in view at ``frame``, the hand among them.
        hand: Index of the hand in ``objects``.
        tool: Index of the tool in ``objects`` (the hand in step 1).
        target: Index of the target in ``objects``.
        T_target_tool: (4, 4) float64 keypose: the tool's frame in the target's frame at ``key_frame``
            (the convention of :class:`catmanip.decision.Decision`).
        T_camera_plane: (4, 4) float64 the support plane's frame (origin the plane point nearest the
            camera's optical axis, +z the plane normal toward the camera).
    """

    demo: str
    task: str | None
    step: int
    frame: int
    key_frame: int
    objects: tuple[LabelledObject, ...]
    hand: int
    tool: int
    target: int
    T_target_tool: np.ndarray
    T_camera_plane: np.ndarray


@dataclass(frozen=True, eq=False)
class TrackSummary:
    """One track of a demo, as the quality report and the plots read it.

    Attributes:
        track_id: The tracker's id.
        is_hand: Whether the tracker took it for the hand.
        first_frame: The frame the track was created in (its frame was defined there).
        T_camera_track: (F, 4, 4) float64 the track's frame in every frame of the demo (the last known pose
            where it was not seen, identity before ``first_frame``).
        visible: (F,) bool, whether the track was seen in each frame.
        pixels: Per frame, the (K,) int32 row-major pixel indices assigned to the track (empty where not
            seen). Kept in memory for evaluation; not written to the dataset.
    """

    track_id: int
    is_hand: bool
    first_frame: int
    T_camera_track: np.ndarray
    visible: np.ndarray
    pixels: tuple[np.ndarray, ...] = ()


@dataclass(frozen=True, eq=False)
class DemoLabels:
    """Everything labelling found in one demonstration.

    Attributes:
        demo: The demo's folder name.
        task: The task, or None.
        num_frames: Frames in the demo.
        steps: The two labelled steps (grasp, then place).
        tracks: Every track of the demo.
        grasp_frame: The frame where the grasp was detected (the grasped object starts to move).
        release_frame: The frame where the hand let go, or None if it never did in view.
        timings_ms: Milliseconds per stage ("read", "perception", "tracking", "labels", "records", "total").
    """

    demo: str
    task: str | None
    num_frames: int
    steps: tuple[LabelledStep, LabelledStep]
    tracks: tuple[TrackSummary, ...]
    grasp_frame: int
    release_frame: int | None
    timings_ms: dict[str, float] = field(default_factory=dict)

    def track(self, track_id: int) -> TrackSummary:
        """The track with ``track_id``."""
        for t in self.tracks:
            if t.track_id == track_id:
                return t
        raise KeyError(track_id)

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: demo, task, frames, steps (tool/target track ids, frames), timings."""
        return {
            "demo": self.demo,
            "task": self.task,
            "num_frames": self.num_frames,
            "grasp_frame": self.grasp_frame,
            "release_frame": self.release_frame,
            "steps": [
                {
                    "step": s.step,
                    "frame": s.frame,
                    "key_frame": s.key_frame,
                    "tool_track": s.objects[s.tool].track_id,
                    "target_track": s.objects[s.target].track_id,
                    "num_objects": len(s.objects),
                }
                for s in self.steps
            ],
            "timings_ms": dict(self.timings_ms),
        }


@dataclass(frozen=True)
class LabellingParams:
    """Settings of :func:`catmanip.labelling.label_demo` (metres, points, pixels), checked when made.

    Attributes:
        points: Points per object in the records (farthest point sampling).
        crop_size: Side of the square colour crops in the records, pixels.
        min_height: Perception's height above the support plane below which points belong to it; lower
            than perception's 1 cm default so that a lying brush comes out whole.
        seed: Seed of the support plane's RANSAC (0..2**32 - 1).

    Raises:
        InputError: ``points`` outside 1..:data:`MAX_POINTS`, ``crop_size`` outside 1..:data:`MAX_CROP_SIZE`,
            ``min_height`` not in [0, 0.1) metres, a seed out of range, or a value of another type.
    """

    points: int = 1024
    crop_size: int = 64
    min_height: float = 0.005
    seed: int = 0

    def __post_init__(self) -> None:
        for name, low, high in (
            ("points", 1, MAX_POINTS),
            ("crop_size", 1, MAX_CROP_SIZE),
            ("seed", 0, 2**32 - 1),
        ):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, numbers.Integral)
                or not low <= int(value) <= high
            ):
                raise InputError(
                    f"LabellingParams.{name}: expected an integer in {low}..{high}, got {value!r}"
                )
            object.__setattr__(self, name, int(value))
        h = self.min_height
        if isinstance(h, bool) or not isinstance(h, numbers.Real) or not 0.0 <= float(h) < 0.1:
            raise InputError(f"LabellingParams.min_height: expected metres in [0, 0.1), got {h!r}")
        object.__setattr__(self, "min_height", float(h))

    @classmethod
    def from_fingerprint(cls, settings: Mapping[str, Any]) -> LabellingParams:
        """The settings of a :meth:`fingerprint` (a dataset's ``index.json`` ``params``, a checkpoint's
        ``labelling``); keys it lacks take their defaults."""
        keys = ("points", "crop_size", "min_height", "seed")
        return cls(**{k: settings[k] for k in keys if k in settings})

    def fingerprint(self) -> dict[str, Any]:
        """The settings that change the records (a re-run with the same fingerprint skips a demo)."""
        return {
            "schema": SCHEMA_VERSION,
            "points": self.points,
            "crop_size": self.crop_size,
            "min_height": self.min_height,
            "seed": self.seed,
        }
