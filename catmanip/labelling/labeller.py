# SPDX-License-Identifier: BSD-3-Clause
"""Labels one demonstration: :func:`label_demo`.

1. **Segment.** The support plane is fitted once, on the first frame (the camera of a demonstration does
   not move), and every frame is segmented against it (:func:`catmanip.perception.segment_objects`) with a
   lower ``min_height`` than perception's default, so that a lying brush comes out whole.
2. **Track** (:mod:`catmanip.labelling.tracking`): resting objects keep their first pixels and depths (a
   pixel shows its object, something in front of it, or what was behind); what none explains is the
   moving part.
3. **The hand** is the object floating above the table that moves first, with its pieces (objects floating
   that move within :data:`HAND_PIECE_FRAMES` frames): the demonstrator's hand reaches before anything else
   moves. Its frame is the grasp frame estimated from its points when first seen
   (:func:`catmanip.labelling.hand.agent_grasp_frame`), carried by its motion, followed from frame to frame
   as a rigid body (:func:`catmanip.labelling.tracking.track_rigid`).
4. **The grasp.** The grasped object is the first one lifted off its place: more than
   :data:`LIFTED_FRACTION` of its pixels vacated two frames in a row, within :data:`LIFT_WINDOW` frames of
   the start of its move (a bottle the fingers tilt first still counts). Step 1 ends at the *grasp frame*:
   the hand's last still frame (moving under :data:`GRASP_STILL_TRANSLATION` and
   :data:`GRASP_STILL_ROTATION`) in the four frames before the lift, where it closed on the object.
5. **The end of step 2.** From the grasp on, the hand and the object it holds are followed as one rigid
   body. Once the object has left its place and the moving part is back at the height it had at the grasp,
   the end of step 2 is the last frame of the first pause: :data:`PAUSE_FRAMES` frames or more in a row in
   which the moving part's pixels overlap the frame before's by :data:`STILL_IOU` at the same depths (a
   stacked box is let go and the hand leaves; a held bottle or brush is taken back). A demo without such a
   pause is not labelled.
6. **Labels, as the paper says.** Step 1: the tool is the hand (the track with the most significant motion
   while no object is grasped), the target the grasped object, the keypose the hand's grasp frame in the
   object's frame at the grasp frame. Step 2: the tool is the grasped object, the target the object closest
   to it (nearest surface points) at the end of the step, the keypose the tool's frame in the target's frame
   there. A parallel-jaw grasp is the same after a half turn about its approach: of the two, step 1 keeps
   the one whose closing axis points most along the object frame's +x + y/2 + z/4 (a fixed generic
   direction), so that every demo labels the same grasp the same way.
7. **Records**: the scene at each step's start (step 1: the first frame; step 2: the grasp frame; a tool
   the grasping hand hides there is recorded as seen at rest, where it still is), every object seen
   resampled to ``points`` points (farthest point sampling) with a square colour crop.

Only colour, depth and intrinsics are read (through :class:`~catmanip.labelling.DemoSource`).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from catmanip.exceptions import CatmanipError, LabellingError
from catmanip.io.images import RGBDFrame
from catmanip.labelling.hand import agent_grasp_frame, grasp_frame_with_axes
from catmanip.labelling.sources import DemoSource, open_demo
from catmanip.labelling.tracking import (
    VACATED_FRACTION,
    FrameData,
    SceneTracker,
    hand_pieces,
    inverse,
    motion,
    track_rigid,
    transform,
    voxel_model,
)
from catmanip.labelling.types import (
    DemoLabels,
    LabelledObject,
    LabelledStep,
    LabellingParams,
    TrackSummary,
)
from catmanip.perception import depth_to_cloud, farthest_point_sampling, fit_plane, segment_objects

#: Pieces of the hand: objects that float above the table in the first frame (see
#: :data:`catmanip.labelling.tracking.FLOATING`) and move within this many frames of the first motion.
HAND_PIECE_FRAMES = 3
#: A grasped object is lifted: this share of its pixels vacated (two frames in a row) within LIFT_WINDOW
#: frames of the start of its move.
LIFTED_FRACTION = 0.8
LIFT_WINDOW = 6
#: The hand is still at the grasp when it moves less than this between frames (metres, radians).
GRASP_STILL_TRANSLATION = 0.005
GRASP_STILL_ROTATION = np.radians(3.0)
#: A pause is at least this many still frames in a row (the moving part's pixels unchanged from the frame
#: before): a move that ends where the next begins is not one.
PAUSE_FRAMES = 2
#: The moving part is still when its pixels overlap by this much (intersection over union) between frames.
STILL_IOU = 0.8
#: Tracking works on at most this many points a frame (a regular subsample of the objects' pixels).
MAX_TRACKING_POINTS = 800
#: Segments smaller than this (pixels) are dropped.
MIN_SEGMENT_PIXELS = 150
#: Objects with fewer pixels than this in a frame are left out of its record.
MIN_RECORD_PIXELS = 60
#: The generic direction that picks one of a grasp's two equivalent half turns (object frame).
GRASP_SYMMETRY_REFERENCE = np.array([1.0, 0.5, 0.25])


class _Frame:
    """What is kept of a frame: the objects' pixels, points and colours."""

    __slots__ = ("colors", "image_size", "labels", "pixels", "points")

    def __init__(
        self,
        pixels: np.ndarray,
        points: np.ndarray,
        colors: np.ndarray,
        labels: np.ndarray,
        image_size: tuple[int, int],
    ) -> None:
        self.pixels, self.points, self.colors, self.labels = pixels, points, colors, labels
        self.image_size = image_size


