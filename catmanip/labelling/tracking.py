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
- **The hand** floats: an object whose lowest points are more than :data:`FLOATING` above the table when
  first seen rests on nothing but the demonstrator. It moves when its pixels change either way (a hand
  coming toward the camera covers itself) and is part of the moving part from then on; its pieces (a palm
  and fingers that came out as two segments) move together.
- **Rigid following** (:func:`track_rigid`: point-to-plane ICP with a model that grows as new sides
  turn toward the camera, starts ranked by inliers of agreeing chromaticity, point-to-point ICP taken
  where it explains clearly more points) gives the moving bodies' poses: the hand from its first frame to
  the grasp, then the hand and the object it holds as one body.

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
#: A floating object closer than this to the largest floating one (metres) is a piece of the hand (a palm
#: and its fingers may come out as two segments); one farther away is an object seen by its top alone.
HAND_PIECE_GAP = 0.08
#: A floating object (the hand) has moved when more than this fraction of its pixels changed: nothing
#: but the demonstrator holds it up, so a change is a motion, not a resting object's flicker.
FLOATING_CHANGED = 0.1
#: :func:`track_rigid` also tries point-to-point ICP (from the centroid-shifted start, and on all points
#: from the best start) and takes its pose when it explains this many times the points of the best
#: point-to-plane pose: on a hand's palm, the normals of thin fingers and edges can hold point-to-plane in
#: a pose 2 cm off that point-to-point leaves.
P2P_MARGIN = 1.05
#: Uncovered pixels (and share of an object's pixels) needed to tell whether it left its place.
MIN_UNCOVERED = 30
MIN_UNCOVERED_FRACTION = 0.1
#: An object whose lowest points are this far above the support plane floats (metres).
FLOATING = 0.03
#: A point within this distance of a model surface is an inlier (metres).
INLIER_DISTANCE = 0.006
#: While carried: rotations tried (radians) when the predictions explain less than this share of points.
CARRY_ANGLES = tuple(np.radians([-40.0, -20.0, 20.0, 40.0]))
SEARCH_BELOW = 0.7
#: Correspondence radii (metres) of the coarse registrations that compare starts.
COARSE_RADII = (0.05, 0.03, 0.012)
#: Largest chromaticity difference of two points of the same surface.
CHROMA_GATE = 0.06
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


def model_normals(
    model: np.ndarray, k: int = 12, *, tree: cKDTree | None = None, start: int = 0
) -> np.ndarray:
    """(M - start, 3) unit normals of a model's points from index ``start`` on: the least-variance axis of
    each point's ``k`` neighbours among all of them (``tree``: a kd-tree of ``model``, built if None)."""
    k = min(k, len(model))
    tree = tree if tree is not None else cKDTree(model)
    _, idx = tree.query(model[start:], k=k)
    nb = model[idx] - model[idx].mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", nb, nb)
    _, vecs = np.linalg.eigh(cov)
    return vecs[:, :, 0]


def register_plane(
    tree: cKDTree,
    model: np.ndarray,
    normals: np.ndarray,
    observed: np.ndarray,
    T_init: np.ndarray,
    radii: tuple[float, ...] = ICP_RADII,
    iterations: int = ICP_ITERATIONS,
) -> tuple[np.ndarray, int]:
    """Point-to-plane ICP (linearized, one small rotation per iteration): like :func:`register`, but each
    pair costs its distance along the model point's normal, so that partial views slide into place
    instead of being pulled by the sides the model lacks.

    Each iteration solves the 6x6 normal equations of the linearized problem by least squares (directions
    the points leave free, such as sliding along a single flat face, get no motion).
    """
    T = T_init.copy()
    if len(observed) < 6:
        return T, 0
    for radius in radii:
        for _ in range(iterations):
            R, t = T[:3, :3], T[:3, 3]
            local = (observed - t) @ R
            d, j = tree.query(local, distance_upper_bound=radius)
            ok = d < np.inf
            if np.count_nonzero(ok) < 12:
                break
            p = local[ok]
            jj = j[ok]
            n = normals[jj]
            # The small motion (w, t) of the observed points (model frame) onto the model's tangent planes:
            # rows [p x n, n], right-hand side -(p - q) . n.
            A = np.empty((len(p), 6))
            A[:, 0] = p[:, 1] * n[:, 2] - p[:, 2] * n[:, 1]
            A[:, 1] = p[:, 2] * n[:, 0] - p[:, 0] * n[:, 2]
            A[:, 2] = p[:, 0] * n[:, 1] - p[:, 1] * n[:, 0]
            A[:, 3:] = n
            b = -np.einsum("ij,ij->i", p - model[jj], n)
            x = np.linalg.lstsq(A.T @ A, A.T @ b, rcond=1e-10)[0]
            w, dt = x[:3], x[3:]
            angle = float(np.linalg.norm(w))
            Rd = _axis_angle(w, angle) if angle > 1e-12 else np.eye(3)
            # local' = Rd local + dt  =>  observed = T D^-1 local'
            T_new = np.eye(4)
            T_new[:3, :3] = R @ Rd.T
            T_new[:3, 3] = t - T_new[:3, :3] @ dt
            T = T_new
            if angle < 2e-3 and float(np.linalg.norm(dt)) < 2e-4:
                break
    d, _ = tree.query((observed - T[:3, 3]) @ T[:3, :3], distance_upper_bound=INLIER_DISTANCE)
    return T, int(np.count_nonzero(d < np.inf))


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


