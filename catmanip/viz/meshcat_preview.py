# SPDX-License-Identifier: BSD-3-Clause
"""meshcat previews: observed point clouds coloured by object, PCA frames, keyposes and paths, live in a
local meshcat server or as one self-contained static HTML file (no internet needed to view it).

meshcat is imported lazily (its start-up pulls IPython and PIL): nothing here loads until a
:class:`Preview` is made.
"""

from __future__ import annotations

import contextlib
import io
import logging
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from catmanip._checks import check_transform
from catmanip.exceptions import CatmanipError, InputError
from catmanip.perception.scene import SceneObservation
from catmanip.viz.overlay import PALETTE

if TYPE_CHECKING:
    from catmanip.robot.model import RobotModel
    from catmanip.robot.trajectory import JointTrajectory

_log = logging.getLogger(__name__)

#: A robot's drawn visuals: the robot, its pinocchio visual GeometryModel and GeometryData (untyped
#: bindings), and per drawn geometry its index, fixed local transform (4, 4) and meshcat geometry.
_VisualEntry = tuple[Any, Any, Any, list[tuple[int, np.ndarray, Any]]]

#: meshcat cylinders run along their local y axis, coal/URDF ones along z: this maps y onto z.
_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])


def _hex(rgb: np.ndarray | tuple[int, int, int]) -> int:
    r, g, b = (int(c) for c in rgb)
    return (r << 16) | (g << 8) | b


def _check_pose(T: np.ndarray, what: str) -> np.ndarray:
    return check_transform(T, what)