def _cloud(demo: str, index: int, frame: object) -> tuple[np.ndarray, np.ndarray]:
    cloud: np.ndarray | None
    colors: np.ndarray | None
    if isinstance(frame, RGBDFrame):
        cloud = depth_to_cloud(frame.depth, frame.intrinsics)
        colors = frame.color
    else:
        cloud = getattr(frame, "points", None)
        colors = getattr(frame, "colors", None)
    if cloud is None or cloud.ndim != 3:
        raise LabellingError(f"demo '{demo}', frame {index}: expected an organized frame (an image grid)")
    if colors is None:
        colors = np.full(cloud.shape, 128, dtype=np.uint8)
    return cloud, colors


def _check_params(params: object) -> LabellingParams:
    if params is None:
        return LabellingParams()
    if not isinstance(params, LabellingParams):
        raise LabellingError(f"params: expected a LabellingParams, got {type(params).__name__}")
    return params


def _resize(crop: np.ndarray, size: int) -> np.ndarray:
    h, w = crop.shape[:2]
    rows = np.minimum((np.arange(size) + 0.5) * h / size, h - 1).astype(np.int64)
    cols = np.minimum((np.arange(size) + 0.5) * w / size, w - 1).astype(np.int64)
    return np.ascontiguousarray(crop[rows][:, cols])