def voxel_model(points: np.ndarray, voxel: float = MODEL_VOXEL, *, colors: np.ndarray | None = None):
    """One point per occupied voxel of edge ``voxel`` (metres): a model for :func:`register` (and the
    colours of those points when ``colors`` is given)."""
    ok = np.isfinite(points).all(axis=1)
    keys = np.floor(points[ok] / voxel).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    first = np.sort(first)
    if colors is None:
        return points[ok][first]
    return points[ok][first], colors[ok][first]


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


def rotation_grid(directions: int = 40, rolls: int = 12) -> list[np.ndarray]:
    """Rotations spread over SO(3): their +z axes on a Fibonacci sphere of ``directions`` points, each with
    ``rolls`` turns about it."""
    out = []
    golden = np.pi * (3.0 - np.sqrt(5.0))
    for i in range(directions):
        zc = 1.0 - 2.0 * (i + 0.5) / directions
        r = np.sqrt(max(0.0, 1.0 - zc * zc))
        z = np.array([r * np.cos(golden * i), r * np.sin(golden * i), zc])
        x0 = np.cross([0.0, 0.0, 1.0], z) if abs(zc) < 0.9 else np.cross([0.0, 1.0, 0.0], z)
        x0 /= np.linalg.norm(x0)
        for k in range(rolls):
            x = _axis_angle(z, 2.0 * np.pi * k / rolls) @ x0
            out.append(np.column_stack([x, np.cross(z, x), z]))
    return out


def chroma(colors: np.ndarray) -> np.ndarray:
    """(N, 3) uint8 RGB to (N, 3) float chromaticity (r, g, b) / (r + g + b): colour without brightness, so
    that a face turned away from the light keeps its colour."""
    c = np.asarray(colors, dtype=np.float64) + 1.0
    return c / c.sum(axis=1, keepdims=True)


