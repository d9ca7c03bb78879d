# SPDX-License-Identifier: BSD-3-Clause
"""The robot's own body in a depth frame: which points are the arm's, which the gripper's.

A camera that sees the table sees the arm too. Before a frame is segmented, the points within a margin of
the arm's collision geometry at its known configuration (forward kinematics of the joint states, the URDF's
geometry as pinocchio/coal load it) are dropped, so that no link becomes an "object"; the gripper's points
are kept, and become the hand segment the policies see
(:func:`catmanip.learn.observe.observe_scene_records`, with the gripper's boxes of :meth:`SelfFilter.gripper_boxes`).
The filter needs only what a real robot has: its joint states, its URDF and the camera's calibration
(``T_world_camera`` with the robot base at ``T_world_base``), so it runs the same on a recording.

Geometry tests, per collision object in its own frame: a box inflated by the margin, a cylinder (axis z)
and a sphere grown by it, a mesh by the half-spaces of its convex hull moved out by the margin (a little
more than the exact Minkowski sum at its edges: conservative). Points are first culled by each object's
bounding sphere.

Which geometries are the gripper's: those whose names hold ``gripper``, ``finger``, ``hand`` or ``palm`` (the
iiwa14's ``gripper_*`` links, the Panda's ``panda_hand`` and ``panda_*finger``).

Frames, units: poses (4, 4) float64 ``T_a_b``; points float in metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from catmanip._checks import check_transform
from catmanip.exceptions import InputError
from catmanip.robot.model import RobotModel

if TYPE_CHECKING:
    from catmanip.io.camera import CameraIntrinsics
    from catmanip.io.images import RGBDFrame

__all__ = ["DEFAULT_MARGIN", "GRIPPER_MARGIN", "GRIPPER_WORDS", "SelfFilter"]

#: Points within this distance of the arm's geometry (metres) are the arm's: a RealSense-like depth error at
#: a metre is a few millimetres, and a point on a link's silhouette edge may be pushed further off.
DEFAULT_MARGIN = 0.015
#: A point within this distance of the gripper's geometry is the gripper's even when it is near the arm too:
#: the margin by which :func:`catmanip.learn.observe.observe_scene_records` takes the hand's points.
GRIPPER_MARGIN = 0.008
#: A point this close to the arm's geometry (metres: the depth noise of a point on it) is the arm's even when it
#: is near the gripper too: the flange's surface just above the palm is not the hand.
ON_ARM = 0.006
#: A collision geometry whose name holds one of these is the gripper's.
GRIPPER_WORDS = ("gripper", "finger", "hand", "palm")


@dataclass(frozen=True)
class _Part:
    """One collision geometry: its kind, sizes, hull half-spaces (mesh) and bounding radius."""

    index: int
    name: str
    kind: str  # "box", "cylinder", "sphere", "hull"
    size: tuple[float, ...]
    halfspaces: np.ndarray | None  # (F, 4) rows (n, d): n . p + d <= 0 inside (hull only)
    corners: np.ndarray  # (K, 3) points spanning the geometry (its box corners or hull vertices)
    radius: float  # bounding sphere about the frame origin
    gripper: bool


def _part(index: int, obj: object) -> _Part:
    g = obj.geometry  # type: ignore[attr-defined]
    name = str(obj.name)  # type: ignore[attr-defined]
    kind = type(g).__name__
    scale = np.asarray(getattr(obj, "meshScale", np.ones(3)), dtype=np.float64)
    grip = any(w in name.lower() for w in GRIPPER_WORDS)
    if kind == "Box":
        h = np.asarray(g.halfSide, dtype=np.float64) * scale
        c = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
        return _Part(index, name, "box", tuple(h), None, c, float(np.linalg.norm(h)), grip)
    if kind in ("Cylinder", "Capsule"):
        r, hl = float(g.radius), float(g.halfLength)
        if kind == "Capsule":
            hl += r  # its caps within the cylinder's length grown by r: conservative
        c = np.array([[sx * r, sy * r, sz * hl] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return _Part(index, name, "cylinder", (r, hl), None, c, float(np.hypot(r, hl)), grip)
    if kind == "Sphere":
        r = float(g.radius)
        return _Part(index, name, "sphere", (r,), None, np.zeros((1, 3)), r, grip)
    if hasattr(g, "vertices"):
        v = np.asarray(g.vertices() if callable(g.vertices) else g.vertices, dtype=np.float64) * scale
        if v.ndim == 2 and v.shape[1] == 3 and len(v) >= 4:
            from scipy.spatial import ConvexHull

            hull = ConvexHull(v)
            return _Part(
                index, name, "hull", (), np.asarray(hull.equations), v[hull.vertices],
                float(np.linalg.norm(v, axis=1).max()), grip,
            )  # fmt: skip
    raise InputError(
        f"robot geometry {name!r}: coal type {kind} is not supported by the self-filter (expected Box, "
        "Cylinder, Capsule, Sphere or a mesh with vertices)"
    )


def _inside(part: _Part, local: np.ndarray, margin: float) -> np.ndarray:
    """(N,) whether points (N, 3) in the part's frame lie within ``margin`` of it."""
    if part.kind == "box":
        return np.all(np.abs(local) <= np.asarray(part.size) + margin, axis=1)
    if part.kind == "cylinder":
        r, hl = part.size
        return (np.abs(local[:, 2]) <= hl + margin) & (
            local[:, 0] ** 2 + local[:, 1] ** 2 <= (r + margin) ** 2
        )
    if part.kind == "sphere":
        return np.einsum("ij,ij->i", local, local) <= (part.size[0] + margin) ** 2
    assert part.halfspaces is not None
    H = part.halfspaces
    return np.all(local @ H[:, :3].T + H[:, 3] <= margin, axis=1)