def label_demo(
    source: DemoSource | str | Path,
    *,
    task: str | None = None,
    params: LabellingParams | None = None,
    keep_pixels: bool = False,
) -> DemoLabels:
    """Labels one demonstration: tracks, grasp, the two steps' tool, target and keypose, and the records.

    Args:
        source: The demo (a :class:`~catmanip.labelling.DemoSource` or its folder).
        task: The task demonstrated, stored in the records (None: unknown).
        params: Settings; default :class:`~catmanip.labelling.LabellingParams`.
        keep_pixels: Keep every track's pixels of every frame in :attr:`DemoLabels.tracks` (for the
            quality report).

    Raises:
        LabellingError: unreadable frames, no support plane, no moving object, a hand that never grasps,
            a tool lost by the tracker; the message names the demo, the frame and the reason.
    """
    t_start = time.perf_counter()
    params = _check_params(params)
    src = source if isinstance(source, DemoSource) else open_demo(source)
    demo = src.name
    num_frames = src.num_frames
    if num_frames < 3:
        raise LabellingError(f"demo '{demo}': expected at least 3 frames, got {num_frames}")
    timings = {"read": 0.0, "perception": 0.0, "tracking": 0.0}
    tracker: SceneTracker | None = None
    plane = None
    moving_points: list[np.ndarray] = []
    moving_colors: list[np.ndarray] = []
    image_size = (0, 0)
    first_colors = None
    for index in range(num_frames):
        t0 = time.perf_counter()
        raw = src.read(index)
        t1 = time.perf_counter()
        try:
            cloud, colors = _cloud(demo, index, raw)
            if plane is None:
                plane = fit_plane(cloud, max_iterations=1000, seed=params.seed)
                tracker = SceneTracker(plane.coefficients)
                image_size = (cloud.shape[1], cloud.shape[0])
                first_colors = colors.reshape(-1, 3)
            elif (cloud.shape[1], cloud.shape[0]) != image_size:
                raise LabellingError(
                    f"demo '{demo}', frame {index}: expected {image_size[0]}x{image_size[1]} like frame 0, "
                    f"got {cloud.shape[1]}x{cloud.shape[0]}"
                )
            labels, _ = segment_objects(
                cloud, plane, min_height=params.min_height, min_points=MIN_SEGMENT_PIXELS
            )
        except LabellingError:
            raise
        except CatmanipError as err:
            raise LabellingError(f"demo '{demo}', frame {index}: {err}") from None
        flat = labels.reshape(-1)
        fd = FrameData(cloud.reshape(-1, 3), flat >= 0, flat)
        t2 = time.perf_counter()
        assert tracker is not None
        tracker.step(index, fd, colors.reshape(-1, 3))
        moving_points.append(fd.points[tracker.moving[index]].astype(np.float64))
        moving_colors.append(colors.reshape(-1, 3)[tracker.moving[index]])
        t3 = time.perf_counter()
        timings["read"] += t1 - t0
        timings["perception"] += t2 - t1
        timings["tracking"] += t3 - t2
    assert tracker is not None and plane is not None and first_colors is not None
    t_labels = time.perf_counter()
    objects = tracker.objects
    if not objects:
        raise LabellingError(f"demo '{demo}', frame 0: no object on the support plane")
    moved = [o for o in objects if o.moved_frame is not None]
    if not moved:
        raise LabellingError(
            f"demo '{demo}': no moving object (nothing left its place over {num_frames} frames)"
        )
    # 3. The hand: what moves first (its pieces together). Among the objects that move in the first
    # frames, the largest floating one is the hand; the others that float and touch it (within
    # HAND_PIECE_GAP) are its pieces (a palm and its fingers may come out as two segments). A small object
    # seen only by its top also floats, but stands apart from the hand.
    first = min(o.moved_frame for o in moved if o.moved_frame is not None)
    early = [o for o in moved if o.moved_frame is not None and o.moved_frame <= first + HAND_PIECE_FRAMES]
    hand_parts = hand_pieces([o for o in early if o.floating]) or [o for o in moved if o.moved_frame == first]
    hand_id = min(o.track_id for o in hand_parts)
    hand_points0 = np.vstack([o.points for o in hand_parts])
    hand_pixels0 = np.concatenate([o.pixels for o in hand_parts])
    G0 = agent_grasp_frame(hand_points0, plane.normal)
    # 4. The grasp: the first other object lifted off its place within a few frames of leaving it
    # (more than LIFTED_FRACTION of its pixels vacated: a box the fingers only push stays mostly in place).
    tool, lift, move = None, None, None
    for o in sorted((o for o in moved if o not in hand_parts), key=lambda o: o.moved_frame or 0):
        f = o.moved_frame
        assert f is not None
        lifted_at = [
            g
            for g in range(f, num_frames - 1)
            if min(o.vacated.get(g, 0.0), o.vacated.get(g + 1, 0.0)) > LIFTED_FRACTION
        ]
        if f < 1 or not lifted_at:
            continue
        start = lifted_at[0]
        while start - 1 >= f and o.vacated.get(start - 1, 0.0) > VACATED_FRACTION:
            start -= 1  # the move that ends in the lift began here
        if lifted_at[0] - start <= LIFT_WINDOW and (lift is None or lifted_at[0] < lift):
            tool, lift, move = o, lifted_at[0], start  # the first object lifted
    if tool is None or move is None or lift is None:
        raise LabellingError(
            f"demo '{demo}': the hand never grasped an object (no resting object was lifted with it, over "
            f"{num_frames} frames)"
        )
    if move - 1 < first:
        raise LabellingError(f"demo '{demo}', frame {move}: an object moved before the hand reached it")
    # The hand from its first frame to the object's move, followed as a rigid body (its grasp frame is
    # the model's frame).
    hand_model, hand_colors = voxel_model(
        transform(inverse(G0), hand_points0), colors=np.vstack([o.colors for o in hand_parts])
    )
    last = min(lift + 1, num_frames - 1)
    followed = track_rigid(
        hand_model,
        hand_colors,
        [_subsample(moving_points[f], colors=moving_colors[f]) for f in range(first, last + 1)],
        G0,
    )
    hand_frames_tracked = {f: G0 for f in range(first)}
    for f, (G, _) in zip(range(first, last + 1), followed, strict=True):
        hand_frames_tracked[f] = G
    # The grasp frame: the hand closes on the object and pauses before the lift: the last frame before
    # the object's move in which the hand was still (within the three frames before), else the frame
    # before the move.
    grasp_frame = move - 1
    for f in range(min(lift, last), max(first, lift - 4), -1):
        t_step, r_step = motion(hand_frames_tracked[f - 1], hand_frames_tracked[f])
        if t_step < GRASP_STILL_TRANSLATION and r_step < GRASP_STILL_ROTATION:
            grasp_frame = f
            break
    if len(moving_points[grasp_frame]) < 30:
        raise LabellingError(f"demo '{demo}', frame {grasp_frame}: the hand is not in view at the grasp")
    G_grasp = hand_frames_tracked[grasp_frame]
    # A hand cut by the image's border (it enters the view) has its grasp centre placed from the points
    # it lacks: the centre is found again, on the axes carried by tracking, in the first frame up to the
    # grasp in which the hand is whole in view.
    if _on_border(hand_pixels0, image_size):
        for f in range(first, grasp_frame + 1):
            if len(moving_points[f]) >= 30 and not _on_border(tracker.moving[f], image_size):
                G_f = grasp_frame_with_axes(moving_points[f], hand_frames_tracked[f][:3, :3])
                G_grasp = hand_frames_tracked[grasp_frame] @ inverse(hand_frames_tracked[f]) @ G_f
                break
    hand_motion = {f: hand_frames_tracked[f] @ inverse(G0) for f in range(grasp_frame + 1)}
    # The carry: hand and tool as one rigid body (the hand's points at the grasp, the tool's at rest).
    carried0 = np.vstack([moving_points[grasp_frame], tool.points])
    carried_colors0 = np.vstack([moving_colors[grasp_frame], tool.colors])
    centre = carried0.mean(axis=0)
    carried_model, carried_colors = voxel_model(carried0 - centre, colors=carried_colors0)
    C0 = np.eye(4)
    C0[:3, 3] = centre
    # 5. The end of step 2: the first pause of the moving part once the tool has been lifted.
    key = None
    lifted = False
    run = 0
    start_height = float(plane.signed_distance(centre))
    for f in range(grasp_frame + 1, num_frames):
        pts = moving_points[f]
        if len(pts) < 30:
            continue
        if not lifted:
            lifted = tool.vacated.get(f, 0.0) > 0.5 and (
                float(np.nanmedian(plane.signed_distance(pts))) > start_height - 0.02
            )
            continue
        if _still(tracker.moving[f - 1], tracker.moving[f], moving_points[f - 1], pts):
            run += 1
            if run >= PAUSE_FRAMES:
                key = f
        elif key is not None:
            break
        else:
            run = 0
    if key is None:
        raise LabellingError(
            f"demo '{demo}', frame {grasp_frame + 1}: no pause of the held tool (track {tool.track_id}) "
            "after the lift: the end of step 2 was not found"
        )
    followed = track_rigid(
        carried_model,
        carried_colors,
        [_subsample(moving_points[f], colors=moving_colors[f]) for f in range(grasp_frame + 1, key + 1)],
        C0,
    )
    carry = {grasp_frame: C0}
    for f, (C, _) in zip(range(grasp_frame + 1, key + 1), followed, strict=True):
        carry[f] = C

    def carried(f: int) -> np.ndarray:  # the carried body's motion from the grasp frame to frame f
        g = max(k for k in carry if k <= f)
        return carry[g] @ inverse(carry[grasp_frame])

    T_tool_key = carried(key) @ tool.T_camera_object
    others = [o for o in objects if o not in hand_parts and o is not tool and o.first_frame <= key]
    if not others:
        raise LabellingError(f"demo '{demo}', frame {key}: no target: no object but the hand and the tool")
    tool_key_points = transform(T_tool_key @ inverse(tool.T_camera_object), tool.points)
    target = min(others, key=lambda o: _gap(tool_key_points, o.points))
    release = None
    for f in range(key + 1, num_frames):
        if f not in carry:
            release = f
            break
    # 6. Keyposes.
    K1 = _canonical_grasp(inverse(tool.T_camera_object) @ G_grasp)
    K2 = inverse(target.T_camera_object) @ T_tool_key
    t_records = time.perf_counter()
    hand_frames = {}
    for f in range(num_frames):
        if f <= grasp_frame:
            hand_frames[f] = hand_motion.get(f, np.eye(4)) @ G0
            if f == grasp_frame:
                hand_frames[f] = G_grasp
        else:
            hand_frames[f] = carried(f) @ G_grasp
    tool_frames = {
        f: (carried(f) @ tool.T_camera_object if f > grasp_frame else tool.T_camera_object)
        for f in range(num_frames)
    }
    tool_frames[key] = T_tool_key
    steps = []
    for step, frame, key_frame, tool_id, target_id, K in (
        (1, 0, grasp_frame, hand_id, tool.track_id, K1),
        (2, grasp_frame, key, tool.track_id, target.track_id, K2),
    ):
        hand_pix = hand_pixels0 if frame == 0 else tracker.moving[frame]
        hand_pts = hand_points0 if frame == 0 else moving_points[frame]
        colors = first_colors if frame == 0 else _colors(src, frame)
        entries = [
            (
                hand_id,
                hand_pix,
                hand_pts,
                hand_frames[frame],
                frame_extents(hand_pts, hand_frames[frame]),
                True,
            )
        ]
        for o in objects:
            if o in hand_parts or o.first_frame > frame:
                continue
            vis = o.visible.get(frame, np.zeros(0, dtype=np.int64))
            sel = np.isin(o.pixels, vis)
            if sel.sum() < MIN_RECORD_PIXELS and (
                o is tool or o.moved_frame is None or o.moved_frame > frame
            ):
                # The hand hides a resting object (the tool it grasps, which has not left its place yet at
                # the grasp, or a target behind it): it is recorded as last seen whole (at rest, the same
                # place).
                sel = np.ones(len(o.pixels), dtype=bool)
            entries.append((o.track_id, o.pixels[sel], o.points[sel], o.T_camera_object, o.extents, False))
        objs, ids = [], []
        for tid, pix, pts, T, ext, is_hand in entries:
            if len(pix) < MIN_RECORD_PIXELS:
                continue
            objs.append(make_record(tid, pix, pts, colors[pix], T, ext, is_hand, image_size, colors, params))
            ids.append(tid)
        for needed, role in ((tool_id, "tool"), (target_id, "target"), (hand_id, "hand")):
            if needed not in ids:
                raise LabellingError(
                    f"demo '{demo}', frame {frame}: the {role} (track {needed}) is not in view at the start "
                    f"of step {step}"
                )
        steps.append(
            LabelledStep(
                demo=demo,
                task=task,
                step=step,
                frame=frame,
                key_frame=key_frame,
                objects=tuple(objs),
                hand=ids.index(hand_id),
                tool=ids.index(tool_id),
                target=ids.index(target_id),
                T_target_tool=_frozen(K),
                T_camera_plane=_frozen(_plane_frame(plane.coefficients)),
            )
        )
    summaries = [
        _summary(
            hand_id,
            True,
            0,
            [hand_frames[f] for f in range(num_frames)],
            [f == 0 or len(tracker.moving[f]) > 0 for f in range(num_frames)],
            [hand_pixels0]
            + [
                _hand_pixels(f, tracker, tool, tool_frames, moving_points, grasp_frame)
                for f in range(1, num_frames)
            ]
            if keep_pixels
            else None,
        )
    ]
    for o in objects:
        if o in hand_parts:
            continue
        frames_T = [tool_frames[f] if o is tool else o.T_camera_object for f in range(num_frames)]
        seen_pixels: list[np.ndarray] = [
            o.visible.get(f, np.zeros(0, dtype=np.int64)) for f in range(num_frames)
        ]
        if o is tool and keep_pixels:
            seen_pixels = [
                _tool_pixels(f, tracker, tool, tool_frames, moving_points, grasp_frame)
                if f > grasp_frame
                else seen_pixels[f]
                for f in range(num_frames)
            ]
        summaries.append(
            _summary(
                o.track_id,
                False,
                o.first_frame,
                frames_T,
                [len(v) > 0 for v in seen_pixels],
                seen_pixels if keep_pixels else None,
            )
        )
    t_end = time.perf_counter()
    timings = {k: 1e3 * v for k, v in timings.items()}
    timings["labels"] = 1e3 * (t_records - t_labels)
    timings["records"] = 1e3 * (t_end - t_records)
    timings["total"] = 1e3 * (t_end - t_start)
    return DemoLabels(
        demo=demo,
        task=task,
        num_frames=num_frames,
        steps=(steps[0], steps[1]),
        tracks=tuple(summaries),
        grasp_frame=grasp_frame,
        release_frame=release,
        timings_ms=timings,
    )


