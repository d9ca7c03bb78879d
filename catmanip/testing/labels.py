# SPDX-License-Identifier: BSD-3-Clause
"""Made-up labels of a demonstration, for tests of what stores and reads them (the dataset folder, the
batch): every field of :class:`~catmanip.labelling.DemoLabels` filled with seeded random values of the
documented dtypes and shapes. Nothing here is a labelling result."""

from __future__ import annotations

import numpy as np

from catmanip.labelling.types import (
    DemoLabels,
    LabelledObject,
    LabelledStep,
    LabellingParams,
    TrackSummary,
)


def _pose(rng: np.random.Generator) -> np.ndarray:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    T = np.eye(4)
    T[:3, :3] = q
    T[:3, 3] = rng.uniform(-0.5, 0.5, 3) + [0.0, 0.0, 1.0]
    return T


def _object(
    rng: np.random.Generator, track_id: int, is_hand: bool, params: LabellingParams
) -> LabelledObject:
    P, S = params.points, params.crop_size
    return LabelledObject(
        track_id=track_id,
        points=rng.normal(scale=0.05, size=(P, 3)).astype(np.float32),
        colors=rng.integers(0, 256, size=(P, 3), dtype=np.uint8),
        crop=rng.integers(0, 256, size=(S, S, 3), dtype=np.uint8),
        T_camera_object=_pose(rng),
        extents=rng.uniform(0.02, 0.2, 3),
        num_points=int(rng.integers(P, 20 * P)),
        is_hand=is_hand,
    )


def random_demo_labels(
    demo: str = "demo_0000",
    task: str | None = "pour",
    *,
    num_objects: int = 4,
    num_frames: int = 40,
    params: LabellingParams | None = None,
    seed: int = 0,
) -> DemoLabels:
    """Seeded random labels of demo ``demo``: two steps over ``num_objects`` (>= 3) objects, the hand
    first (step 1: the hand grasps object 1; step 2: object 1 is placed on the last one), frames within
    ``num_frames``, points and crops of ``params``' sizes, one track per object."""
    if num_objects < 3:
        raise ValueError(f"num_objects: expected at least 3 (hand, tool, target), got {num_objects}")
    params = params or LabellingParams()
    rng = np.random.default_rng(seed)
    grasp, release = num_frames // 3, 2 * num_frames // 3
    objects1 = tuple(_object(rng, k, k == 0, params) for k in range(num_objects))
    objects2 = tuple(_object(rng, k, k == 0, params) for k in range(num_objects))
    step1 = LabelledStep(
        demo=demo,
        task=task,
        step=1,
        frame=0,
        key_frame=grasp,
        objects=objects1,
        hand=0,
        tool=0,
        target=1,
        T_target_tool=_pose(rng),
        T_camera_plane=_pose(rng),
    )
    step2 = LabelledStep(
        demo=demo,
        task=task,
        step=2,
        frame=grasp,
        key_frame=release,
        objects=objects2,
        hand=0,
        tool=1,
        target=num_objects - 1,
        T_target_tool=_pose(rng),
        T_camera_plane=_pose(rng),
    )
    tracks = tuple(
        TrackSummary(
            track_id=k,
            is_hand=k == 0,
            first_frame=0,
            T_camera_track=np.stack([_pose(rng)] * num_frames),
            visible=np.ones(num_frames, bool),
        )
        for k in range(num_objects)
    )
    return DemoLabels(
        demo=demo,
        task=task,
        num_frames=num_frames,
        steps=(step1, step2),
        tracks=tracks,
        grasp_frame=grasp,
        release_frame=release,
        timings_ms={"total": 1.0},
    )
