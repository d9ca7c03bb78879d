# SPDX-License-Identifier: BSD-3-Clause
"""A scene as the policies see it at test time: one RGB-D frame and the robot's own gripper pose.

What labelling records for a demonstration's step, made from a single frame: the frame is segmented as
labelling segments it (support plane, 5 mm ``min_height``), each segment becomes a record (farthest-point
sampled points, colour crop, PCA frame; :class:`catmanip.labelling.LabelledObject`), and the gripper is the
hand. Which points are the gripper's is known from the robot's configuration, not from the image: the
points inside the gripper's own geometry (its collision boxes in its frame, inflated by
:data:`GRIPPER_MARGIN`) at its known pose are the hand; the rest of a segment it touches (the tool it
holds) stays an object. The hand's frame is computed from its points as in labelling
(:func:`catmanip.labelling.hand.agent_grasp_frame` on an upright gripper, otherwise the gripper's axes carried
in and the origin from its points), so that it matches the labelled hand's frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from catmanip.exceptions import InputError
from catmanip.io.images import RGBDFrame
from catmanip.labelling.hand import agent_grasp_frame, grasp_frame_with_axes
from catmanip.labelling.labeller import MIN_RECORD_PIXELS, MIN_SEGMENT_PIXELS, frame_extents, make_record
from catmanip.labelling.types import LabelledObject, LabellingParams
from catmanip.perception import depth_to_cloud, fit_plane, pca_frame, segment_objects

#: Points within this distance of the gripper's geometry (metres) are the gripper's.
GRIPPER_MARGIN = 0.008
#: An object with points this close to the tcp (metres) is held, when no segment joins it to the gripper.
HELD_DISTANCE = 0.03
#: The gripper counts as upright (its approach within this angle of straight down into the table, degrees)
#: when its frame is estimated from its points alone.
UPRIGHT_DEGREES = 20.0


@dataclass(frozen=True, eq=False)
class ObservedScene:
    """The objects of one frame as records, the hand among them.

    Attributes:
        objects: Records (track ids are the segment order).
        hand: Index of the hand (the gripper) in ``objects``.
        pixels: Per object, its (K,) row-major pixel indices (for evaluation).
        plane: (4,) the support plane (unit normal toward the camera, offset).
        held: Index of the object the gripper holds (the largest rest of a segment the gripper's points
            were part of; else the object with points within :data:`HELD_DISTANCE` of the tcp, nearest
            first), or None when it holds nothing.
    """

    objects: tuple[LabelledObject, ...]
    hand: int
    pixels: tuple[np.ndarray, ...]
    plane: np.ndarray
    held: int | None = None


def _inside_boxes(
    local: np.ndarray, boxes: Sequence[tuple[np.ndarray, np.ndarray]], margin: float
) -> np.ndarray:
    inside = np.zeros(len(local), dtype=bool)
    for lo, hi in boxes:
        inside |= np.all((local >= np.asarray(lo) - margin) & (local <= np.asarray(hi) + margin), axis=1)
    return inside


def observe_scene_records(
    frame: RGBDFrame,
    T_camera_gripper: np.ndarray,
    gripper_boxes: Sequence[tuple[np.ndarray, np.ndarray]],
    *,
    params: LabellingParams | None = None,
    held_only: bool = False,
) -> ObservedScene:
    """The records of a frame with the robot's gripper at a known pose.

    Args:
        frame: The RGB-D frame (colour needed).
        T_camera_gripper: (4, 4) the gripper's frame (+z approach, +x closing, origin the tcp) in the camera,
            from the robot's joint states and the camera's calibration.
        gripper_boxes: The gripper's geometry: (lo, hi) corners of boxes in its frame (metres).
        params: Records' settings (those the training dataset was labelled with).
        held_only: Make only the hand's record and the held object's (``objects`` is then those two, or the
            hand alone when nothing is held): what a robot that remembers the rest of the scene needs after
            a grasp (:func:`carried_scene`), at a fraction of the time.

    Raises:
        InputError: no colour, no support plane, the gripper not in view, or no object but the gripper.
    """
    params = params or LabellingParams()
    if frame.color is None:
        raise InputError("observe_scene_records: the frame has no colour image; the policies need one")
    T = np.asarray(T_camera_gripper, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InputError(f"observe_scene_records: expected a finite (4, 4) T_camera_gripper, got {T.shape}")
    cloud = depth_to_cloud(frame.depth, frame.intrinsics)
    height, width = cloud.shape[:2]
    colors = np.asarray(frame.color).reshape(-1, 3)
    plane = fit_plane(cloud, max_iterations=1000, seed=params.seed)
    labels, _ = segment_objects(cloud, plane, min_height=params.min_height, min_points=MIN_SEGMENT_PIXELS)
    flat = labels.reshape(-1)
    pts = cloud.reshape(-1, 3)
    objects = flat >= 0
    on = np.flatnonzero(objects)  # the gripper is among the objects: test those points only
    local = (pts[on].astype(np.float64) - T[:3, 3]) @ T[:3, :3]
    gripper = np.zeros(len(flat), dtype=bool)
    gripper[on] = _inside_boxes(np.nan_to_num(local, nan=1e9), gripper_boxes, GRIPPER_MARGIN)
    hand_pix = np.flatnonzero(gripper)
    if len(hand_pix) < MIN_RECORD_PIXELS:
        raise InputError(
            f"observe_scene_records: the gripper is not in view ({len(hand_pix)} of its pixels seen at its pose); "
            "check T_camera_gripper and the camera's calibration"
        )
    hand_pts = pts[hand_pix].astype(np.float64)
    z = -np.asarray(plane.normal, dtype=np.float64)
    if float(T[:3, 2] @ z) > np.cos(np.radians(UPRIGHT_DEGREES)):
        G = agent_grasp_frame(hand_pts, plane.normal)
    else:
        G = grasp_frame_with_axes(hand_pts, T[:3, :3])
    size = (width, height)
    records = [
        make_record(
            0, hand_pix, hand_pts, colors[hand_pix], G, frame_extents(hand_pts, G), True, size, colors, params
        )
    ]
    pixels = [hand_pix]
    touching = set(np.unique(flat[hand_pix]).tolist())
    if held_only:
        return _held_only(
            records, pixels, flat, objects & ~gripper, touching, pts, T, plane, colors, size, params
        )
    held, held_size = None, 0
    for seg in np.unique(flat[objects & ~gripper]):
        pix = np.flatnonzero((flat == seg) & ~gripper)
        if len(pix) < MIN_RECORD_PIXELS:
            continue
        p = pts[pix].astype(np.float64)
        pca = pca_frame(p.astype(np.float32), up=plane.normal)
        Tobj = np.asarray(pca.T_camera_object, dtype=np.float64)
        records.append(
            make_record(
                len(records), pix, p, colors[pix], Tobj, np.asarray(pca.extents), False, size, colors, params
            )
        )
        pixels.append(pix)
        if int(seg) in touching and len(pix) > held_size:
            held, held_size = len(records) - 1, len(pix)
    if len(records) < 2:
        raise InputError("observe_scene_records: no object in view but the gripper: nothing to manipulate")
    if held is None:  # held apart from the gripper's segment (a brush's thin handle between the pads)
        gaps = [float(np.min(np.linalg.norm(r.points - T[:3, 3], axis=1))) for r in records[1:]]
        nearest = int(np.argmin(gaps))
        if gaps[nearest] <= HELD_DISTANCE:
            held = nearest + 1
    return ObservedScene(
        objects=tuple(records), hand=0, pixels=tuple(pixels), plane=plane.coefficients.copy(), held=held
    )


def _held_only(
    records: list[LabelledObject], pixels: list[np.ndarray], flat: np.ndarray, rest: np.ndarray, touching: set[int],
    pts: np.ndarray, T: np.ndarray, plane: Any, colors: np.ndarray, size: tuple[int, int], params: LabellingParams,
) -> ObservedScene:  # fmt: skip
    """:func:`observe_scene_records` with ``held_only``: the hand's record and the held object's (chosen as
    there, the distance fallback on the segment's points), no other record."""
    segments = []
    for seg in np.unique(flat[rest]):
        pix = np.flatnonzero((flat == seg) & rest)
        if len(pix) >= MIN_RECORD_PIXELS:
            segments.append((int(seg), pix))
    if not segments:
        raise InputError("observe_scene_records: no object in view but the gripper: nothing to manipulate")
    held_pix = None
    touched = [pix for seg, pix in segments if seg in touching]
    if touched:
        held_pix = max(touched, key=len)
    else:
        gaps = [
            float(np.min(np.linalg.norm(pts[pix].astype(np.float64) - T[:3, 3], axis=1)))
            for _, pix in segments
        ]
        nearest = int(np.argmin(gaps))
        if gaps[nearest] <= HELD_DISTANCE:
            held_pix = segments[nearest][1]
    held = None
    if held_pix is not None:
        p = pts[held_pix].astype(np.float64)
        pca = pca_frame(p.astype(np.float32), up=plane.normal)
        Tobj = np.asarray(pca.T_camera_object, dtype=np.float64)
        records.append(
            make_record(
                1, held_pix, p, colors[held_pix], Tobj, np.asarray(pca.extents), False, size, colors, params
            )
        )
        pixels.append(held_pix)
        held = 1
    return ObservedScene(
        objects=tuple(records),
        hand=0,
        pixels=tuple(pixels),
        plane=plane.coefficients.copy(),
        held=held,
    )


def carried_scene(
    before: ObservedScene, after: ObservedScene, T_motion: np.ndarray, *, grasped: int | None = None
) -> ObservedScene:
    """The scene after a grasp, as the robot knows it: the gripper as seen now (``after``), every other object
    as seen before the grasp (``before``: whole, not occluded by the gripper or the lifted tool), the grasped
    one moved by the gripper's motion since the grasp (``T_motion``, (4, 4) camera frame, from the robot's own
    joint states). The grasped object is the record of ``before`` whose moved origin is nearest the object
    ``after`` sees held; or, with ``grasped``, that record of ``before`` (the object the robot went for, when its
    fingers say they hold something the camera does not see, hidden by the gripper).

    Raises:
        InputError: the gripper holds nothing in ``after`` and ``grasped`` is None, or ``grasped`` is not an
            object of ``before``.
    """
    if after.held is None and grasped is None:
        raise InputError("carried_scene: the gripper holds nothing in the frame after the grasp")
    M = np.asarray(T_motion, dtype=np.float64)
    if M.shape != (4, 4) or not np.all(np.isfinite(M)):
        raise InputError(f"carried_scene: expected a finite (4, 4) T_motion, got {M.shape}")
    others = [k for k in range(len(before.objects)) if k != before.hand]
    if not others:
        raise InputError("carried_scene: nothing but the gripper was seen before the grasp")
    moved = {k: M @ np.asarray(before.objects[k].T_camera_object, dtype=np.float64) for k in others}
    if grasped is None:
        assert after.held is not None
        held_at = np.asarray(after.objects[after.held].T_camera_object)[:3, 3]
        grasped = min(others, key=lambda k: float(np.linalg.norm(moved[k][:3, 3] - held_at)))
    elif grasped not in others:
        raise InputError(f"carried_scene: grasped = {grasped} is not an object of the scene before the grasp")
    records = [after.objects[after.hand]]
    pixels = [after.pixels[after.hand]]
    held = None
    for k in others:
        o = before.objects[k]
        if k == grasped:
            pts = (np.asarray(o.points, dtype=np.float64) @ M[:3, :3].T + M[:3, 3]).astype(np.float32)
            o = LabelledObject(
                track_id=o.track_id, points=pts, colors=o.colors, crop=o.crop, T_camera_object=moved[k],
                extents=o.extents, num_points=o.num_points, is_hand=False,
            )  # fmt: skip
            held = len(records)
        records.append(o)
        pixels.append(before.pixels[k])
    return ObservedScene(objects=tuple(records), hand=0, pixels=tuple(pixels), plane=after.plane, held=held)


def source_index(before: ObservedScene, carried: ObservedScene, index: int) -> int:
    """The index in ``before`` of object ``index`` of :func:`carried_scene`'s result (the hand: ``before``'s)."""
    if index == carried.hand:
        return before.hand
    others = [k for k in range(len(before.objects)) if k != before.hand]
    return others[index - 1]
