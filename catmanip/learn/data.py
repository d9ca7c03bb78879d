# SPDX-License-Identifier: BSD-3-Clause
"""Scenes as the networks read them: labelled steps (:class:`catmanip.labelling.LabelledStep`) or observed
scenes turned into tensors, and batches of scenes with any number of objects each.

Each object enters as its points in its own **learning frame** (:func:`learning_frame`: the record's
frame turned upright when the support plane is known; centred, in units of :data:`POINT_SCALE` metres), the first ``points`` of its farthest-point-sampled points (the
records keep the sampling's order, so the first n are a farthest-point sample of n), its colour crop
scaled to [0, 1], and its frame in the camera. A batch concatenates the objects of its scenes; every
object's features are computed once and the pairs index into them.

Keyposes are 7 numbers: the tool's position in the target's frame in units of :data:`POSITION_SCALE`
metres (so that a centimetre weighs in the loss about as much as five degrees), and its rotation as a unit
quaternion (w, x, y, z) with w >= 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import cv2
import numpy as np
import torch
from torch import Tensor

from catmanip._geometry import quat_from_rotation, rotation_from_quat
from catmanip.exceptions import InputError

#: Object points enter the DGCNN in units of this many metres (10 cm): coordinates of order one.
POINT_SCALE = 0.1
#: Keypose positions are learnt in units of this many metres.
POSITION_SCALE = 0.1
#: A footprint whose principal spreads (standard deviations) are this far apart is elongated (a brush, a
#: long box): its major axis is its x whatever its outline.
ELONGATED_RATIO = 2.0
#: Below that, a footprint whose convex hull fills less than this share of its smallest enclosing rectangle
#: is round (a disc fills pi/4 of its square, and so does the visible half of a bottle: an arc; seen here,
#: the round objects of the test scenes filled at most 0.86, nine boxes in ten more than 0.88) ...
SQUARE_FILL = 0.87
#: ... and a rectangular one with spreads within this ratio is square (a box seen whole from above).
ROUND_RATIO = 1.25
#: The symmetries of a footprint about the vertical: none (elongated), a quarter turn (square), any
#: turn (round). Keyposes in the frame of a target with a symmetry are learnt up to it.
NO_SYMMETRY, QUARTER_TURNS, ANY_TURN = 0, 4, -1


#: An object's footprint is that of its largest connected part: points linked when nearer than this many
#: times the median distance to a point's third-nearest neighbour. A segment can carry a streak of
#: something else (seen here: a strip of pixels 2-6 cm behind a bottle, part of its segment), and a
#: farthest-point sample takes such strays first; one of them turns a box's outline round, moves a bottle's
#: axis by 2 cm or its lowest point.
LINK_FACTOR = 2.5
#: Points of a record the learning frame is computed from (the first of its farthest-point order; the
#: networks may read fewer).
FRAME_POINTS = 256


#: Neighbours a point links to (those nearer than the link distance) when finding the largest part.
PART_NEIGHBOURS = 8


def _main_part(points: np.ndarray) -> np.ndarray:
    """The points of the largest connected part (see :data:`LINK_FACTOR`), or all of them when that part
    has fewer than 8. Each point is linked to those of its :data:`PART_NEIGHBOURS` nearest within the
    link distance; the parts are found by spreading the smallest index along the links both ways with
    pointer jumping (a few passes over (N, 8) arrays; a sparse-graph library call costs more than the
    whole of it on 256 points)."""
    from scipy.spatial import cKDTree

    p = np.asarray(points, dtype=np.float64)
    n = len(p)
    if n < 8:
        return p
    d, nb = cKDTree(p).query(p, k=min(PART_NEIGHBOURS + 1, n))
    link = LINK_FACTOR * float(np.median(d[:, 3]))
    nb = np.where(d <= link, nb, np.arange(n)[:, None])  # links beyond the distance point to the point
    label = np.arange(n)
    while True:
        new = np.minimum(label, label[nb].min(axis=1))  # from its neighbours
        np.minimum.at(new, nb.ravel(), np.repeat(new, nb.shape[1]))  # to them
        new = new[new]  # pointer jumping
        if np.array_equal(new, label):
            break
        label = new
    keep = label == int(np.argmax(np.bincount(label)))
    return p[keep] if keep.sum() >= 8 else p


#: The part of a round object's height whose points are taken for its side: above the foot (a rounded
#: base), below the top (a bottle's shoulder and neck, a cup's rim and inside).
SIDE_BAND = (0.1, 0.6)


#: A round side's circle: RANSAC over this many triples of points (seeded: the same points give the same
#: frame), a point on the circle when within this distance of it (metres).
CIRCLE_TRIES, CIRCLE_INLIER = 64, 0.003


def _circle(p: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Least-squares circle (centre, radius) through (N, 2) points, or None."""
    A = np.column_stack([p, np.ones(len(p))])
    sol, *_ = np.linalg.lstsq(A, (p**2).sum(axis=1), rcond=None)
    c = sol[:2] / 2.0
    r2 = float(sol[2] + c @ c)
    return (c, float(np.sqrt(r2))) if r2 > 0 else None


