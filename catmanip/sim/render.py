# SPDX-License-Identifier: BSD-3-Clause
"""MuJoCo's offscreen renderer as an OpenCV RGB-D camera: colour, exact depth and instance ids.

Camera and pixels: the camera frame is OpenCV's (x right, y down, z forward); MuJoCo's cameras look down
their -z axis with y up (``R_mujoco = R_opencv @ diag(1, -1, -1)``). Pixel ``(u, v)`` (column, row; pixel
centres at integers) sees the ray ``((u - cx) / fx, (v - cy) / fy, 1)`` in the camera frame; depth is the
camera-frame z of the hit, metres.

Exact depth (the MuJoCo pitfall): :class:`mujoco.Renderer` linearises its depth buffer with the near and
far planes ``model.vis.map.znear/zfar * model.stat.extent``, where ``stat.extent`` is derived at compile
time from the model's geometry unless ``<statistic extent>`` is given, and it returns the *far plane*
(``50 * extent`` by default, e.g. 141.78 m for an extent of 2.84 m) -- not 0 -- wherever no geometry is
hit. :class:`OffscreenRenderer` therefore takes the clip planes from its caller (``depth_range``), sets the
projection of the scene camera from the intrinsics on every frame, reads the reversed-z float depth buffer
once per frame together with the colour image and maps "nothing hit" (buffer value 0) to depth 0.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from catmanip.exceptions import RendererError
from catmanip.sim.gl import import_mujoco

if TYPE_CHECKING:
    from catmanip.io.camera import CameraIntrinsics

__all__ = ["OffscreenRenderer", "RenderOutput"]


@dataclass(frozen=True, eq=False)
class RenderOutput:
    """One rendered frame.

    Attributes:
        color: (H, W, 3) uint8 RGB.
        depth: (H, W) float32 camera-frame z of the visible surface, metres; 0 where nothing is hit.
        instance: (H, W) int32 instance ids: -1 background, 0 table, ``1 + i`` for ``World.models[i]``;
            None when rendered with ``segmentation=False``.
    """

    color: np.ndarray
    depth: np.ndarray
    instance: np.ndarray | None


class OffscreenRenderer:
    """One offscreen GL context with a MuJoCo render context, reused for every frame of one model.

    There is no anti-aliasing, so that depth and ids are those of the one surface seen at the pixel centre.

    Args:
        model: The compiled ``mujoco.MjModel``; its offscreen buffer is enlarged to the image size if needed.
        intrinsics: The camera intrinsics (fx == fy); the image size is fixed for the renderer's life.
        camera_id: The model's camera rendered from (its pose is overwritten per frame, see :meth:`render`).
        visual_group: The geom group that is drawn (all others are hidden).

    Raises:
        RendererError: the GL context could not be created (the message says when
            :func:`~catmanip.sim.gl.select_gl_backend` was not called first).
    """

    def __init__(self, model: Any, intrinsics: CameraIntrinsics, camera_id: int, visual_group: int) -> None:
        mj = import_mujoco()
        k = intrinsics
        self.width, self.height = k.width, k.height
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), k.width)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), k.height)
        self.model = model
        self.gl: Any = None
        self.con: Any = None
        try:
            self.gl = mj.GLContext(k.width, k.height)
            self.gl.make_current()
            self.con = mj.MjrContext(model, mj.mjtFontScale.mjFONTSCALE_100.value)
        except Exception as err:
            self.close()
            backend = os.environ.get("MUJOCO_GL")
            fix = (
                "install libegl1 libgl1-mesa-dri (egl) or libosmesa6 (osmesa)"
                if backend
                else "MUJOCO_GL is not set, so MuJoCo uses glfw, which needs a display: call "
                "catmanip.sim.gl.select_gl_backend() once before anything imports mujoco "
                "(or set MUJOCO_GL=egl / osmesa)"
            )
            raise RendererError(
                f"could not create an offscreen OpenGL context with MUJOCO_GL={backend!r}: {err}; {fix}"
            ) from err
        mj.mjr_setBuffer(mj.mjtFramebuffer.mjFB_OFFSCREEN.value, self.con)
        self.con.readDepthMap = mj.mjtDepthMap.mjDEPTH_ZEROFAR
        self.scene = mj.MjvScene(model, maxgeom=model.ngeom + 16)
        self.option = mj.MjvOption()
        self.option.geomgroup[:] = 0
        self.option.geomgroup[visual_group] = 1
        self.camera = mj.MjvCamera()
        self.camera.type = mj.mjtCamera.mjCAMERA_FIXED.value
        self.camera.fixedcamid = camera_id
        self.rect = mj.MjrRect(0, 0, k.width, k.height)
        self.rgb = np.empty((k.height, k.width, 3), dtype=np.uint8)
        self.raw_depth = np.empty((k.height, k.width), dtype=np.float32)
        self.seg = np.empty((k.height, k.width, 3), dtype=np.uint8)

    def render(
        self,
        data: Any,
        intrinsics: CameraIntrinsics,
        T_world_camera: np.ndarray,
        depth_range: tuple[float, float],
        geom_instance: np.ndarray,
        *,
        segmentation: bool = True,
    ) -> RenderOutput:
        """Renders the state in ``data`` from the camera.

        Args:
            data: The ``mujoco.MjData`` of the renderer's model (its kinematics are updated here).
            intrinsics: The camera intrinsics, of the renderer's image size.
            T_world_camera: (4, 4) float64 pose of the OpenCV camera frame in the world.
            depth_range: (near, far) clip distances along the optical axis, metres.
            geom_instance: (ngeom,) int32 instance id of every model geom (-1 for none).
            segmentation: Also render the instance ids (a second, flat-colour pass).

        Returns:
            A :class:`RenderOutput`; depth is exact up to float32 rounding of the reversed-z depth buffer
            (well below 0.1 mm at 1 m).
        """
        mj = import_mujoco()
        m, d, scn = self.model, data, self.scene
        mj.mj_kinematics(m, d)
        mj.mj_camlight(m, d)
        self.gl.make_current()
        mj.mjv_updateScene(m, d, self.option, None, self.camera, mj.mjtCatBit.mjCAT_ALL.value, scn)
        self._set_frustum(scn, intrinsics, T_world_camera, depth_range)
        mj.mjr_render(self.rect, scn, self.con)
        mj.mjr_readPixels(self.rgb, self.raw_depth, self.rect, self.con)
        color = self.rgb[::-1].copy()
        raw = self.raw_depth[::-1].astype(np.float64)
        near, far = float(scn.camera[0].frustum_near), float(scn.camera[0].frustum_far)
        # Reversed z: buffer 1 at the near plane, 0 at the far plane (and where nothing was drawn).
        hit = raw > 0.0
        depth = np.zeros(raw.shape, dtype=np.float32)
        depth[hit] = (far * near / (raw[hit] * (far - near) + near)).astype(np.float32)
        instance = None
        if segmentation:
            flags = scn.flags
            seg_flags = (mj.mjtRndFlag.mjRND_SEGMENT, mj.mjtRndFlag.mjRND_IDCOLOR)
            old = [flags[f] for f in seg_flags]
            for f in seg_flags:
                flags[f] = 1
            try:
                mj.mjr_render(self.rect, scn, self.con)
                mj.mjr_readPixels(self.seg, None, self.rect, self.con)
            finally:
                for f, v in zip(seg_flags, old, strict=True):
                    flags[f] = v
            ng = scn.ngeom
            lut = np.full(max(ng + 1, 256), -1, dtype=np.int32)
            geom_type = int(mj.mjtObj.mjOBJ_GEOM)
            for g in range(ng):
                sg = scn.geoms[g]
                if sg.segid >= 0 and sg.objtype == geom_type:
                    lut[sg.segid + 1] = geom_instance[sg.objid]
            seg = self.seg[::-1]
            if ng + 1 < 256:
                instance = lut[seg[..., 0]]
            else:
                ids = (
                    seg[..., 0].astype(np.int64)
                    | (seg[..., 1].astype(np.int64) << 8)
                    | (seg[..., 2].astype(np.int64) << 16)
                )
                instance = lut[np.minimum(ids, len(lut) - 1)]
            instance = np.ascontiguousarray(instance, dtype=np.int32)
        return RenderOutput(color=color, depth=depth, instance=instance)

    @staticmethod
    def _set_frustum(
        scene: Any, k: CameraIntrinsics, T_world_camera: np.ndarray, depth_range: tuple[float, float]
    ) -> None:
        """Writes the OpenCV pinhole projection into the scene's (mono) camera.

        The image spans u in [-0.5, W - 0.5] and v in [-0.5, H - 0.5] (pixel centres at integers). At the
        near plane n, OpenGL's window x runs from n (-0.5 - cx) / fx to n (W - 0.5 - cx) / fx and its y (up)
        from -n (H - 0.5 - cy) / fy (bottom) to n (cy + 0.5) / fy (top). MuJoCo derives the horizontal
        extent from the vertical one and the viewport's aspect, so only its centre is set (fx == fy).
        """
        near, far = depth_range
        T = T_world_camera
        pos, forward, up = T[:3, 3], T[:3, 2], -T[:3, 1]
        for cam in (scene.camera[0], scene.camera[1]):
            cam.pos[:] = pos
            cam.forward[:] = forward
            cam.up[:] = up
            cam.orthographic = 0
            cam.frustum_near = near
            cam.frustum_far = far
            cam.frustum_center = near * ((k.width - 1) / 2.0 - k.cx) / k.fx
            cam.frustum_width = near * k.width / (2.0 * k.fx)
            cam.frustum_bottom = -near * (k.height - 0.5 - k.cy) / k.fy
            cam.frustum_top = near * (k.cy + 0.5) / k.fy

    def close(self) -> None:
        """Frees the render and GL contexts (idempotent)."""
        if self.con is not None:
            if self.gl is not None:
                self.gl.make_current()
            self.con.free()
            self.con = None
        if self.gl is not None:
            self.gl.free()
            self.gl = None
