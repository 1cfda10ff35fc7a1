"""One-pass off-screen RGB + metric depth (and an optional segmentation pass) with MuJoCo's GL renderer.

``mujoco.Renderer`` renders twice to get RGB and depth; here ``mjr_render`` runs once and
``mjr_readPixels`` reads both buffers, converted to metres as ``mujoco.Renderer`` does (reverse Z).
Create it inside the process that renders (GL contexts are not fork-safe).
"""

from __future__ import annotations

import os

import mujoco
import numpy as np

from etsim.errors import EtsimError


def gl_context(width: int, height: int):
    """A headless GL context of the backend ``MUJOCO_GL`` names (default ``egl``).

    Chosen here rather than through ``mujoco.GLContext``, which MuJoCo fixes at its first import: a
    program that imported mujoco before etsim would otherwise get GLFW, which needs a display.
    """
    backend = os.environ.get("MUJOCO_GL", "egl").lower()
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    elif backend == "glfw":
        from mujoco.glfw import GLContext
    else:
        raise EtsimError(f"MUJOCO_GL={backend!r}: etsim renders with egl (default), osmesa or glfw")
    return GLContext(width, height)


class OffscreenRenderer:
    """Holds the GL state for one model and one image size; the sim state is passed to each call."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int) -> None:
        buf_w, buf_h = model.vis.global_.offwidth, model.vis.global_.offheight
        if width > buf_w or height > buf_h:
            raise EtsimError(
                f"image {width}x{height} exceeds the offscreen buffer {buf_w}x{buf_h}; "
                'raise <visual><global offwidth=".." offheight=".."/> in the MJCF'
            )
        self.model, self.width, self.height = model, width, height
        self._gl = gl_context(width, height)
        self._gl.make_current()
        self._ctx = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._ctx)
        self._ctx.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR  # reverse Z: best depth precision
        self._scene = mujoco.MjvScene(model, maxgeom=max(1000, 2 * model.ngeom))
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), np.uint8)
        self._depth = np.empty((height, width), np.float32)
        self._seg = np.empty((height, width, 3), np.uint8)
        self._depth_coef = self._reverse_z_coefficients()

    def _reverse_z_coefficients(self) -> tuple[float, float]:
        """``(c, d)`` with metric depth = d / (zbuf + c): glFrustum's mapping inverted, in reverse Z."""
        extent = self.model.stat.extent
        near = np.float32(self.model.vis.map.znear * extent)
        far = np.float32(self.model.vis.map.zfar * extent)
        c = -(far + near) / (far - near)  # float32, as glFrustum computes it
        d = -(np.float32(2) * far * near) / (far - near)
        return float(np.float32(-0.5) * c - np.float32(0.5)), float(np.float32(-0.5) * d)

    def _update(self, data: mujoco.MjData, camera_id: int) -> None:
        self._gl.make_current()
        self._camera.fixedcamid = camera_id
        mujoco.mjv_updateScene(
            self.model, data, self._option, None, self._camera, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )

    def render(self, data: mujoco.MjData, camera_id: int) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(rgb (H, W, 3) uint8, depth (H, W) float32 metres)``, row 0 at the top."""
        self._update(data, camera_id)
        mujoco.mjr_render(self._rect, self._scene, self._ctx)
        mujoco.mjr_readPixels(self._rgb, self._depth, self._rect, self._ctx)
        return self._rgb[::-1].copy(), self._metric_depth(self._depth[::-1])

    def _metric_depth(self, zbuf: np.ndarray) -> np.ndarray:
        """Planar depth in metres (float32) from the reverse-Z buffer, converted in float64."""
        c, d = self._depth_coef
        return (d / (zbuf.astype(np.float64) + c)).astype(np.float32)

    def render_segmentation(self, data: mujoco.MjData, camera_id: int) -> np.ndarray:
        """Return the geom id (H, W) int32 seen at each pixel, -1 where none (a second render pass)."""
        self._update(data, camera_id)
        flags = self._scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = 1
        flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 1
        try:
            mujoco.mjr_render(self._rect, self._scene, self._ctx)
            mujoco.mjr_readPixels(self._seg, None, self._rect, self._ctx)
        finally:
            flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = 0
            flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 0
        seg = self._seg[::-1].astype(np.int32)
        segid = seg[..., 0] + (seg[..., 1] << 8) + (seg[..., 2] << 16)  # 0 = background, else segid + 1
        lut = np.full(self._scene.ngeom + 2, -1, np.int32)
        for g in self._scene.geoms[: self._scene.ngeom]:
            if g.segid >= 0 and g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                lut[g.segid + 1] = g.objid
        return lut[np.minimum(segid, len(lut) - 1)]

    def close(self) -> None:
        """Free the GL resources (safe to call twice)."""
        if self._ctx is not None:
            self._gl.make_current()
            self._ctx.free()
            self._gl.free()
            self._ctx = None

    def __enter__(self) -> OffscreenRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