def _circumcircles(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centres (T, 2) and radii (T,) of the circles through (T, 3, 2) point triples (inf for collinear)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    d = 2.0 * (a[:, 0] * (b[:, 1] - c[:, 1]) + b[:, 0] * (c[:, 1] - a[:, 1]) + c[:, 0] * (a[:, 1] - b[:, 1]))
    sa, sb, sc = (a**2).sum(1), (b**2).sum(1), (c**2).sum(1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ux = (sa * (b[:, 1] - c[:, 1]) + sb * (c[:, 1] - a[:, 1]) + sc * (a[:, 1] - b[:, 1])) / d
        uy = (sa * (c[:, 0] - b[:, 0]) + sb * (a[:, 0] - c[:, 0]) + sc * (b[:, 0] - a[:, 0])) / d
    centres = np.column_stack([ux, uy])
    radii = np.linalg.norm(a - centres, axis=1)
    radii[~np.isfinite(radii) | (np.abs(d) < 1e-15)] = np.inf
    return centres, radii


def distinct_triples(n: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 3) indices of ``count`` triples of three distinct numbers of ``0..n-1`` (n >= 3), each drawn
    uniformly, all at once: the second is the first plus 1..n-1 (mod n), the third one of the n-2 others."""
    if n < 3 or count < 0:
        raise InputError(
            f"distinct_triples: expected n >= 3 numbers and count >= 0 triples, got n={n}, count={count}"
        )
    a = rng.integers(0, n, count)
    b = (a + 1 + rng.integers(0, n - 1, count)) % n
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    c = rng.integers(0, n - 2, count)
    c = c + (c >= lo)
    c = c + (c >= hi)
    return np.column_stack([a, b, c])


def _round_centre(xy: np.ndarray, heights: np.ndarray) -> tuple[float, float]:
    """The axis of a round footprint: the circle through most points of the object's side
    (:data:`SIDE_BAND` of its height), which lie on its full circle however little of it the camera sees,
    found by RANSAC and refitted on its inliers; the smallest enclosing circle of the footprint where there
    are too few side points or no plausible circle. (The enclosing circle of an arc seen from one side is
    off the axis by up to 2 cm: the silhouette's edge pixels, part object part background, trail behind it
    and stay connected to it.)"""
    (cu, cv), r_enc = cv2.minEnclosingCircle(xy)
    lo, hi = float(heights.min()), float(heights.max())
    band = (heights > lo + SIDE_BAND[0] * (hi - lo)) & (heights < lo + SIDE_BAND[1] * (hi - lo))
    p = np.asarray(xy, dtype=np.float64)[band]
    if len(p) < 12:
        return float(cu), float(cv)
    tri = p[distinct_triples(len(p), CIRCLE_TRIES, np.random.default_rng(0))]  # (T, 3, 2)
    centres, radii = _circumcircles(tri)
    ok = np.isfinite(radii) & (radii >= 0.3 * r_enc) & (radii <= 1.5 * r_enc)
    best: np.ndarray | None = None
    if ok.any():
        dist = np.linalg.norm(p[None, :, :] - centres[ok][:, None, :], axis=2)  # (T', N)
        inliers = np.abs(dist - radii[ok][:, None]) < CIRCLE_INLIER
        best = inliers[int(np.argmax(inliers.sum(axis=1)))]  # the first of the most supported
    if best is None or best.sum() < 8:
        return float(cu), float(cv)
    fit = _circle(p[best])
    if fit is None or not 0.3 * r_enc <= fit[1] <= 1.5 * r_enc:
        return float(cu), float(cv)
    return float(fit[0][0]), float(fit[0][1])


def _footprint_2d(points: np.ndarray, origin: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    q = np.asarray(points, dtype=np.float64) - origin
    return np.column_stack([q @ x, q @ y])


def learning_frame(points: np.ndarray, T: np.ndarray, up: np.ndarray | None) -> tuple[np.ndarray, int]:
    """``(O, symmetry)``: the (4, 4) rigid transform ``O`` that turns an object's record frame ``T`` (camera
    frame) into the frame the networks learn in, ``T @ O``, and the footprint's symmetry.

    A record's PCA frame puts x on the largest spread whatever the object's shape, so a tall box has x
    vertical and a flat one z vertical, and a keypose in it means different things for different boxes.
    With the support plane's normal ``up`` (toward the camera) known, the learning frame is upright: z = up
    and x in the plane, from the footprint (the points projected on the plane):

    - round (:data:`SQUARE_FILL`; a bottle, a cup, a can): x the horizontal direction toward the camera
      (any turn is a symmetry);
    - square (:data:`ROUND_RATIO`; a box seen from above): x along the side of the smallest enclosing
      rectangle nearest the direction toward the camera (a quarter turn is a symmetry);
    - otherwise, elongated (:data:`ELONGATED_RATIO`) or rectangular: x the major axis, its sense that of
      the PCA axis it is closest to (the PCA frame's sign rules: a brush's x toward its tip).

    y = z x x. The origin is on the object's vertical axis at its lowest point: horizontally the centre of
    the footprint's smallest enclosing circle for a round footprint (the visible half of a bottle is an arc
    of its full circle), else of its smallest enclosing rectangle (a box seen from above and in front shows
    its top and one or two sides, whose centroid leans toward the camera); vertically the lowest of the
    points (the table under a resting object). The centroid of what the camera sees moves with the view
    and with occlusion by a centimetre or two, and a keypose learnt from it carries that as noise. Without
    ``up`` the record frame is kept (identity, no symmetry).
    """
    if up is None:
        return np.eye(4), NO_SYMMETRY
    n = np.asarray(up, dtype=np.float64)
    n = n / np.linalg.norm(n)
    R = np.asarray(T, dtype=np.float64)[:3, :3]
    origin = np.asarray(T, dtype=np.float64)[:3, 3]
    points = _main_part(points)
    q = points - origin
    q_up = q @ n
    lowest = float(np.min(q_up))
    q = q - np.outer(q @ n, n)
    w, V = np.linalg.eigh(q.T @ q / max(len(q), 1))
    e1 = V[:, 2]
    symmetry = NO_SYMMETRY
    toward = -origin - float(-origin @ n) * n  # toward the camera, in the plane
    if np.linalg.norm(toward) < 1e-9:
        toward = np.cross(n, np.array([1.0, 0.0, 0.0]))
    toward = toward / np.linalg.norm(toward)
    side = np.cross(n, toward)
    ratio2 = w[2] / max(w[1], 1e-12)
    xy = _footprint_2d(points, origin, toward, side).astype(np.float32)
    (ru, rv), (rw, rh), angle = cv2.minAreaRect(xy)
    centre = origin + float(ru) * toward + float(rv) * side
    fill = 1.0
    if ratio2 < ELONGATED_RATIO**2:
        fill = float(cv2.contourArea(cv2.convexHull(xy))) / max(rw * rh, 1e-12)
    if fill < SQUARE_FILL:  # curved: a bottle's or a cup's visible half is an arc, not a major axis
        symmetry = ANY_TURN
        e1 = toward
        cu, cv = _round_centre(xy, q_up)
        centre = origin + cu * toward + cv * side
    elif ratio2 < ROUND_RATIO**2:  # a square box
        symmetry = QUARTER_TURNS
        a = np.radians(angle)
        edge = np.cos(a) * toward + np.sin(a) * side
        candidates = [edge, np.cross(n, edge), -edge, -np.cross(n, edge)]
        e1 = max(candidates, key=lambda v: float(v @ toward))
    else:
        if ratio2 < ELONGATED_RATIO**2:  # a rectangle: its long side (PCA's axis leans to a diagonal when
            a = np.radians(angle)  # the sides seen below the top add to the spread)
            edge = np.cos(a) * toward + np.sin(a) * side
            across = np.cross(n, edge)
            q2 = q @ np.column_stack([edge, across])
            long_side = edge if np.ptp(q2[:, 0]) >= np.ptp(q2[:, 1]) else across
            e1 = long_side if float(long_side @ e1) >= 0 else -long_side
        c = R[:, int(np.argmax(np.abs(R.T @ e1)))]
        e1 = e1 * (1.0 if float(e1 @ c) >= 0 else -1.0)
    x = e1 - float(e1 @ n) * n
    x /= np.linalg.norm(x)
    Rl = np.column_stack([x, np.cross(n, x), n])
    offset = np.eye(4)
    offset[:3, :3] = R.T @ Rl
    offset[:3, 3] = R.T @ (centre + lowest * n - origin)
    return offset, symmetry


def keypose_vector(T: np.ndarray) -> np.ndarray:
    """(7,) float32 of a (4, 4) keypose: position / POSITION_SCALE, then the quaternion."""
    T = np.asarray(T, dtype=np.float64)
    return np.concatenate([T[:3, 3] / POSITION_SCALE, quat_from_rotation(T[:3, :3])]).astype(np.float32)


def keypose_matrix(v: np.ndarray) -> np.ndarray:
    """(4, 4) float64 keypose of a (7,) vector (inverse of :func:`keypose_vector`)."""
    v = np.asarray(v, dtype=np.float64)
    T = np.eye(4)
    T[:3, :3] = rotation_from_quat(v[3:])
    T[:3, 3] = v[:3] * POSITION_SCALE
    return T


@dataclass(frozen=True, eq=False)
class SceneTensors:
    """One scene's objects, ready for the networks.

    Attributes:
        points: (M, n, 3) float32 each object's points in its own frame / POINT_SCALE.
        crops: (M, 3, S, S) float32 colour crops in [0, 1].
        frames: (M, 4, 4) float32 the objects' frames in the camera (translation / POINT_SCALE).
        hand: Index of the hand (gripper) among the objects.
        tool: Index of the labelled tool, or -1 (an unlabelled scene).
        target: Index of the labelled target, or -1.
        keypose: (7,) float32 labelled keypose (see the module docstring), zeros when unlabelled.
        up: (3,) float32 the support plane's unit normal toward the camera (camera frame), if known.
        offsets: (M, 4, 4) float64 per object its learning frame in its record frame
            (:func:`learning_frame`; identity for the hand): a keypose learnt ``K`` is
            ``offsets[target] @ K @ inv(offsets[tool])`` between the records' frames.
        symmetry: (M,) int64 each object's footprint symmetry (:func:`learning_frame`).
    """

    points: Tensor
    crops: Tensor
    frames: Tensor
    hand: int
    tool: int = -1
    target: int = -1
    keypose: Tensor | None = None
    up: Tensor | None = None
    offsets: np.ndarray | None = None
    symmetry: np.ndarray | None = None

    @property
    def num_objects(self) -> int:
        return int(self.points.shape[0])


def hue_rotated(crops: Tensor, angles: Tensor) -> Tensor:
    """(M, 3, S, S) crops in [0, 1], each turned by its angle (radians) about the grey axis of RGB space
    (a hue rotation that keeps greys grey and brightness about the same), clipped to [0, 1]."""
    u = torch.full((3,), 3.0**-0.5, dtype=crops.dtype)
    c, s = torch.cos(angles).to(crops.dtype), torch.sin(angles).to(crops.dtype)
    cross = torch.tensor([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]], dtype=crops.dtype)
    R = (
        c[:, None, None] * torch.eye(3, dtype=crops.dtype)
        + s[:, None, None] * cross
        + (1.0 - c)[:, None, None] * torch.outer(u, u)
    )
    return torch.einsum("mij,mjhw->mihw", R, crops).clamp_(0.0, 1.0)


def recoloured(scene: SceneTensors, angles: Tensor) -> SceneTensors:
    """The scene with every object's crop hue-rotated by its angle (training augmentation: colours of the
    test objects are not those of the training objects, so hue must not be what identifies an object)."""
    return replace(scene, crops=hue_rotated(scene.crops, angles))


def lifted(scene: SceneTensors, objects: Sequence[int], height: float) -> SceneTensors:
    """The scene with some objects' frames raised by ``height`` metres along the plane normal (their points,
    in their own frames, and the keypose are unchanged): step 2's tool and the hand holding it, as a robot
    lifts them before step 2 is decided (training augmentation)."""
    if scene.up is None or height == 0.0 or not objects:
        return scene
    frames = scene.frames.clone()
    index = torch.as_tensor(list(objects), dtype=torch.long)
    frames[index, :3, 3] += scene.up * (height / POINT_SCALE)
    return replace(scene, frames=frames)


def scaled(scene: SceneTensors, factor: float) -> SceneTensors:
    """The scene made ``factor`` times larger about the camera: every object's points and position and the
    keypose's position (training augmentation: a size seen in training then says little by itself, and
    what is left to learn is how sizes compare; the test objects are larger than the training ones)."""
    if not (np.isfinite(factor) and factor > 0.0):
        raise InputError(f"scaled: expected a positive finite factor, got {factor}")
    if factor == 1.0:
        return scene
    frames = scene.frames.clone()
    frames[:, :3, 3] *= factor
    key = scene.keypose
    if key is not None:
        key = torch.cat([key[:3] * factor, key[3:]])
    return replace(scene, points=scene.points * factor, frames=frames, keypose=key)


def scene_tensors(
    points: Sequence[np.ndarray],
    crops: Sequence[np.ndarray],
    frames: Sequence[np.ndarray],
    hand: int,
    *,
    num_points: int,
    tool: int = -1,
    target: int = -1,
    T_target_tool: np.ndarray | None = None,
    up: np.ndarray | None = None,
    what: str = "scene",
) -> SceneTensors:
    """A scene's tensors from per-object (N_i, 3) camera-frame points (N_i >= num_points, farthest-point
    order), (S, S, 3) uint8 crops and (4, 4) frames."""
    m = len(points)
    if m < 2:
        raise InputError(f"{what}: expected at least two objects (a pair), got {m}")
    if not (len(crops) == len(frames) == m):
        raise InputError(f"{what}: {m} point sets, {len(crops)} crops and {len(frames)} frames")
    if not 0 <= hand < m:
        raise InputError(f"{what}: the hand's index {hand} is not among the {m} objects")
    local = np.empty((m, num_points, 3), dtype=np.float32)
    fr = np.empty((m, 4, 4), dtype=np.float32)
    offsets = np.repeat(np.eye(4)[None], m, axis=0)
    symmetry = np.zeros(m, dtype=np.int64)
    if up is not None:
        up = np.asarray(up, dtype=np.float64)
        if up.shape != (3,) or not np.all(np.isfinite(up)) or np.linalg.norm(up) < 1e-9:
            raise InputError(f"{what}: expected a finite (3,) plane normal, got {up!r}")
    for k, (p, T) in enumerate(zip(points, frames, strict=True)):
        p = np.asarray(p)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < num_points:
            raise InputError(
                f"{what}: object {k}: expected at least {num_points} (N, 3) points, got shape {p.shape}; "
                "label the demos with at least as many points per object as the network takes"
            )
        frame_points = p[: max(num_points, FRAME_POINTS)].astype(np.float64)
        p = frame_points[:num_points]
        if not np.all(np.isfinite(frame_points)):
            raise InputError(f"{what}: object {k}: its points hold NaN or infinite values")
        T = np.asarray(T, dtype=np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise InputError(f"{what}: object {k}: expected a finite (4, 4) frame, got shape {T.shape}")
        if k != hand:
            offsets[k], symmetry[k] = learning_frame(frame_points, T, up)
            T = T @ offsets[k]
        local[k] = ((p - T[:3, 3]) @ T[:3, :3]) / POINT_SCALE
        fr[k] = T
        fr[k, :3, 3] /= POINT_SCALE
    c = np.stack([np.asarray(x) for x in crops])
    if c.ndim != 4 or c.shape[-1] != 3 or c.dtype != np.uint8:
        raise InputError(f"{what}: expected (S, S, 3) uint8 crops, got {c.dtype} {c.shape[1:]}")
    key = None
    if T_target_tool is not None:
        if not (0 <= tool < m and 0 <= target < m):
            raise InputError(
                f"{what}: a keypose needs the tool's and the target's indices, got {tool}, {target}"
            )
        K = np.linalg.inv(offsets[target]) @ np.asarray(T_target_tool, dtype=np.float64) @ offsets[tool]
        key = torch.from_numpy(keypose_vector(K))
    return SceneTensors(
        points=torch.from_numpy(local),
        crops=torch.from_numpy(np.ascontiguousarray(c.transpose(0, 3, 1, 2))).float() / 255.0,
        frames=torch.from_numpy(fr),
        hand=int(hand),
        tool=int(tool),
        target=int(target),
        keypose=key,
        up=None if up is None else torch.as_tensor(np.asarray(up, dtype=np.float32)),
        offsets=offsets,
        symmetry=symmetry,
    )


def record_keypose(scene: SceneTensors, tool: int, target: int, K: np.ndarray) -> np.ndarray:
    """A keypose the networks put out between the learning frames of ``tool`` and ``target``, as the pose
    between their records' frames (what a :class:`catmanip.decision.Decision` holds)."""
    if scene.offsets is None:
        return np.asarray(K, dtype=np.float64)
    return np.asarray(
        scene.offsets[target] @ np.asarray(K, dtype=np.float64) @ np.linalg.inv(scene.offsets[tool])
    )