class Preview:
    """A meshcat scene in the world frame (z up).

    Args:
        zmq_url: Connect to a running meshcat server instead of starting one on loopback.

    Use :meth:`url` for the live view, :meth:`save_html` for a static file, and :meth:`close` (or a
    ``with`` block) to stop the server this preview started.
    """

    def __init__(self, zmq_url: str | None = None) -> None:
        with warnings.catch_warnings():  # meshcat 0.3.2 imports pyzmq's deprecated eventloop module
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.geometry

        self._meshcat = meshcat
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL; url() returns it
            self.vis = meshcat.Visualizer(zmq_url=zmq_url) if zmq_url else meshcat.Visualizer()
        self.vis.delete()
        # id(robot) -> (robot, visual GeometryModel, GeometryData, [(geometry index, fixed local transform, meshcat geometry)])
        self._robots: dict[int, _VisualEntry] = {}
        # meshcat path prefix -> (robot id, T_world_base)
        self._robot_names: dict[str, tuple[int, np.ndarray]] = {}

    def url(self) -> str:
        """The live viewer's address (loopback)."""
        return self.vis.url()

    def add_observation(
        self,
        observation: SceneObservation,
        T_world_camera: np.ndarray | None = None,
        *,
        name: str = "observation",
        point_size: float = 0.004,
        frames: bool = True,
    ) -> None:
        """Adds a segmented frame: each object's points in its palette colour (as in
        :func:`~catmanip.viz.segmentation_overlay`) and their PCA frames. The whole cloud (table included)
        can be added with :meth:`add_points`.

        Args:
            observation: The :class:`~catmanip.perception.SceneObservation`.
            T_world_camera: (4, 4) camera pose; identity shows the camera frame.
            name: meshcat path prefix.
            point_size: Point size, metres.
            frames: Draw each object's PCA frame.
        """
        g = self._meshcat.geometry
        T = np.eye(4) if T_world_camera is None else _check_pose(T_world_camera, "T_world_camera")
        root = self.vis[name]
        for o in observation.objects:
            color = PALETTE[o.id % len(PALETTE)] / 255.0
            pts = o.points.astype(np.float64) @ T[:3, :3].T + T[:3, 3]
            cols = np.tile(color, (len(pts), 1))
            root[f"object_{o.id}"].set_object(
                g.PointCloud(
                    position=pts.T.astype(np.float32), color=cols.T.astype(np.float32), size=point_size
                )
            )
            if frames:
                self.add_frame(f"{name}/frame_{o.id}", T @ o.T_camera_object, length=0.06)
        root.set_transform(np.eye(4))

    def add_table(
        self, centre: np.ndarray, size: tuple[float, float] = (0.9, 0.9), *, name: str = "table",
        thickness: float = 0.02, color: tuple[int, int, int] = (196, 164, 120),
    ) -> None:  # fmt: skip
        """A table top: a box of ``size`` (x, y) metres whose top face is centred at ``centre`` (world, z up)."""
        g = self._meshcat.geometry
        c = np.asarray(centre, dtype=np.float64).reshape(3)
        self.vis[name].set_object(
            g.Box([float(size[0]), float(size[1]), float(thickness)]),
            g.MeshLambertMaterial(color=_hex(color)),
        )
        T = np.eye(4)
        T[:3, 3] = c - np.array([0.0, 0.0, 0.5 * thickness])
        self.vis[name].set_transform(T)

    def add_hulls(
        self, observation: SceneObservation, T_world_camera: np.ndarray, *, name: str = "hulls",
        floor: float | None = None, opacity: float = 0.9,
    ) -> None:  # fmt: skip
        """Each observed object as the convex hull of its points (world frame) reaching down to ``floor``
        (world z; None: its lowest point), in its palette colour: solid shapes a person can tell apart."""
        from scipy.spatial import ConvexHull, QhullError

        g = self._meshcat.geometry
        T = _check_pose(T_world_camera, "T_world_camera")
        for o in observation.objects:
            pts = o.points.astype(np.float64) @ T[:3, :3].T + T[:3, 3]
            pts = pts[np.all(np.isfinite(pts), axis=1)]
            if len(pts) < 4:
                continue
            low = pts.copy()
            low[:, 2] = float(pts[:, 2].min()) if floor is None else floor
            allp = np.concatenate([pts, low])
            try:
                hull = ConvexHull(allp)
            except QhullError:
                continue
            color = PALETTE[o.id % len(PALETTE)]
            self.vis[name][f"object_{o.id}"].set_object(
                g.TriangularMeshGeometry(allp.astype(np.float32), hull.simplices.astype(np.uint32)),
                g.MeshLambertMaterial(color=_hex(color), opacity=opacity, transparent=opacity < 1),
            )

    def add_points(
        self,
        name: str,
        points: np.ndarray,
        color: tuple[int, int, int] = (128, 128, 128),
        *,
        T_world_frame: np.ndarray | None = None,
        point_size: float = 0.003,
    ) -> None:
        """Adds (N, 3) points (in ``T_world_frame``'s frame, world if None) in one colour."""
        g = self._meshcat.geometry
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if T_world_frame is not None:
            T = _check_pose(T_world_frame, "T_world_frame")
            pts = pts @ T[:3, :3].T + T[:3, 3]
        cols = np.tile(np.asarray(color, float) / 255.0, (len(pts), 1))
        self.vis[name].set_object(
            g.PointCloud(position=pts.T.astype(np.float32), color=cols.T.astype(np.float32), size=point_size)
        )

    def add_frame(
        self, name: str, T_world_frame: np.ndarray, length: float = 0.1, radius: float = 0.003
    ) -> None:
        """Adds a frame triad: x red, y green, z blue cylinders of ``length`` metres."""
        g = self._meshcat.geometry
        T = _check_pose(T_world_frame, name)
        for axis, color in ((0, 0xE02020), (1, 0x20C020), (2, 0x2040E0)):
            # meshcat cylinders run along their local y axis: rotate y onto the axis, shift by half a length.
            R = np.eye(4)
            if axis == 0:
                R[:3, :3] = [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]
            elif axis == 2:
                R[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
            R[:3, 3] = 0.5 * length * np.eye(3)[axis]
            node = self.vis[name][("x", "y", "z")[axis]]
            node.set_object(g.Cylinder(length, radius), g.MeshLambertMaterial(color=color))
            node.set_transform(R)
        self.vis[name].set_transform(T)

    def add_keypose(self, name: str, T_world_tool: np.ndarray) -> None:
        """A keypose: a larger frame triad with a sphere at its origin."""
        g = self._meshcat.geometry
        self.add_frame(name, T_world_tool, length=0.12, radius=0.004)
        self.vis[name]["origin"].set_object(g.Sphere(0.01), g.MeshLambertMaterial(color=0xFFD000))

    def add_path(self, name: str, points: np.ndarray, color: tuple[int, int, int] = (255, 140, 0)) -> None:
        """A polyline through (N, 3) world points (a TCP path)."""
        g = self._meshcat.geometry
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2 or not np.all(np.isfinite(pts)):
            raise InputError(f"path: expected (N >= 2, 3) finite points, got shape {pts.shape}")
        self.vis[name].set_object(
            g.Line(
                g.PointsGeometry(pts.T.astype(np.float32)),
                g.LineBasicMaterial(color=_hex(color), linewidth=3),
            )
        )

    def _visual(self, robot: RobotModel) -> _VisualEntry:
        """The robot's visual GeometryModel (built once per robot), its data and the drawable geometries."""
        entry = self._robots.get(id(robot))
        if entry is not None and entry[0] is robot:
            return entry
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            import pinocchio as pin
        try:
            gmodel = pin.buildGeomFromUrdf(
                robot.model,
                str(robot.urdf_path),
                pin.GeometryType.VISUAL,
                package_dirs=list(robot.package_dirs),
            )
        except (RuntimeError, ValueError) as err:
            raise InputError(f"cannot build the visual model of '{robot.urdf_path}': {err}") from None
        entry = (robot, gmodel, pin.GeometryData(gmodel), [])
        self._robots[id(robot)] = entry
        return entry

    def _geometry(self, go: Any) -> tuple[Any, np.ndarray] | None:
        """A meshcat geometry for a pinocchio GeometryObject and its fixed local transform, or None."""
        import coal

        g = self._meshcat.geometry
        shape = go.geometry
        local = np.eye(4)
        if isinstance(shape, coal.Box):
            return g.Box((2.0 * np.asarray(shape.halfSide, float)).tolist()), local
        if isinstance(shape, coal.Cylinder):
            return g.Cylinder(2.0 * float(shape.halfLength), float(shape.radius)), _Y_TO_Z
        if isinstance(shape, coal.Sphere):
            return g.Sphere(float(shape.radius)), local
        path = str(getattr(go, "meshPath", ""))
        suffix = Path(path).suffix.lower()
        loaders = {".dae": g.DaeMeshGeometry, ".stl": g.StlMeshGeometry, ".obj": g.ObjMeshGeometry}
        if suffix in loaders and Path(path).is_file():
            scale = np.asarray(getattr(go, "meshScale", np.ones(3)), float)
            local = np.diag([*scale, 1.0])
            return loaders[suffix].from_file(path), local
        _log.warning("meshcat preview: skipping visual geometry %r (%s)", go.name, type(shape).__name__)
        return None

    def add_robot(
        self,
        robot: RobotModel,
        q: object,
        *,
        name: str = "robot",
        T_world_base: np.ndarray | None = None,
    ) -> None:
        """Draws ``robot``'s URDF visual geometry (primitives or meshes, in their URDF colours) at ``q``.

        Args:
            robot: A :class:`~catmanip.robot.RobotModel`.
            q: Joint angles, shape (7,), radians.
            name: meshcat path prefix (one robot per name).
            T_world_base: (4, 4) pose of the robot base in the world; identity if None.

        Raises:
            InputError: Bad ``q`` or pose.
        """
        qa = robot.check_q(q)
        T = np.eye(4) if T_world_base is None else _check_pose(T_world_base, "T_world_base")
        g = self._meshcat.geometry
        _, gmodel, _, drawn = self._visual(robot)
        if not drawn:
            for i, go in enumerate(gmodel.geometryObjects):
                made = self._geometry(go)
                if made is not None:
                    drawn.append((i, made[1], made[0]))
        self.vis[name].delete()
        for i, _, geom in drawn:
            go = gmodel.geometryObjects[i]
            rgba = np.clip(np.asarray(go.meshColor, float), 0.0, 1.0)
            material = g.MeshLambertMaterial(
                color=_hex(np.round(rgba[:3] * 255)), opacity=float(rgba[3]), transparent=bool(rgba[3] < 1.0)
            )
            self.vis[name][go.name].set_object(geom, material)
        self._robot_names[name] = (id(robot), T)
        self.set_robot_configuration(robot, qa, name=name)

    def _placements(self, robot: RobotModel, q: np.ndarray, T: np.ndarray) -> list[tuple[str, np.ndarray]]:
        import pinocchio as pin

        _, gmodel, gdata, drawn = self._visual(robot)
        pin.forwardKinematics(robot.model, robot.data, q)
        pin.updateGeometryPlacements(robot.model, robot.data, gmodel, gdata)
        return [
            (gmodel.geometryObjects[i].name, T @ np.asarray(gdata.oMg[i].homogeneous) @ local)
            for i, local, _ in drawn
        ]

    def _robot_pose(self, robot: RobotModel, name: str, T_world_base: np.ndarray | None) -> np.ndarray:
        known = self._robot_names.get(name)
        if known is None or known[0] != id(robot):
            raise InputError(f"no robot {robot.name!r} named {name!r} in this preview: call add_robot first")
        if T_world_base is None:
            return known[1]
        return _check_pose(T_world_base, "T_world_base")

    def set_robot_configuration(self, robot: RobotModel, q: object, *, name: str = "robot") -> None:
        """Moves the robot drawn by :meth:`add_robot` under ``name`` to ``q`` (radians, shape (7,)).

        Raises:
            InputError: Bad ``q``, or no such robot in this preview.
        """
        qa = robot.check_q(q)
        T = self._robot_pose(robot, name, None)
        for gname, M in self._placements(robot, qa, T):
            self.vis[name][gname].set_transform(M)

    def animate_trajectory(
        self,
        robot: RobotModel,
        trajectory: JointTrajectory,
        *,
        name: str = "robot",
        fps: float = 30,
        T_world_base: np.ndarray | None = None,
        repetitions: int = 1,
    ) -> None:
        """Animates the robot along ``trajectory`` (one keyframe per ``1 / fps`` s of trajectory time; q
        linearly interpolated). Adds the robot at the trajectory's start first if ``name`` is not drawn yet.
        The animation plays in the live viewer and is kept in :meth:`static_html`.

        Raises:
            InputError: Bad trajectory, ``fps`` or pose.
        """
        from meshcat.animation import Animation

        t = np.asarray(trajectory.t, dtype=np.float64).reshape(-1)
        qs = np.asarray(trajectory.q, dtype=np.float64)
        if (
            qs.ndim != 2
            or qs.shape != (len(t), robot.nq)
            or len(t) < 1
            or not np.all(np.isfinite(t))
            or not np.all(np.isfinite(qs))
            or np.any(np.diff(t) < 0)
        ):
            raise InputError(
                f"trajectory: expected increasing finite t (M,) and q (M, {robot.nq}), "
                f"got shapes {t.shape} and {qs.shape}"
            )
        if not (np.isfinite(fps) and fps > 0):
            raise InputError(f"fps: expected a positive frame rate, got {fps!r}")
        known = self._robot_names.get(name)
        if known is None or known[0] != id(robot) or T_world_base is not None:
            self.add_robot(robot, qs[0], name=name, T_world_base=T_world_base)
        T = self._robot_pose(robot, name, None)
        duration = float(t[-1] - t[0])
        n_frames = int(np.floor(duration * fps + 1e-9)) + 1
        rate = max(1, round(fps))
        anim = Animation(default_framerate=rate)
        for k in range(n_frames):
            tk = t[0] + min(k / fps, duration)
            q = np.array([np.interp(tk, t, qs[:, j]) for j in range(robot.nq)])
            with anim.at_frame(self.vis, k * rate / fps) as frame:
                for gname, M in self._placements(robot, q, T):
                    frame[name][gname].set_transform(M)
        self.vis.set_animation(anim, play=True, repetitions=repetitions)

    def set_camera(self, eye: np.ndarray, target: np.ndarray) -> None:
        """Points the viewer's camera from ``eye`` at ``target`` (world, z up; meshcat's three.js camera is
        y up, which this converts)."""
        eye, target = np.asarray(eye, float), np.asarray(target, float)
        cam = self.vis["/Cameras/default"]
        T = np.eye(4)
        T[:3, 3] = target
        cam.set_transform(T)
        offset = eye - target
        # three.js camera position relative to its parent, y up: (x, z, -y) of the z-up offset.
        cam["rotated/<object>"].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
        )

    def static_html(self) -> str:
        """The scene as one self-contained HTML document (the viewer's scripts inlined)."""
        return self.vis.static_html()

    def save_html(self, path: str | Path) -> Path:
        """Writes :meth:`static_html` to ``path``."""
        path = Path(path)
        try:
            path.write_text(self.static_html())
        except OSError as err:
            raise InputError(f"cannot write '{path}': {err.strerror}") from None
        return path

    def close(self) -> None:
        """Stops the meshcat server this preview started (if any)."""
        window = getattr(self.vis, "window", None)
        sock = getattr(window, "zmq_socket", None)
        if sock is not None and not sock.closed:
            sock.close(linger=0)
        proc = getattr(window, "server_proc", None)
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)

    def __enter__(self) -> Preview:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def screenshot(
    html: str | Path, png: str | Path, *, width: int = 800, height: int = 600, wait_ms: int = 4000
) -> Path:
    """Renders an HTML file with headless Chromium (WebGL through SwiftShader) into a PNG.

    Raises:
        CatmanipError: Chromium is not installed (Debian package ``chromium``) or produced no image.
    """
    exe = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    if exe is None:
        raise CatmanipError("headless screenshots need Chromium: apt-get install chromium")
    html, png = Path(html).resolve(), Path(png).resolve()
    if not html.is_file():
        raise InputError(f"'{html}' does not exist")
    with tempfile.TemporaryDirectory() as profile:
        cmd = [
            exe,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader",
            f"--user-data-dir={profile}",
            f"--window-size={width},{height}",
            f"--virtual-time-budget={wait_ms}",
            f"--screenshot={png}",
            html.as_uri(),
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    if proc.returncode != 0 or not png.is_file():
        raise CatmanipError(
            f"Chromium made no screenshot of '{html}' (exit {proc.returncode}): {proc.stderr[-500:]}"
        )
    return png