def register_global(
    model: np.ndarray,
    observed: np.ndarray,
    rotations: list[np.ndarray],
    *,
    model_colors: np.ndarray | None = None,
    colors: np.ndarray | None = None,
    extra: list[np.ndarray] | None = None,
    keep: int = 6,
) -> tuple[np.ndarray, int]:
    """Registration wherever the model turned: ICP from each rotation of ``rotations`` (about the model's
    centroid, placed on the observed centroid) and from each pose of ``extra``; the ``keep`` best on a
    subsample are refined on all points. With colours (uint8 RGB of the model's and the observed points),
    starts are ranked by the inliers whose chromaticities agree (within :data:`CHROMA_GATE`), so that a
    pose that lays the held object's points on the hand's loses. Returns the pose and its inliers."""
    tree = cKDTree(model)
    step = max(1, -(-len(observed) // 200))
    coarse = observed[::step]
    use_color = model_colors is not None and colors is not None
    if use_color:
        assert model_colors is not None and colors is not None
        model_chroma = chroma(model_colors)
        obs_chroma = chroma(colors)
        coarse_chroma = obs_chroma[::step]

    def score(T: np.ndarray, pts: np.ndarray, pts_chroma: np.ndarray | None) -> int:
        d, j = tree.query(transform(inverse(T), pts), distance_upper_bound=INLIER_DISTANCE)
        ok = np.isfinite(d)
        if pts_chroma is not None:
            jj = np.where(ok, j, 0)
            ok &= np.linalg.norm(pts_chroma - model_chroma[jj], axis=1) < CHROMA_GATE
        return int(ok.sum())

    centre = observed.mean(axis=0)
    model_centre = model.mean(axis=0)
    starts = list(extra or [])
    for R in rotations:
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = centre - R @ model_centre
        starts.append(T)
    scored = []
    for T in starts:
        T, _inl = register(tree, model, coarse, T, radii=(0.03, 0.012), iterations=3)
        scored.append((score(T, coarse, coarse_chroma if use_color else None), T))
    scored.sort(key=lambda e: -e[0])
    best_T, best_n = scored[0][1], -1
    for _, T in scored[:keep]:
        T, _ = register(tree, model, observed, T, radii=(0.012, 0.006, 0.004), iterations=4)
        n = score(T, observed, obs_chroma if use_color else None)
        if n > best_n:
            best_T, best_n = T, n
    return best_T, best_n


_TRACE: list | None = None

#: Two poses closer than this (metres, radians) are the same start for :func:`track_rigid`.
SAME_POSE = (0.001, np.radians(0.5))


def _same_pose(A: np.ndarray, B: np.ndarray) -> bool:
    t, r = motion(A, B)
    return t < SAME_POSE[0] and r < SAME_POSE[1]


def track_rigid(
    model: np.ndarray,
    model_colors: np.ndarray,
    frames: list[tuple[np.ndarray, np.ndarray]],
    T_start: np.ndarray,
) -> list[tuple[np.ndarray, int]]:
    """Follows one rigid body through frames: point-to-plane ICP (:func:`register_plane`) from where its
    last motion would take it and from where it was, and, when neither explains :data:`SEARCH_BELOW` of
    the points, from rotations of the prediction (:data:`CARRY_ANGLES`); starts are ranked by the inliers
    whose chromaticities agree. The model takes in each frame's points at the pose found (voxel
    :data:`MODEL_VOXEL`), so that the sides it turns toward the camera are in it the next time.

    Args:
        model: (M, 3) points in the body's frame; model_colors: (M, 3) uint8.
        frames: Per frame, its (N, 3) observed points (camera frame) and (N, 3) uint8 colours.
        T_start: (4, 4) the body's pose before the first frame.

    Returns:
        Per frame, the pose found and its inliers.
    """
    T, velocity = T_start.copy(), np.eye(4)
    out = []
    tree = cKDTree(model)
    normals = model_normals(model)
    model_chroma = chroma(model_colors)
    seen_last = model
    for obs, cols in frames:
        if len(obs) < 30:
            out.append((T.copy(), 0))
            velocity = np.eye(4)
            continue
        obs_chroma = chroma(cols)
        step = max(1, len(obs) // 200)
        coarse, coarse_chroma = obs[::step], obs_chroma[::step]

        def score(
            P: np.ndarray,
            pts: np.ndarray,
            ch: np.ndarray,
            tree: cKDTree = tree,
            mc: np.ndarray = model_chroma,
        ) -> int:
            d, j = tree.query(transform(inverse(P), pts), distance_upper_bound=INLIER_DISTANCE)
            ok = np.isfinite(d)
            ok &= np.linalg.norm(ch - mc[np.where(ok, j, 0)], axis=1) < CHROMA_GATE
            return int(ok.sum())

        predicted = velocity @ T
        # Also from the prediction moved so that the model's points seen last time land on this frame's
        # centroid (a fast lift or carry outruns the prediction).
        shifted = predicted.copy()
        shifted[:3, 3] += obs.mean(axis=0) - transform(predicted, seen_last).mean(axis=0)
        scored = []
        starts: list[np.ndarray] = []
        for start in (predicted, T, shifted):
            if all(not _same_pose(start, Q) for Q in starts):
                starts.append(start)
        for start in starts:
            P, _ = register_plane(tree, model, normals, coarse, start, radii=COARSE_RADII, iterations=4)
            scored.append((score(P, coarse, coarse_chroma), P))
        P, _ = register(tree, model, coarse, shifted, radii=COARSE_RADII, iterations=6)
        scored.append((score(P, coarse, coarse_chroma), P))
        if max(e[0] for e in scored) < SEARCH_BELOW * len(coarse):
            for R in _rotations_about(obs.mean(axis=0), CARRY_ANGLES):
                P, _ = register_plane(
                    tree, model, normals, coarse, R @ predicted, radii=(0.03, 0.012), iterations=4
                )
                scored.append((score(P, coarse, coarse_chroma), P))
        scored.sort(key=lambda e: -e[0])
        # The three best distinct starts are refined on all points (starts that converged to the same
        # pose, within SAME_POSE, are refined once).
        distinct: list[np.ndarray] = []
        for _, P in scored:
            if all(not _same_pose(P, Q) for Q in distinct):
                distinct.append(P)
            if len(distinct) == 3:
                break
        best_T, best_n = T, -1
        for P0 in distinct:
            P, _ = register_plane(tree, model, normals, obs, P0, radii=(0.012, 0.006, 0.004), iterations=6)
            n = score(P, obs, obs_chroma)
            if n > best_n:
                best_T, best_n = P, n
        P, _ = register(tree, model, obs, distinct[0], radii=(0.012, 0.006, 0.004), iterations=6)
        n = score(P, obs, obs_chroma)
        if n > P2P_MARGIN * best_n:
            best_T, best_n = P, n
        velocity, T = best_T @ inverse(T), best_T
        seen_last = transform(inverse(T), obs)
        if _TRACE is not None:
            _TRACE.append((len(obs), best_n, len(scored), [e[0] for e in scored[:4]], len(model)))
        out.append((T.copy(), best_n))
        # Grow the model with the points it does not explain yet.
        local = transform(inverse(T), obs)
        d, _ = tree.query(local, distance_upper_bound=MODEL_VOXEL)
        new = ~np.isfinite(d)
        if new.sum() >= 10:
            grown, model_colors = voxel_model(
                np.vstack([model, local[new]]), colors=np.vstack([model_colors, cols[new]])
            )
            tree = cKDTree(grown)
            # The voxel model keeps the points it had, in their order, and appends the new ones: the
            # normals of the points it had are kept.
            if np.array_equal(grown[: len(model)], model):
                normals = np.vstack([normals, model_normals(grown, tree=tree, start=len(model))])
            else:
                normals = model_normals(grown, tree=tree)
            model = grown
            model_chroma = chroma(model_colors)
    return out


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
        moved_frame: The first frame it had moved in (more than :data:`VACATED_FRACTION` vacated; for a
            floating object, changed), or None.
        floating: Whether its lowest points were more than :data:`FLOATING` above the support plane when
            first seen (nothing rests in the air: the demonstrator's hand).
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
    floating: bool = False
    visible: dict[int, np.ndarray] = field(default_factory=dict)
    vacated: dict[int, float] = field(default_factory=dict)


def hand_pieces(floating: list[RestingObject]) -> list[RestingObject]:
    """Of objects that float, the hand: the largest (most pixels) first, then the others within
    :data:`HAND_PIECE_GAP` of it (a palm and its fingers may come out as two segments)."""
    if not floating:
        return []
    main = max(floating, key=lambda o: len(o.pixels))
    tree = cKDTree(main.points)
    return [main] + [
        o for o in floating if o is not main and float(np.min(tree.query(o.points, k=1)[0])) < HAND_PIECE_GAP
    ]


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
        plane: (4,) the support plane's coefficients (unit normal toward the camera).
    """

    def __init__(self, plane: np.ndarray) -> None:
        self.plane = np.asarray(plane, dtype=np.float64)
        self.plane_normal = self.plane[:3]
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
            floating=bool(np.percentile(pts @ self.plane[:3] + self.plane[3], 2.0) > FLOATING),
        )
        obj.visible[frame] = pixels
        obj.vacated[frame] = 0.0
        self._next_id += 1
        self.objects.append(obj)
        return obj

    def _one_floating_body(self) -> None:
        """Only the demonstrator's hand floats: of the first frame's objects that seem to (their lowest
        points above :data:`FLOATING`), the largest and the pieces within :data:`HAND_PIECE_GAP` of it do; a
        box whose sides the hand hides, seen by its top alone, rests."""
        body = hand_pieces([o for o in self.objects if o.floating])
        for o in self.objects:
            if o.floating and o not in body:
                o.floating = False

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
            self._one_floating_body()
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
            # Of the pixels not covered by something in front: the share that shows what is behind (the
            # last frame's share while too few are uncovered to tell: a hand in front of the object).
            uncovered = int(vacated.sum() + same.sum())
            if uncovered >= max(MIN_UNCOVERED, MIN_UNCOVERED_FRACTION * len(obj.pixels)):
                frac = float(vacated.sum()) / uncovered
            else:
                frac = obj.vacated.get(frame - 1, 0.0)
            obj.vacated[frame] = frac
            if obj.floating:
                # Nothing holds up a floating object but the demonstrator: it is (part of) the hand, which
                # moves when its pixels change either way (it may come toward the camera and cover itself),
                # and is the moving part from then on.
                changed = 1.0 - float(same.sum()) / max(1, int(valid.sum()))
                if obj.moved_frame is None and changed > FLOATING_CHANGED:
                    obj.moved_frame = frame
                if obj.moved_frame is None:
                    obj.visible[frame] = obj.pixels[same]
                    explained[obj.pixels[same]] = True
                else:
                    obj.visible[frame] = np.zeros(0, dtype=np.int64)
                continue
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