def record_tensors(
    objects: Sequence[Any],
    hand: int,
    num_points: int,
    *,
    tool: int = -1,
    target: int = -1,
    T_target_tool: np.ndarray | None = None,
    up: np.ndarray | None = None,
    what: str = "scene",
) -> SceneTensors:
    """The tensors of a scene's records (:class:`catmanip.labelling.LabelledObject` or alike: ``points``,
    ``crop``, ``T_camera_object``)."""
    return scene_tensors(
        [o.points for o in objects],
        [o.crop for o in objects],
        [o.T_camera_object for o in objects],
        hand,
        num_points=num_points,
        tool=tool,
        target=target,
        T_target_tool=T_target_tool,
        up=up,
        what=what,
    )


def carried_step(step2: Any, step1: Any) -> Any:
    """A labelled step 2 as a robot decides it (:func:`catmanip.learn.observe.carried_scene`): every object
    but the hand as recorded in the same demo's step 1 (the first frame, where nothing has moved and the
    hand hides nothing yet), the hand as recorded in step 2. Objects step 1 did not see keep their step-2
    record; objects step 1 saw and step 2 did not are added after the others. The keypose is between the
    tracks' frames, which are the same in both records, so it holds unchanged.

    The labeller records step 2 at the grasp frame, where the hand covers part of the tool (a brush's
    handle, a box's top): its visible footprint, and with it its learning frame, moves by centimetres from
    demo to demo, and a robot deciding step 2 sees the tool whole, as it saw it before the grasp.
    """
    if step2.step != 2 or step1.step != 1 or step1.demo != step2.demo:
        raise InputError(f"carried_step: expected demo {step2.demo!r}'s step 2 and its step 1")

    def track(o: Any) -> Any:
        return getattr(o, "track_id", None)

    first = {track(o): o for k, o in enumerate(step1.objects) if k != step1.hand and track(o) is not None}
    objects = [o if k == step2.hand else first.get(track(o), o) for k, o in enumerate(step2.objects)]
    seen = {track(o) for o in step2.objects}
    objects += [o for tid, o in first.items() if tid not in seen]
    return replace(step2, objects=tuple(objects))


