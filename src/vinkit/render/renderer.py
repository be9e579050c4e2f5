"""The renderer: images of a textured scene from any camera pose, and the exact ground truth of them.

:class:`Renderer` ties a :class:`~vinkit.render.scene.Scene`, a
:class:`~vinkit.render.texture.TextureAtlas` and the cameras' calibrations together. For each
camera it keeps a ray table: the undistorted normalized coordinates ``(x, y)`` of every pixel
centre (pixel centres at integers, ``../shared/CONVENTIONS.md``) and the pixel's width in those
coordinates, so that rendering is exact for the lens model of ``sensor.yaml`` (radial-tangential,
equidistant or none) with no resampling of the image.

Camera poses follow the simulator: ``T_WC = T_WB T_BS`` (Kalibr's ``T_BS`` of the calibration).
Ground truth (issue 14, item 3): :meth:`Renderer.world_points` gives, for any sub-pixel position,
the 3-D point it sees; :meth:`Renderer.project_visible` projects world points with the occlusion
test, which is how a tracker is scored and how the scene corners of ``--landmarks-out`` are listed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from vinkit.errors import VinkitError
from vinkit.geometry.so3 import Array
from vinkit.render import raster
from vinkit.render.scene import Scene
from vinkit.render.texture import TextureAtlas
from vinkit.sensors import CameraCalibration
from vinkit.vision.camera import CameraModel

_LENS = {"none": raster.LENS_NONE, "radial-tangential": raster.LENS_RADTAN, "equidistant": raster.LENS_EQUI}
#: Relative depth agreement for a point to count as the one a pixel sees (occlusion test).
_VISIBLE_RTOL = 1e-6


@dataclass(frozen=True)
class CameraRays:
    """Ray table of one camera (module docstring).

    Attributes:
        model: the camera model (intrinsics, lens, ``T_BC``).
        xs, ys: (H, W) undistorted normalized coordinates of every pixel centre.
        wpx: (H, W) pixel width in normalized coordinates, ``sqrt|det d(x, y)/d(u, v)|``.
        frustum: ``x_min, x_max, y_min, y_max`` of the rays, widened by 5 %.
    """

    model: CameraModel
    xs: Array
    ys: Array
    wpx: Array
    frustum: Array

    @classmethod
    def of(cls, calib: CameraCalibration) -> CameraRays:
        model = CameraModel.from_calibration(calib)
        w, h = model.resolution
        u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
        xy, J = model.undistort(np.column_stack([u.ravel(), v.ravel()]), jacobian=True)
        bad = np.flatnonzero(~np.isfinite(xy).all(axis=1))
        if bad.size:
            k = int(bad[0])
            raise VinkitError(f"pixel ({k % w}, {k // w}) looks 90 deg or more off the optical axis; the ray "
                              "table holds normalized coordinates, so the renderer needs a lens narrower than "
                              "that over the whole image", source="camera calibration")
        wpx = np.sqrt(np.abs(np.linalg.det(J)))
        xs, ys = xy[:, 0].reshape(h, w), xy[:, 1].reshape(h, w)
        span = np.array([xs.max() - xs.min(), ys.max() - ys.min()])
        frustum = np.array([xs.min() - 0.05 * span[0], xs.max() + 0.05 * span[0],
                            ys.min() - 0.05 * span[1], ys.max() + 0.05 * span[1]])
        return cls(model, np.ascontiguousarray(xs), np.ascontiguousarray(ys), wpx.reshape(h, w), frustum)


class Renderer:
    """Renders ``scene`` with the textures of ``atlas`` for the cameras ``calibs``.

    Args:
        scene: the textured rectangles.
        atlas: their textures (``Quad.texture`` indexes it).
        calibs: one calibration per camera (intrinsics, lens, resolution, ``T_BS``).
    """

    def __init__(self, scene: Scene, atlas: TextureAtlas, calibs: Sequence[CameraCalibration]):
        self.scene = scene
        self.atlas = atlas
        self.cams = [CameraRays.of(c) for c in calibs]
        qs = scene.quads
        self._world = np.array([np.r_[q.origin, q.e_u, q.e_v, q.normal, q.size] for q in qs]).reshape(-1, 14)
        n_tex = len(atlas.offsets)
        self._tex = np.array([q.texture % n_tex for q in qs], np.int64)
        self._texel = np.array([q.texel for q in qs], float)
        self._off = np.array([q.offset for q in qs], float).reshape(-1, 2)
        self._alb = np.array([q.albedo for q in qs], float)

    def camera_pose(self, cam: int, R_WB: Array, p_WB: Array) -> tuple[Array, Array]:
        """``(R_WC, p_WC)`` of camera ``cam`` at body pose ``(R_WB, p_WB)`` (``T_WC = T_WB T_BS``)."""
        T = self.cams[cam].model.T_BC
        return R_WB @ T[:3, :3], p_WB + R_WB @ T[:3, 3]

    def _quads_in(self, R_WC: Array, p_WC: Array) -> Array:
        """The rectangle table expressed in the camera frame (columns of :mod:`.raster`)."""
        w = self._world
        qc = np.empty_like(w)
        qc[:, 0:3] = (w[:, 0:3] - p_WC) @ R_WC
        for c in (3, 6, 9):
            qc[:, c:c + 3] = w[:, c:c + 3] @ R_WC
        qc[:, 12:14] = w[:, 12:14]
        return qc

    def _zbuffer(self, cam: int, R_WC: Array, p_WC: Array) -> tuple[Array, ...]:
        """Camera-frame rectangles and the nearest hit per pixel: ``qc, depth, qid, A, B``."""
        rays = self.cams[cam]
        m = rays.model
        w, h = m.resolution
        qc = self._quads_in(np.asarray(R_WC, float), np.asarray(p_WC, float))
        k = np.zeros(4)
        k[:len(m.distortion)] = m.distortion
        bounds = raster.quad_bounds(qc, rays.frustum, m.K, _LENS[m.distortion_model], k, w, h)
        depth = np.empty((h, w))
        qid = np.empty((h, w), np.int64)
        A = np.zeros((h, w))
        B = np.zeros((h, w))
        raster.zbuffer(rays.xs, rays.ys, qc, bounds, depth, qid, A, B)
        return qc, depth, qid, A, B

    def depth(self, cam: int, R_WC: Array, p_WC: Array) -> Array:
        """Depth map ``z_C`` [m] (H, W) of camera ``cam`` at pose ``T_WC`` (inf where nothing is seen)."""
        return self._zbuffer(cam, R_WC, p_WC)[1]

    def render(self, cam: int, R_WC: Array, p_WC: Array, with_depth: bool = False
               ) -> Array | tuple[Array, Array]:
        """Radiance image (H, W) ``float32`` in [0, 1] of camera ``cam`` at pose ``T_WC``; with
        ``with_depth`` also the depth map ``z_C`` [m] (inf where nothing is seen)."""
        rays = self.cams[cam]
        qc, depth, qid, A, B = self._zbuffer(cam, R_WC, p_WC)
        out = np.empty(depth.shape, np.float32)
        at = self.atlas
        raster.shade(rays.xs, rays.ys, rays.wpx, depth, qid, A, B, qc, self._tex, self._texel, self._off,
                     self._alb, at.data, at.offsets, at.size, out)
        return (out, depth) if with_depth else out

    def world_points(self, cam: int, R_WC: Array, p_WC: Array, uv: ArrayLike) -> Array:
        """The world point [m] (N, 3) that each pixel position ``uv`` (N, 2) of camera ``cam`` sees
        (sub-pixel positions allowed; NaN where the ray hits nothing)."""
        R_WC, p_WC = np.asarray(R_WC, float), np.asarray(p_WC, float)
        xy = self.cams[cam].model.undistort(uv)
        depth, _ = raster.cast_rays(np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1]),
                                    self._quads_in(R_WC, p_WC))
        P_C = np.column_stack([xy, np.ones(len(xy))]) * np.where(np.isfinite(depth), depth, np.nan)[:, None]
        return P_C @ R_WC.T + p_WC

    def project_visible(self, cam: int, R_WC: Array, p_WC: Array, P_W: ArrayLike,
                        border: float = 0.0) -> tuple[Array, Array]:
        """Pixels (N, 2) of world points ``P_W`` (N, 3) [m] and whether each is seen: in front,
        inside the image (``border`` px in) and not hidden by a nearer rectangle."""
        R_WC, p_WC = np.asarray(R_WC, float), np.asarray(p_WC, float)
        P_C = (np.asarray(P_W, float).reshape(-1, 3) - p_WC) @ R_WC
        m = self.cams[cam].model
        with np.errstate(invalid="ignore", divide="ignore"):
            uv = m.project(P_C)
        ok = (P_C[:, 2] > raster.Z_NEAR) & np.all(np.isfinite(uv), axis=1)
        ok[ok] = m.in_image(uv[ok], border)
        if ok.any():
            xy = P_C[ok, :2] / P_C[ok, 2:3]
            depth, _ = raster.cast_rays(np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1]),
                                        self._quads_in(R_WC, p_WC))
            ok[ok] = depth >= P_C[ok, 2] * (1.0 - _VISIBLE_RTOL) - 1e-9
        return uv, ok