def _still(pix_a: np.ndarray, pix_b: np.ndarray, pts_a: np.ndarray, pts_b: np.ndarray) -> bool:
    """Whether the moving part did not move between two frames: the same pixels (IoU above STILL_IOU) at the same
    depths (median change under 3 mm)."""
    if len(pix_a) == 0 or len(pix_b) == 0:
        return False
    common, ia, ib = np.intersect1d(pix_a, pix_b, return_indices=True)
    iou = len(common) / (len(pix_a) + len(pix_b) - len(common))
    if iou < STILL_IOU:
        return False
    dz = np.abs(pts_a[ia, 2] - pts_b[ib, 2])
    dz = dz[np.isfinite(dz)]
    return bool(len(dz) and np.median(dz) < 0.003)


def _subsample(points: np.ndarray, count: int = MAX_TRACKING_POINTS, *, colors=None):
    """Finite points, a regular subsample of at most ``count`` (with their colours when given)."""
    ok = np.isfinite(points).all(axis=1)
    step = max(1, -(-int(ok.sum()) // count))
    if colors is None:
        return points[ok][::step]
    return points[ok][::step], colors[ok][::step]


#: Pixels from the image's edge within which a segment counts as cut by the border.
BORDER_PIXELS = 2


def _on_border(pixels: np.ndarray, image_size: tuple[int, int]) -> bool:
    """Whether row-major ``pixels`` of an image of ``image_size`` (width, height) touch its border."""
    width, height = image_size
    if len(pixels) == 0:
        return False
    rows, cols = np.divmod(np.asarray(pixels, dtype=np.int64), width)
    b = BORDER_PIXELS
    return bool(rows.min() < b or cols.min() < b or rows.max() >= height - b or cols.max() >= width - b)


def _gap(a: np.ndarray, b: np.ndarray) -> float:
    d, _ = cKDTree(b[:: max(1, len(b) // 2000)]).query(a[:: max(1, len(a) // 2000)], k=1)
    return float(np.min(d))


def frame_extents(points: np.ndarray, T: np.ndarray) -> np.ndarray:
    """(3,) the extents of (N, 3) camera-frame ``points`` along the axes of frame ``T`` (non-finite points
    left out; zeros for none)."""
    local = transform(inverse(T), points[np.isfinite(points).all(axis=1)])
    return np.ptp(local, axis=0) if len(local) else np.zeros(3)


def _colors(src: DemoSource, frame: int) -> np.ndarray:
    raw = src.read(frame)
    colors = raw.color if isinstance(raw, RGBDFrame) else getattr(raw, "colors", None)
    if colors is None:
        raise LabellingError(f"demo '{src.name}', frame {frame}: no colour image")
    return np.asarray(colors).reshape(-1, 3)


def make_record(tid, pix, pts, cols, T, ext, is_hand, image_size, colors, params) -> LabelledObject:
    """The record of one object in one frame, as the labels and the policies' observations hold it: its
    (K,) row-major pixel indices ``pix`` with their camera-frame points ``pts`` and colours ``cols``, its
    frame ``T`` and extents ``ext``; ``params.points`` farthest-point-sampled points (finite ones only) and a
    ``params.crop_size`` square crop of the (W, H) ``image_size`` frame's ``colors`` (N, 3) around its
    pixels."""
    ok = np.isfinite(pts).all(axis=1)
    pix, pts, cols = pix[ok], pts[ok].astype(np.float32), cols[ok]
    pick = farthest_point_sampling(np.ascontiguousarray(pts), params.points)
    width, height = image_size
    v, u = pix // width, pix % width
    image = colors.reshape(height, width, 3)
    crop = _resize(image[v.min() : v.max() + 1, u.min() : u.max() + 1], params.crop_size)
    return LabelledObject(
        track_id=int(tid),
        points=_frozen(pts[pick]),
        colors=_frozen(cols[pick]),
        crop=_frozen(crop),
        T_camera_object=_frozen(np.asarray(T, dtype=np.float64)),
        extents=_frozen(np.asarray(ext, dtype=np.float64)),
        num_points=len(pts),
        is_hand=bool(is_hand),
    )


def _summary(tid, is_hand, first_frame, poses, visible, pixels) -> TrackSummary:
    return TrackSummary(
        track_id=int(tid),
        is_hand=is_hand,
        first_frame=int(first_frame),
        T_camera_track=_frozen(np.stack([np.asarray(T, dtype=np.float64) for T in poses])),
        visible=_frozen(np.asarray(visible, dtype=bool)),
        pixels=tuple(_frozen(np.asarray(p, dtype=np.int32)) for p in pixels) if pixels is not None else (),
    )


def _near_tool(f, tracker, tool, tool_frames, moving_points) -> np.ndarray:
    pts = moving_points[f]
    if len(pts) == 0:
        return np.zeros(0, dtype=bool)
    model = transform(inverse(tool.T_camera_object), tool.points)
    d, _ = cKDTree(model).query(transform(inverse(tool_frames[f]), pts), distance_upper_bound=0.01)
    return np.isfinite(d)


def _tool_pixels(f, tracker, tool, tool_frames, moving_points, grasp_frame) -> np.ndarray:
    near = _near_tool(f, tracker, tool, tool_frames, moving_points)
    return tracker.moving[f][near] if len(near) else np.zeros(0, dtype=np.int64)


def _hand_pixels(f, tracker, tool, tool_frames, moving_points, grasp_frame) -> np.ndarray:
    if f <= grasp_frame:
        return tracker.moving[f]
    near = _near_tool(f, tracker, tool, tool_frames, moving_points)
    return tracker.moving[f][~near] if len(near) else tracker.moving[f]


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _plane_frame(coefficients: np.ndarray) -> np.ndarray:
    n = np.asarray(coefficients[:3], dtype=np.float64)
    d = float(coefficients[3])
    origin = -d * n  # the plane point nearest the camera's centre
    x = np.cross([0.0, 1.0, 0.0], n)
    if np.linalg.norm(x) < 1e-6:
        x = np.cross([1.0, 0.0, 0.0], n)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(n, x), n])
    T[:3, 3] = origin
    return T


def _canonical_grasp(K: np.ndarray) -> np.ndarray:
    if float(K[:3, 0] @ GRASP_SYMMETRY_REFERENCE) < 0.0:
        K = K.copy()
        K[:3, 0] *= -1.0
        K[:3, 1] *= -1.0
    return K