def step_tensors(step: Any, num_points: int) -> SceneTensors:
    """The tensors of a labelled step (:class:`catmanip.labelling.LabelledStep`)."""
    return record_tensors(
        step.objects,
        step.hand,
        num_points,
        tool=step.tool,
        target=step.target,
        T_target_tool=step.T_target_tool,
        up=None if getattr(step, "T_camera_plane", None) is None else np.asarray(step.T_camera_plane)[:3, 2],
        what=f"demo '{step.demo}' step {step.step}",
    )


@dataclass(frozen=True, eq=False)
class Batch:
    """Scenes concatenated: their objects in one tensor each, and per scene its candidate pairs.

    Attributes:
        points, crops, frames: The objects of all scenes (concatenated in scene order).
        pair_tool, pair_target: (P,) global object indices of every candidate pair of every scene.
        pair_scene: (P,) the scene of each pair.
        label_pair: (B,) each scene's labelled pair, an index into all pairs (-1 unlabelled).
        keypose: (B, 7) labelled keyposes.
        key_symmetry: (B,) the labelled target's footprint symmetry (keyposes are learnt up to it).
        key_tool_flip: (B,) whether the labelled tool is the hand (a grasp is learnt up to a half turn).
        offsets: (B + 1,) the first object of each scene, and the total.
        hands: (B,) global index of each scene's hand.
    """

    points: Tensor
    crops: Tensor
    frames: Tensor
    pair_tool: Tensor
    pair_target: Tensor
    pair_scene: Tensor
    label_pair: Tensor
    keypose: Tensor
    offsets: Tensor
    key_symmetry: Tensor | None = None
    key_tool_flip: Tensor | None = None
    hands: Tensor | None = None

    @property
    def num_scenes(self) -> int:
        return int(self.label_pair.shape[0])


