# SPDX-License-Identifier: BSD-3-Clause
"""Following the objects of a demonstration through its frames, the hand among them.

A demonstration is recorded by a camera that does not move, and in it only the demonstrator's hand and
the object it carries move; everything else rests. Tracking uses that:

- **Resting objects keep their pixels.** Each object of the first frame (a segment of
  :func:`catmanip.perception.segment_objects`) keeps its pixel set and the depth it had there. In a later
  frame each of its pixels is *the same* (depth within :data:`DEPTH_TOLERANCE`), *covered* (something
  nearer the camera: the hand passing in front) or *vacated* (farther: the table or the background shows
  where the object was). The object is seen through its same pixels, keeps its id through any occlusion,
  and has *moved* when more than :data:`VACATED_FRACTION` of its pixels are vacated.
- **What moves is the rest.** The object pixels of a frame that no resting object explains form the
  moving part: the hand (which splits into pieces or merges with what it touches, unlike a segment), and
  after the grasp the hand with the object it holds.
- **The hand** is what moves first: the objects of the first frame that move in the first frame anything
  moves (a hand's palm and fingers may come out as two segments: pieces that move together are one).
- **Rigid registration** (:func:`register`, point-to-point ICP from many starting rotations) gives the
  moving bodies' poses where labels need them: the hand at the grasp, the hand and the held object as one
  rigid body while it is carried (:class:`Carry`).

A segment that appears later away from the moving part (an object uncovered) becomes a new resting object
once it has been seen in two frames in a row.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from catmanip.perception import pca_frame

#: Depth difference (metres) within which a pixel still shows its resting object.
DEPTH_TOLERANCE = 0.012
#: An object has moved when more than this fraction of its pixels are vacated.
VACATED_FRACTION = 0.3
#: A point within this distance of a model surface is an inlier (metres).
INLIER_DISTANCE = 0.006
#: Radii of ICP's correspondence search, coarse to fine (metres).
ICP_RADII = (0.03, 0.015, 0.008, 0.005)
ICP_ITERATIONS = 4
#: Points used to compare starting rotations, and rotations tried (radians) about each axis.
COARSE_POINTS = 200
SEARCH_ANGLES = tuple(np.radians([-30.0, 30.0]))
#: Voxel of the registration models (metres).
MODEL_VOXEL = 0.005
#: A segment's unexplained pixels count as moving when at least this many (or half the segment).
MIN_MOVING_PIXELS = 400
#: Segments (pixels) smaller than this are not new objects.
MIN_NEW_PIXELS = 150
#: Gate of the assignment of new segments to lost objects: centroid distance (metres).
REFIND_DISTANCE = 0.05


def _kabsch(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """The rigid T minimizing sum |T src - dst|^2 ((N, 3) each), as (4, 4)."""
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    H = (src - cs).T @ (dst - cd)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = cd - R @ cs
    return T


def transform(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(N, 3) points ``p`` moved by the (4, 4) pose ``T``."""
    return p @ T[:3, :3].T + T[:3, 3]


def inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid (4, 4) pose."""
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def motion(A: np.ndarray, B: np.ndarray) -> tuple[float, float]:
    """Translation (metres) and rotation (radians) between two poses."""
    d = inverse(A) @ B
    c = (np.trace(d[:3, :3]) - 1.0) / 2.0
    return float(np.linalg.norm(B[:3, 3] - A[:3, 3])), float(np.arccos(np.clip(c, -1.0, 1.0)))


def register(
    tree: cKDTree,
    model: np.ndarray,
    observed: np.ndarray,
    T_init: np.ndarray,
    radii: tuple[float, ...] = ICP_RADII,
    iterations: int = ICP_ITERATIONS,
) -> tuple[np.ndarray, int]:
    """Point-to-point ICP of a model onto observed points.

    Args:
        tree: kd-tree of ``model``.
        model: (M, 3) float64 model points, in the model's frame.
        observed: (N, 3) float64 points, camera frame.
        T_init: (4, 4) initial pose of the model's frame in the camera frame.
        radii: Correspondence search radii, coarse to fine (metres).
        iterations: Iterations at each radius (fewer once the fit stops moving).

    Returns:
        The fitted pose and its number of inliers (observed points within :data:`INLIER_DISTANCE` of the
        model).
    """
    T = T_init.copy()
    if len(observed) < 3:
        return T, 0
    for radius in radii:
        for _ in range(iterations):
            d, j = tree.query(transform(inverse(T), observed), distance_upper_bound=radius)
            ok = np.isfinite(d)
            if ok.sum() < 6:
                break
            T_new = _kabsch(model[j[ok]], observed[ok])
            step_t, step_r = motion(T, T_new)
            T = T_new
            if step_t < 2e-4 and step_r < 2e-3:
                break
    d, _ = tree.query(transform(inverse(T), observed), distance_upper_bound=INLIER_DISTANCE)
    return T, int(np.isfinite(d).sum())


def _rotations_about(centre: np.ndarray, angles: tuple[float, ...]) -> list[np.ndarray]:
    out = []
    for axis in np.eye(3):
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        for a in angles:
            R = np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K
            T = np.eye(4)
            T[:3, :3] = R
            T[:3, 3] = centre - R @ centre
            out.append(T)
    return out


def voxel_model(points: np.ndarray, voxel: float = MODEL_VOXEL) -> np.ndarray:
    """One point per occupied voxel of edge ``voxel`` (metres): a model for :func:`register`."""
    points = points[np.isfinite(points).all(axis=1)]
    keys = np.floor(points / voxel).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return points[np.sort(first)]


def register_search(
    model: np.ndarray,
    observed: np.ndarray,
    T_init: np.ndarray | list[np.ndarray],
    *,
    angles: tuple[float, ...] = SEARCH_ANGLES,
    tree: cKDTree | None = None,
) -> tuple[np.ndarray, int]:
    """ICP from each initial pose in ``T_init`` and from rotations of the first about the observed centroid
    (each camera axis, each of ``angles``); the start with the most inliers on a subsample of the points is
    refined on all of them."""
    tree = tree if tree is not None else cKDTree(model)
    inits = T_init if isinstance(T_init, list) else [T_init]
    if len(observed) < 3:
        return inits[0].copy(), 0
    coarse = observed[:: max(1, -(-len(observed) // COARSE_POINTS))]
    centre = observed.mean(axis=0)
    starts = list(inits) + [R @ inits[0] for R in _rotations_about(centre, angles)]
    best = (-1, inits[0])
    for k, T0 in enumerate(starts):
        T, n = register(tree, model, coarse, T0, radii=(0.03, 0.012), iterations=3)
        if n - (0 if k < len(inits) else 1) > best[0]:
            best = (n, T)
    return register(tree, model, observed, best[1], radii=(0.012, 0.006, 0.004), iterations=4)


def _axis_angle(axis: np.ndarray, a: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


def register_agent(
    model: np.ndarray, observed: np.ndarray, plane_normal: np.ndarray, *, keep: int = 4
) -> tuple[np.ndarray, int]:
    """Global registration of an agent's model (its points in its grasp frame: +z the approach) onto its
    points in another frame, wherever it turned: ICP from approach directions tilted 0, 30 and 55 degrees
    from straight down (every 30 degrees around), each with rolls every 30 degrees about the approach,
    placed on the observed centroid; the ``keep`` best on a subsample are refined on all points.

    Returns:
        ``T_camera_grasp`` (the model's frame) and its inliers.
    """
    tree = cKDTree(model)
    coarse = observed[:: max(1, -(-len(observed) // 150))]
    centre = observed.mean(axis=0)
    n = np.asarray(plane_normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    down = -n
    side = np.cross(n, [1.0, 0.0, 0.0])
    if np.linalg.norm(side) < 1e-6:
        side = np.cross(n, [0.0, 1.0, 0.0])
    side /= np.linalg.norm(side)
    approaches = [down]
    for tilt in np.radians([30.0, 55.0]):
        for az in np.radians(np.arange(0.0, 360.0, 30.0)):
            axis = _axis_angle(n, az) @ side
            approaches.append(_axis_angle(axis, tilt) @ down)
    model_centre = model.mean(axis=0)
    scored = []
    for z in approaches:
        x0 = np.cross([0.0, 0.0, 1.0], z) if abs(z[2]) < 0.9 else np.cross([0.0, 1.0, 0.0], z)
        x0 /= np.linalg.norm(x0)
        for roll in np.radians(np.arange(0.0, 360.0, 30.0)):
            x = _axis_angle(z, roll) @ x0
            R = np.column_stack([x, np.cross(z, x), z])
            T = np.eye(4)
            T[:3, :3] = R
            T[:3, 3] = centre - R @ model_centre
            T, inl = register(tree, model, coarse, T, radii=(0.03, 0.012), iterations=2)
            scored.append((inl, T))
    scored.sort(key=lambda e: -e[0])
    best_T, best_n = scored[0][1], -1
    for _, T in scored[:keep]:
        T, inl = register(tree, model, observed, T, radii=(0.012, 0.006, 0.004), iterations=4)
        if inl > best_n:
            best_T, best_n = T, inl
    return best_T, best_n


@dataclass
class RestingObject:
    """An object at rest: its pixels and their depths when first seen, and its PCA frame then.

    Attributes:
        track_id: Id, stable over the demo.
        first_frame: The frame it was first seen in.
        pixels: (K,) int64 row-major pixel indices.
        depth: (K,) float64 depth of those pixels then (metres, camera z).
        points: (K, 3) float64 its points then, camera frame.
        colors: (K, 3) uint8 their colours.
        T_camera_object: (4, 4) its PCA frame then (signs by the support normal).
        extents: (3,) its size along the PCA axes.
        moved_frame: The first frame it had moved in (more than :data:`VACATED_FRACTION` vacated), or None.
    """

    track_id: int
    first_frame: int
    pixels: np.ndarray
    depth: np.ndarray
    points: np.ndarray
    colors: np.ndarray
    T_camera_object: np.ndarray
    extents: np.ndarray
    moved_frame: int | None = None
    visible: dict[int, np.ndarray] = field(default_factory=dict)
    vacated: dict[int, float] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class FrameData:
    """One frame as tracking sees it.

    Attributes:
        points: (H * W, 3) float64 camera-frame points (NaN where invalid).
        objects: (H * W,) bool, the pixels segmentation put on objects.
        labels: (H * W,) int32 segment labels (-1 elsewhere).
    """

    points: np.ndarray
    objects: np.ndarray
    labels: np.ndarray


class SceneTracker:
    """Tracks a demonstration's resting objects and its moving part frame by frame (module docstring).

    Args:
        plane_normal: (3,) unit support normal toward the camera.
    """

    def __init__(self, plane_normal: np.ndarray) -> None:
        self.plane_normal = np.asarray(plane_normal, dtype=np.float64)
        self.objects: list[RestingObject] = []
        self.moving: dict[int, np.ndarray] = {}
        self._pending: dict[int, tuple[int, np.ndarray]] = {}
        self._next_id = 0

    def _add(self, frame: int, fd: FrameData, pixels: np.ndarray, colors: np.ndarray) -> RestingObject:
        pts = fd.points[pixels]
        pca = pca_frame(pts.astype(np.float32), up=self.plane_normal)
        obj = RestingObject(
            track_id=self._next_id,
            first_frame=frame,
            pixels=pixels,
            depth=pts[:, 2].copy(),
            points=pts,
            colors=colors[pixels],
            T_camera_object=np.asarray(pca.T_camera_object, dtype=np.float64),
            extents=np.asarray(pca.extents, dtype=np.float64),
        )
        obj.visible[frame] = pixels
        obj.vacated[frame] = 0.0
        self._next_id += 1
        self.objects.append(obj)
        return obj

    def step(self, frame: int, fd: FrameData, colors: np.ndarray) -> None:
        """Tracks one frame. ``colors``: (H * W, 3) uint8 (only new objects read it)."""
        self._colors = colors
        if frame == 0:
            self._z0 = fd.points[:, 2].copy()
            self._z0[~np.isfinite(self._z0)] = np.inf
            for s in np.unique(fd.labels[fd.objects]):
                pix = np.flatnonzero(fd.labels == s)
                if len(pix) >= MIN_NEW_PIXELS:
                    self._add(frame, fd, pix, colors)
            self.moving[frame] = np.zeros(0, dtype=np.int64)
            return
        explained = np.zeros(len(fd.objects), dtype=bool)
        z = fd.points[:, 2]
        for obj in self.objects:
            if obj.first_frame >= frame:
                continue
            now = z[obj.pixels]
            valid = np.isfinite(now)
            same = valid & (np.abs(now - obj.depth) < DEPTH_TOLERANCE) & fd.objects[obj.pixels]
            vacated = valid & (now > obj.depth + DEPTH_TOLERANCE)
            # Of the pixels not covered by something in front: the share that shows what is behind.
            frac = float(vacated.sum()) / max(1, int(vacated.sum() + same.sum()))
            obj.vacated[frame] = frac
            if obj.moved_frame is None and frac > VACATED_FRACTION:
                obj.moved_frame = frame
            if obj.moved_frame is None or frac <= VACATED_FRACTION:
                obj.visible[frame] = obj.pixels[same]
                explained[obj.pixels[same]] = True
            else:
                obj.visible[frame] = np.zeros(0, dtype=np.int64)
        rest = fd.objects & ~explained
        self._adopt_revealed(frame, fd, rest, explained)
        # Keep what a segment leaves unexplained in bulk: a resting object's silhouette pixels whose depth
        # flickers are not motion.
        labels = fd.labels[rest]
        keep = np.zeros(len(labels), dtype=bool)
        total = np.bincount(fd.labels[fd.objects])
        left = np.bincount(labels, minlength=len(total))
        for seg in np.flatnonzero(left):
            if left[seg] >= MIN_MOVING_PIXELS or left[seg] >= 0.5 * total[seg]:
                keep |= labels == seg
        idx = np.flatnonzero(rest)
        rest[idx[~keep]] = False
        self.moving[frame] = np.flatnonzero(rest)
        self._new_objects(frame, fd, rest, colors)

    def _adopt_revealed(self, frame: int, fd: FrameData, rest: np.ndarray, explained: np.ndarray) -> None:
        """Pixels of a resting object that something (the hand at rest) covered in the first frame: now
        farther than then, in a segment made mostly of that object's pixels, they join it."""
        z = fd.points[:, 2]
        revealed = rest & np.isfinite(z) & (z > self._z0 + 2 * DEPTH_TOLERANCE)
        if not revealed.any():
            return
        owner = np.full(len(z), -1, dtype=np.int64)
        for k, obj in enumerate(self.objects):
            vis = obj.visible.get(frame)
            if vis is not None and len(vis):
                owner[vis] = k
        for seg in np.unique(fd.labels[revealed]):
            in_seg = fd.labels == seg
            owners = owner[in_seg & explained]
            if len(owners) == 0:
                continue
            k = int(np.bincount(owners[owners >= 0]).argmax()) if (owners >= 0).any() else -1
            if k < 0:
                continue
            obj = self.objects[k]
            new = np.flatnonzero(in_seg & revealed)
            obj.pixels = np.concatenate([obj.pixels, new])
            obj.depth = np.concatenate([obj.depth, z[new]])
            obj.points = np.vstack([obj.points, fd.points[new]])
            obj.colors = np.vstack([obj.colors, self._colors[new]])
            obj.visible[frame] = np.concatenate([obj.visible[frame], new])
            explained[new] = True
            rest[new] = False

    def _new_objects(self, frame: int, fd: FrameData, rest: np.ndarray, colors: np.ndarray) -> None:
        """Segments wholly unexplained and away from the moving part, seen twice in a row, are new objects."""
        if not self.objects:
            return
        candidates = []
        for s in np.unique(fd.labels[rest]):
            pix = np.flatnonzero(rest & (fd.labels == s))
            if len(pix) < MIN_NEW_PIXELS or len(pix) < 0.9 * np.sum(fd.labels == s):
                continue
            candidates.append(pix)
        # A candidate must repeat the previous frame's (same place, by an assignment with gating).
        previous = list(self._pending.values())
        self._pending = {}
        if not candidates:
            return
        centres = [fd.points[p].mean(axis=0) for p in candidates]
        if previous:
            cost = np.full((len(candidates), len(previous)), 1e6)
            for i, c in enumerate(centres):
                for j, (_, prev) in enumerate(previous):
                    d = float(np.linalg.norm(c - prev))
                    if d < 0.01:
                        cost[i, j] = d
            rows, cols = linear_sum_assignment(cost)
            confirmed = {i for i, j in zip(rows, cols, strict=True) if cost[i, j] < 1e6}
        else:
            confirmed = set()
        for i, pix in enumerate(candidates):
            if i in confirmed and not self._near_moving(frame, fd, pix):
                self._add(frame, fd, pix, colors)
            else:
                self._pending[i] = (frame, centres[i])

    def _near_moving(self, frame: int, fd: FrameData, pix: np.ndarray) -> bool:
        moving = self.moving.get(frame - 1, np.zeros(0, dtype=np.int64))
        if len(moving) == 0:
            return False
        pts = fd.points[moving]
        pts = pts[np.isfinite(pts).all(axis=1)]
        if len(pts) == 0:
            return False
        d, _ = cKDTree(pts).query(
            fd.points[pix][:: max(1, len(pix) // 200)], distance_upper_bound=REFIND_DISTANCE
        )
        return bool(np.isfinite(d).any())