class SelfFilter:
    """The robot's body at a known configuration, to find its points in a cloud.

    Args:
        robot: The arm (:func:`~catmanip.robot.load_iiwa14`, :func:`~catmanip.robot.load_panda`).
        T_world_base: (4, 4) robot base pose in the world.
        margin: Points within this distance of the arm's geometry are the arm's, metres (>= 0).

    Raises:
        InputError: a bad pose or margin, a robot without gripper geometry, or an unsupported geometry.
    """

    def __init__(
        self,
        robot: RobotModel,
        T_world_base: np.ndarray,
        margin: float = DEFAULT_MARGIN,
        gripper_margin: float = GRIPPER_MARGIN,
    ) -> None:
        if (
            isinstance(margin, bool)
            or not isinstance(margin, int | float)
            or not np.isfinite(margin)
            or margin < 0
        ):
            raise InputError(f"margin: expected a distance >= 0 in metres, got {margin!r}")
        self.robot = robot
        if not (isinstance(gripper_margin, int | float) and 0 <= gripper_margin <= margin):
            raise InputError(
                f"gripper_margin: expected a distance in [0, margin = {margin}], got {gripper_margin!r}"
            )
        self.margin = float(margin)
        self.gripper_margin = float(gripper_margin)
        self.T_world_base = check_transform(T_world_base, "T_world_base")
        self.parts = tuple(_part(i, o) for i, o in enumerate(robot.collision_model.geometryObjects))
        if not any(p.gripper for p in self.parts):
            raise InputError(
                f"{robot.name}: no collision geometry named like a gripper ({', '.join(GRIPPER_WORDS)}); the "
                "self-filter cannot tell the hand from the arm"
            )
        self._data = robot.model.createData()
        self._gdata = pin.GeometryData(robot.collision_model)
        self._tcp = int(robot.model.getFrameId(robot.tcp_frame))

    def placements(self, q: object) -> tuple[np.ndarray, np.ndarray]:
        """World poses at ``q`` (7,) radians: ``(G, 4, 4)`` of every collision geometry and the (4, 4) tcp."""
        qa = np.asarray(self.robot.check_q(q), dtype=np.float64)
        m, d, gd = self.robot.model, self._data, self._gdata
        pin.forwardKinematics(m, d, qa)
        pin.updateGeometryPlacements(m, d, self.robot.collision_model, gd)
        tcp = pin.updateFramePlacement(m, d, self._tcp).homogeneous
        G = np.stack([M.homogeneous for M in gd.oMg])
        return np.einsum("ij,njk->nik", self.T_world_base, G), self.T_world_base @ tcp

    def T_world_tcp(self, q: object) -> np.ndarray:
        """(4, 4) the tcp's world pose at ``q``."""
        return self.placements(q)[1]

    def gripper_boxes(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The gripper's geometry as (lo, hi) corners of boxes in the tcp frame (each geometry's bounding box
        there), the form :func:`catmanip.learn.observe.observe_scene_records` takes."""
        G, tcp = self.placements(self.robot.q_home)
        inv = np.linalg.inv(tcp)
        out = []
        for p in self.parts:
            if not p.gripper:
                continue
            M = inv @ G[p.index]
            c = p.corners if p.kind != "sphere" else np.array([[s * p.size[0]] * 3 for s in (-1, 1)])
            local = c @ M[:3, :3].T + M[:3, 3]
            out.append((local.min(axis=0), local.max(axis=0)))
        return out

    def _mask(self, q: object, points_world: np.ndarray, gripper: bool, margin: float) -> np.ndarray:
        pts = np.asarray(points_world, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise InputError(f"points_world: expected shape (N, 3) in metres, got {pts.shape}")
        G, _ = self.placements(q)
        out = np.zeros(len(pts), dtype=bool)
        finite = np.all(np.isfinite(pts), axis=1)
        idx_all = np.flatnonzero(finite)
        P = pts[idx_all]
        for part in self.parts:
            if part.gripper != gripper:
                continue
            M = G[part.index]
            near = np.einsum("ij,ij->i", P - M[:3, 3], P - M[:3, 3]) <= (part.radius + margin) ** 2
            if not near.any():
                continue
            idx = idx_all[near]
            local = (pts[idx] - M[:3, 3]) @ M[:3, :3]
            out[idx[_inside(part, local, margin)]] = True
        return out

    def arm_mask(self, q: object, points_world: np.ndarray) -> np.ndarray:
        """(N,) bool: the points (N, 3) world frame, metres, within ``margin`` of the arm's geometry at ``q``
        and not the gripper's (:meth:`gripper_mask`; NaN points: False). A point near both is the gripper's
        only as near as the hand's points are taken and when it is not on the arm's surface, so that no band
        of arm points around the gripper is left to become an object and the flange's surface is not the
        hand."""
        return self._mask(q, points_world, False, self.margin) & ~self.gripper_mask(q, points_world)

    def gripper_mask(self, q: object, points_world: np.ndarray) -> np.ndarray:
        """(N,) bool: the points within ``gripper_margin`` of the gripper's geometry at ``q`` and not on the
        arm's (within :data:`ON_ARM` of it)."""
        near_arm = self._mask(q, points_world, False, min(ON_ARM, self.margin))
        return self._mask(q, points_world, True, self.gripper_margin) & ~near_arm

    def organized_masks(
        self, cloud_camera: np.ndarray, q: object, T_world_camera: np.ndarray, intrinsics: CameraIntrinsics
    ) -> tuple[np.ndarray, np.ndarray]:
        """The (H, W) masks of an organized cloud's arm points and gripper points (as :meth:`arm_mask` and
        :meth:`gripper_mask`): each geometry is tested only on the pixels its bounding sphere can project to,
        with depths within its reach, so a frame takes a few milliseconds.

        Args:
            cloud_camera: (H, W, 3) float, camera frame (OpenCV), metres, NaN where no depth.
            q: (7,) joint angles when the frame was taken, radians.
            T_world_camera: (4, 4) the camera's calibrated pose.
            intrinsics: The camera's intrinsics (the cloud's size).
        """
        T = check_transform(T_world_camera, "T_world_camera")
        cloud = np.asarray(cloud_camera)
        if cloud.ndim != 3 or cloud.shape[2] != 3 or cloud.shape[:2] != (intrinsics.height, intrinsics.width):
            raise InputError(
                f"cloud_camera: expected shape ({intrinsics.height}, {intrinsics.width}, 3) (the intrinsics' "
                f"image), got {cloud.shape}"
            )
        G, _ = self.placements(q)
        G = np.einsum("ij,njk->nik", np.linalg.inv(T), G)  # in the camera frame
        h, w = cloud.shape[:2]
        arm = np.zeros((h, w), dtype=bool)
        on_arm = np.zeros((h, w), dtype=bool)
        grip = np.zeros((h, w), dtype=bool)
        fx, fy, cx, cy = intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy
        for part in self.parts:
            margin = self.gripper_margin if part.gripper else self.margin
            M = G[part.index]
            c = M[:3, 3]
            r = part.radius + margin
            z_hi = c[2] + r
            if z_hi <= 1e-3:
                continue  # behind the camera
            z_lo = max(c[2] - r, 1e-3)
            xs = np.array([c[0] - r, c[0] + r])
            ys = np.array([c[1] - r, c[1] + r])
            us = cx + fx * np.concatenate([xs / z_lo, xs / z_hi])
            vs = cy + fy * np.concatenate([ys / z_lo, ys / z_hi])
            u0, u1 = max(0, int(np.floor(us.min()))), min(w - 1, int(np.ceil(us.max())))
            v0, v1 = max(0, int(np.floor(vs.min()))), min(h - 1, int(np.ceil(vs.max())))
            if u0 > u1 or v0 > v1:
                continue
            sub = cloud[v0 : v1 + 1, u0 : u1 + 1].reshape(-1, 3).astype(np.float64)
            shape = (v1 - v0 + 1, u1 - u0 + 1)
            with np.errstate(invalid="ignore"):
                local = (sub - c) @ M[:3, :3]
                hit = _inside(part, local, margin).reshape(shape)  # NaN compares False: no depth, no hit
                if not part.gripper:
                    on_arm[v0 : v1 + 1, u0 : u1 + 1] |= _inside(part, local, min(ON_ARM, margin)).reshape(
                        shape
                    )
            target = grip if part.gripper else arm
            target[v0 : v1 + 1, u0 : u1 + 1] |= hit
        grip &= ~on_arm
        return arm & ~grip, grip

    def filter_frame(
        self, frame: RGBDFrame, q: object, T_world_camera: np.ndarray
    ) -> tuple[RGBDFrame, np.ndarray]:
        """The frame with the arm's pixels made invalid (depth 0) and the (H, W) mask of those pixels.

        Args:
            frame: The RGB-D frame as the camera gave it.
            q: (7,) the robot's joint angles when the frame was taken, radians.
            T_world_camera: (4, 4) the camera's calibrated pose.
        """
        from catmanip.io.images import RGBDFrame
        from catmanip.perception import depth_to_cloud

        cloud = depth_to_cloud(frame.depth, frame.intrinsics)
        arm, _ = self.organized_masks(cloud, q, T_world_camera, frame.intrinsics)
        depth = frame.depth.copy()
        depth[arm] = 0
        return RGBDFrame(depth, frame.intrinsics, frame.color), arm


