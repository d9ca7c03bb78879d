# SPDX-License-Identifier: BSD-3-Clause
"""meshcat previews: observed point clouds coloured by object, PCA frames, keyposes and paths, live in a
local meshcat server or as one self-contained static HTML file (no internet needed to view it).

meshcat is imported lazily (its start-up pulls IPython and PIL): nothing here loads until a
:class:`Preview` is made.
"""

from __future__ import annotations

import contextlib
import io
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import numpy as np

from catmanip.exceptions import CatmanipError, InputError
from catmanip.perception.scene import SceneObservation
from catmanip.viz.overlay import PALETTE


def _hex(rgb: np.ndarray | tuple[int, int, int]) -> int:
    r, g, b = (int(c) for c in rgb)
    return (r << 16) | (g << 8) | b


def _check_pose(T: np.ndarray, what: str) -> np.ndarray:
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InputError(f"{what}: expected a finite (4, 4) pose, got shape {T.shape}")
    return T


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