def candidate_pairs(scene: SceneTensors, step: int) -> list[tuple[int, int]]:
    """The (tool, target) candidates of a scene: step 1 the hand with every other object; step 2 every
    ordered pair of two other objects (the hand holds the tool and is neither)."""
    others = [k for k in range(scene.num_objects) if k != scene.hand]
    if step == 1:
        return [(scene.hand, j) for j in others]
    return [(i, j) for i in others for j in others if i != j]


def make_batch(scenes: Sequence[SceneTensors], step: int) -> Batch:
    """One batch of scenes of the same step."""
    if not scenes:
        raise InputError("make_batch: no scenes")
    pts: list[Tensor] = []
    crops: list[Tensor] = []
    frames: list[Tensor] = []
    keys: list[Tensor] = []
    pt: list[int] = []
    pg: list[int] = []
    ps: list[int] = []
    label: list[int] = []
    sym: list[int] = []
    flip: list[bool] = []
    hands: list[int] = []
    offsets = [0]
    for b, s in enumerate(scenes):
        base = offsets[-1]
        pairs = candidate_pairs(s, step)
        if not pairs:
            raise InputError(f"scene {b}: no candidate pair (objects: {s.num_objects})")
        first = len(pt)
        lab = -1
        for n, (i, j) in enumerate(pairs):
            pt.append(base + i)
            pg.append(base + j)
            ps.append(b)
            if (i, j) == (s.tool, s.target):
                lab = first + n
        label.append(lab)
        sym.append(
            int(s.symmetry[s.target]) if s.symmetry is not None and 0 <= s.target < s.num_objects else 0
        )
        flip.append(s.tool == s.hand and s.tool >= 0)
        hands.append(base + s.hand)
        keys.append(s.keypose if s.keypose is not None else torch.zeros(7))
        pts.append(s.points)
        crops.append(s.crops)
        frames.append(s.frames)
        offsets.append(base + s.num_objects)
    return Batch(
        points=torch.cat(pts),
        crops=torch.cat(crops),
        frames=torch.cat(frames),
        pair_tool=torch.tensor(pt),
        pair_target=torch.tensor(pg),
        pair_scene=torch.tensor(ps),
        label_pair=torch.tensor(label),
        keypose=torch.stack(keys),
        offsets=torch.tensor(offsets),
        key_symmetry=torch.tensor(sym, dtype=torch.long),
        key_tool_flip=torch.tensor(flip, dtype=torch.bool).reshape(-1),
        hands=torch.tensor(hands, dtype=torch.long),
    )