def _ray_box(dirs: np.ndarray, origin: np.ndarray, R: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Depth scale t of the first hit of rays ``t * dirs`` (camera frame, from the camera centre) with a box
    of half-sizes ``half`` at (origin, R) in the camera frame; inf where a ray misses it."""
    o = -(origin @ R)  # the camera centre in the box frame
    d = dirs @ R
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1 = (-half - o) * inv
        t2 = (half - o) * inv
    lo = np.nanmax(np.minimum(t1, t2), axis=1)
    hi = np.nanmin(np.maximum(t1, t2), axis=1)
    hit = (hi >= lo) & (hi > 0)
    return np.where(hit, np.maximum(lo, 0.0), np.inf)


def gripper_view(
    flt: SelfFilter, q: object, T_world_camera: np.ndarray, intrinsics: CameraIntrinsics
) -> np.ndarray:
    """(H, W) float64 depth (metres, camera z; inf where none) of the gripper's own geometry as the camera
    would see it with nothing else in the scene: its boxes ray-cast from the calibrated camera at the pose the
    joint states give. Where the arm hides the gripper from the camera this is what lies behind the arm
    (:meth:`catmanip.closed_loop.ClosedLoop.observe` completes the hand with it). Non-box gripper geometry is
    cast as its bounding box."""
    T = check_transform(T_world_camera, "T_world_camera")
    G, _ = flt.placements(q)
    G = np.einsum("ij,njk->nik", np.linalg.inv(T), G)
    h, w = intrinsics.height, intrinsics.width
    out = np.full((h, w), np.inf)
    fx, fy, cx, cy = intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy
    for part in flt.parts:
        if not part.gripper:
            continue
        M = G[part.index]
        if part.kind == "box":
            centre, half = np.zeros(3), np.asarray(part.size, dtype=np.float64)
        else:
            lo, hi = part.corners.min(axis=0), part.corners.max(axis=0)
            centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        origin = M[:3, :3] @ centre + M[:3, 3]
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
        cam = corners @ M[:3, :3].T + origin
        if np.any(cam[:, 2] <= 1e-3):
            continue  # (partly) behind the camera: not cast
        us, vs = cx + fx * cam[:, 0] / cam[:, 2], cy + fy * cam[:, 1] / cam[:, 2]
        u0, u1 = max(0, int(np.floor(us.min()))), min(w - 1, int(np.ceil(us.max())))
        v0, v1 = max(0, int(np.floor(vs.min()))), min(h - 1, int(np.ceil(vs.max())))
        if u0 > u1 or v0 > v1:
            continue
        uu, vv = np.meshgrid(np.arange(u0, u1 + 1), np.arange(v0, v1 + 1))
        dirs = np.stack(
            [(uu - cx) / fx, (vv - cy) / fy, np.ones_like(uu, dtype=np.float64)], axis=-1
        ).reshape(-1, 3)
        t = _ray_box(dirs, origin, M[:3, :3], half).reshape(uu.shape)  # t is the camera z: dirs have z = 1
        region = out[v0 : v1 + 1, u0 : u1 + 1]
        np.minimum(region, t, out=region)
    return out
