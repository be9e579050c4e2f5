"""Rectified stereo keyframes for direct alignment: pyramids, SGBM depth, pixel selection (CPI Sec. 5.2).

A :class:`StereoRig` rectifies the raw pair of a calibrated stereo camera (OpenCV
``stereoRectify``; the rectified left camera ``R`` is the original left camera ``C`` rotated by
``R_RC``, so ``T_BR = T_BC [R_RC^T 0; 0 1]``). Everything downstream (depth, alignment) lives in
the rectified left camera: a pinhole with focal ``f`` [px], principal point ``(cu, cv)`` and a
horizontal baseline ``b`` [m], so epipolar lines are image rows.

:func:`make_keyframe` turns one rectified pair into a :class:`Keyframe`: at every pyramid level
(``cv2.pyrDown``; intrinsics of level ``l``: ``f / 2^l``, ``(c + 0.5) / 2^l - 0.5`` with pixel
centres at integers) the disparity from OpenCV's ``StereoSGBM`` (eq. 116), the pixels with a high
intensity gradient along the epipolar line (``|I_x|``), their 3-D points ``p_R = z K^-1 [u v 1]``
with ``z = f b / d`` [m], ``d`` refined from SGBM's value to the minimum of eq. 116 over a
small window (:func:`refine_disparity`), and the disparity variance of eq. 117,
``sigma_d^2 = sigma_rd^2 / I_Rx^2`` with ``sigma_rd^2 = 2 sigma_int^2`` and ``I_Rx`` the
x-gradient of the right image at the match ``(u - d, v)`` (summed over the window). The
per-pixel photometric variance of eq. 114-115 depends on the relative pose, so the alignment evaluates it
(:func:`vinkit.vision.direct.alignment.residual_variance`).

Intensities are in the image's own units (DN for 8-bit images); ``sigma_int`` [DN] is the white
noise of one raw pixel. Pyramid levels average pixels, so the white noise of level ``l`` is
``sigma_int * PYR_NOISE_GAIN^l`` (the 5x5 binomial kernel of ``pyrDown``); what the level's stereo
match residuals show is used where it is larger (:func:`level_noise`), and that noise is the
level's ``sigma_int`` in eq. 114 and 117.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from vinkit.errors import VinkitError
from vinkit.geometry.so3 import Array
from vinkit.vision.camera import CameraModel, relative_pose

#: Std gain of white noise through one ``pyrDown`` (sum of squares of the 2-D binomial kernel,
#: square-rooted: ``70 / 256``).
PYR_NOISE_GAIN = 70.0 / 256.0


@dataclass(frozen=True)
class Pinhole:
    """Pinhole intrinsics of one pyramid level of the rectified left camera.

    Attributes:
        f: focal length [px] (the same along u and v after rectification).
        cu, cv: principal point [px] (pixel centres at integers).
        width, height: image size [px].
    """

    f: float
    cu: float
    cv: float
    width: int
    height: int

    def level(self, lv: int) -> Pinhole:
        """Intrinsics of pyramid level ``lv`` (each level halves the image with ``pyrDown``)."""
        s = 0.5 ** lv
        w, h = self.width, self.height
        for _ in range(lv):
            w, h = (w + 1) // 2, (h + 1) // 2
        return Pinhole(self.f * s, (self.cu + 0.5) * s - 0.5, (self.cv + 0.5) * s - 0.5, w, h)


_CV_LENS = {"radial-tangential": "radtan", "none": "radtan", "equidistant": "fisheye"}


class StereoRig:
    """Rectification of a calibrated stereo pair (module docstring).

    Args:
        left, right: the two cameras (intrinsics, lens, ``T_BC`` in the IMU frame B).

    Attributes:
        intrinsics: :class:`Pinhole` of the rectified left camera (level 0).
        baseline: ``b`` [m], distance between the rectified optical centres along x.
        T_BR: 4x4 pose of the rectified left camera in the IMU frame.
    """

    def __init__(self, left: CameraModel, right: CameraModel):
        if tuple(left.resolution) != tuple(right.resolution):
            raise VinkitError(f"stereo cameras must have the same resolution, got {left.resolution} (left) "
                              f"and {right.resolution} (right)", source="camera calibration")
        if _CV_LENS[left.distortion_model] != _CV_LENS[right.distortion_model]:
            raise VinkitError("both stereo cameras need the same lens family", source="camera calibration")
        self.left, self.right = left, right
        size = tuple(int(x) for x in left.resolution)
        T_rl = relative_pose(left, right)  # left camera -> right camera
        R, t = np.ascontiguousarray(T_rl[:3, :3]), np.ascontiguousarray(T_rl[:3, 3]).reshape(3, 1)
        K1, K2 = left.K, right.K
        if _CV_LENS[left.distortion_model] == "fisheye":
            D1, D2 = (np.asarray(c.distortion, float).reshape(4, 1) for c in (left, right))
            R1, R2, P1, P2, _ = cv2.fisheye.stereoRectify(K1, D1, K2, D2, size, R, t,
                                                          flags=cv2.CALIB_ZERO_DISPARITY, balance=0.0)
            maps = [cv2.fisheye.initUndistortRectifyMap(K, D, Rr, P, size, cv2.CV_32FC1)
                    for K, D, Rr, P in ((K1, D1, R1, P1), (K2, D2, R2, P2))]
        else:
            D1, D2 = (np.zeros(4) if not c.distortion else np.asarray(c.distortion, float) for c in (left, right))
            R1, R2, P1, P2, *_ = cv2.stereoRectify(K1, D1, K2, D2, size, R, t, flags=cv2.CALIB_ZERO_DISPARITY,
                                                   alpha=0.0)
            maps = [cv2.initUndistortRectifyMap(K, D, Rr, P, size, cv2.CV_32FC1)
                    for K, D, Rr, P in ((K1, D1, R1, P1), (K2, D2, R2, P2))]
        if abs(P2[1, 3]) > 1e-6 * abs(P2[0, 3]) or P2[0, 3] >= 0:
            raise VinkitError("the stereo pair must be left-right (camera 1 to the right of camera 0) for the "
                              "direct front end", source="camera calibration")
        self._maps = maps
        f = float(P1[0, 0])
        self.intrinsics = Pinhole(f, float(P1[0, 2]), float(P1[1, 2]), size[0], size[1])
        self.baseline = float(-P2[0, 3] / P2[0, 0])
        T_CR = np.eye(4)
        T_CR[:3, :3] = np.asarray(R1).T  # R1 maps original left-camera coordinates to rectified ones
        self.T_BR = left.T_BC @ T_CR

    def rectify(self, left: np.ndarray, right: np.ndarray | None = None, source: str | None = None
                ) -> tuple[np.ndarray, np.ndarray | None]:
        """Rectified ``float32`` images of a raw pair (``right`` may be None: query frames only need
        the left one). Raises :class:`VinkitError` naming ``source`` on a size mismatch."""
        w, h = self.intrinsics.width, self.intrinsics.height
        out = []
        for img, (mx, my), name in ((left, self._maps[0], "left"), (right, self._maps[1], "right")):
            if img is None:
                out.append(None)
                continue
            if img.ndim != 2 or img.shape != (h, w):
                raise VinkitError(f"{name} image is {img.shape[::-1]} px but the calibration says {w}x{h} "
                                  "grayscale", source)
            out.append(cv2.remap(np.asarray(img, np.float32), mx, my, cv2.INTER_LINEAR,
                                 borderMode=cv2.BORDER_REPLICATE))
        return out[0], out[1]


def pyramid(image: np.ndarray, levels: int) -> list[np.ndarray]:
    """``levels`` images, level 0 = ``image`` (``float32``), each next one ``cv2.pyrDown`` of the last."""
    out = [np.asarray(image, np.float32)]
    for _ in range(levels - 1):
        out.append(cv2.pyrDown(out[-1]))
    return out


def gradients(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Central-difference gradients ``(I_x, I_y)`` [intensity/px] (one-sided at the border), the
    derivative that bilinear interpolation of the image approximates."""
    gx = np.empty_like(image)
    gy = np.empty_like(image)
    gx[:, 1:-1] = 0.5 * (image[:, 2:] - image[:, :-2])
    gx[:, 0], gx[:, -1] = image[:, 1] - image[:, 0], image[:, -1] - image[:, -2]
    gy[1:-1] = 0.5 * (image[2:] - image[:-2])
    gy[0], gy[-1] = image[1] - image[0], image[-1] - image[-2]
    return gx, gy


@dataclass(frozen=True)
class DepthConfig:
    """Keyframe depth and pixel selection settings.

    Attributes:
        levels: pyramid levels (level 0 is the full image).
        first_level: finest level given depth (finer ones are None: an alignment that stops at a
            coarser level needs no full-resolution SGBM).
        sigma_int: white noise std of one raw pixel [intensity units, DN].
        min_depth: nearest depth SGBM searches for [m] (sets the disparity range).
        block: SGBM block size [px] at every level.
        min_gradient: least ``|I_x|`` [intensity/px] of a selected pixel at level 0 (scaled with the
            noise at coarser levels).
        min_disparity: least disparity [px] of a selected pixel (farther points carry little).
        cell: at most one pixel (the highest gradient) per ``cell x cell`` block [px] at
            ``first_level`` (halved at each coarser level, whose covariance is never used):
            disparities of pixels closer than the refinement window share their errors, and
            eq. 122 treats every pixel as independent.
        window: side [px] of the window of the disparity refinement (:func:`refine_disparity`);
            not larger than ``cell``, so that windows of ``first_level`` do not overlap.
        max_pixels: at most this many pixels per level (the highest gradients).
        border: pixels this close to the image edge are not selected [px].
    """

    levels: int = 4
    first_level: int = 0
    sigma_int: float = 2.0
    min_depth: float = 0.4
    block: int = 5
    min_gradient: float = 6.0
    min_disparity: float = 1.0
    cell: int = 5
    window: int = 5
    max_pixels: int = 4000
    border: int = 4


@dataclass(frozen=True)
class KeyframeLevel:
    """Selected pixels of one pyramid level of a keyframe.

    Attributes:
        cam: intrinsics of this level.
        uv: (N, 2) pixel positions [px] in the left image.
        points: (N, 3) their 3-D points ``p_R`` [m] in the rectified left camera.
        intensity: (N,) ``I_C1L(u, v)``.
        disparity: (N,) ``d`` [px] (eq. 116).
        var_disparity: (N,) ``sigma_d^2`` [px^2] (eq. 117).
        sigma_int: intensity noise std of this level.
        image: the level's left image (``float32``).
    """

    cam: Pinhole
    uv: Array
    points: Array
    intensity: Array
    disparity: Array
    var_disparity: Array
    sigma_int: float
    image: np.ndarray


@dataclass(frozen=True)
class Keyframe:
    """A stereo keyframe: :class:`KeyframeLevel` per pyramid level (0 = full resolution; None
    below :attr:`DepthConfig.first_level`)."""

    levels: list[KeyframeLevel | None]
    baseline: float

    @property
    def finest(self) -> KeyframeLevel:
        """The finest level that has depth."""
        return next(kl for kl in self.levels if kl is not None)


def sgbm_disparity(left: np.ndarray, right: np.ndarray, max_disp: float, block: int) -> np.ndarray:
    """Sub-pixel disparity [px] (H, W) of a rectified pair by ``cv2.StereoSGBM`` (eq. 116; NaN
    where SGBM gives none), searching ``[0, max_disp]`` (rounded up to a multiple of 16)."""
    nd = int(max(16, 16 * np.ceil(max_disp / 16.0)))
    sgbm = cv2.StereoSGBM_create(minDisparity=0, numDisparities=nd, blockSize=block, P1=8 * block * block,
                                 P2=32 * block * block, disp12MaxDiff=1, uniquenessRatio=10,
                                 speckleWindowSize=50, speckleRange=2, mode=cv2.STEREO_SGBM_MODE_SGBM)
    to8 = [np.clip(np.rint(x), 0, 255).astype(np.uint8) for x in (left, right)]
    d = sgbm.compute(to8[0], to8[1]).astype(np.float32) / 16.0
    d[d <= 0] = np.nan
    return d


def bilinear(image: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Bilinear samples (N,) or (N, C) of ``image`` (H, W[, C]) at ``(u, v)`` [px], clamped to the
    image. Exact in float64 (``cv2.remap`` rounds positions to 1/32 px, which the alignment's
    sub-pixel steps and its finite-difference checks would see)."""
    h, w = image.shape[:2]
    u = np.clip(u, 0.0, w - 1.0)
    v = np.clip(v, 0.0, h - 1.0)
    x0 = np.minimum(u.astype(np.int64), w - 2)
    y0 = np.minimum(v.astype(np.int64), h - 2)
    fx, fy = u - x0, v - y0
    flat = image.reshape(h * w, -1)
    i = y0 * w + x0
    if flat.shape[1] == 1:
        flat = flat[:, 0]
    else:
        fx, fy = fx[:, None], fy[:, None]
    top = flat[i] * (1.0 - fx) + flat[i + 1] * fx
    bottom = flat[i + w] * (1.0 - fx) + flat[i + w + 1] * fx
    return top * (1.0 - fy) + bottom * fy


def _best_per_cell(score: np.ndarray, cell: int) -> np.ndarray:
    """Flat indices of the best pixel (highest ``score``, only scores >= 0) of each ``cell x cell``
    block of ``score`` (H, W)."""
    h, w = score.shape
    hc, wc = h // cell, w // cell
    blocks = score[:hc * cell, :wc * cell].reshape(hc, cell, wc, cell).transpose(0, 2, 1, 3).reshape(hc, wc, -1)
    k = blocks.argmax(axis=2)
    best = np.take_along_axis(blocks, k[..., None], axis=2)[..., 0]
    ci, cj = np.nonzero(best >= 0)
    k = k[ci, cj]
    return np.sort((ci * cell + k // cell) * w + cj * cell + k % cell)


def refine_disparity(left: np.ndarray, right: np.ndarray, grad_right: np.ndarray, u: np.ndarray, v: np.ndarray,
                     d0: np.ndarray, half: int, iterations: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Maximum-likelihood disparity (eq. 116) over a ``(2 half + 1)^2`` window by Gauss-Newton
    from SGBM's ``d0`` [px], and its variance (eq. 117 summed over the window).

    Residuals ``e_d = I_L(v', u') - I_R(v', u' - d)`` of the window pixels, ``d e_d / d d =
    I_Rx(v', u' - d)``; ``sigma_d^2 = sigma_rd^2 / sum I_Rx^2`` with ``sigma_rd^2 = 2 sigma_int^2``
    is eq. 117 for a window (one pixel: exactly eq. 117). SGBM's own sub-pixel value (a parabola
    through matching costs smoothed along its paths) is biased towards whole pixels and its errors
    are shared far beyond the block; this estimate has the error eq. 117 says, independent between
    non-overlapping windows. Pixels whose estimate leaves SGBM's by more than 1 px (another local
    minimum) keep SGBM's value and the one-pixel variance of the match.

    Returns:
        ``(d, sum I_Rx^2, s2)`` per pixel, ``s2`` the mean squared residual ``e_d^2`` of the window
        at ``d`` (``n - 1`` degrees of freedom; NaN where SGBM's value is kept) [intensity^2].
    """
    offs = np.arange(-half, half + 1, dtype=float)
    du, dv = (a.ravel() for a in np.meshgrid(offs, offs))
    U, V = u[:, None] + du, v[:, None] + dv
    h, w = left.shape
    # the window pixels are on whole pixels and the match moves along the row (rectified pair): the
    # left image is read as is and the right one by 1-D linear interpolation along x (what
    # :func:`bilinear` gives at a whole row, without the second row)
    rows = np.clip(V, 0, h - 1).astype(np.int64) * w
    IL = left.ravel()[rows + np.clip(U, 0, w - 1).astype(np.int64)].astype(float)
    R_flat, G_flat = right.ravel(), grad_right.ravel()

    def row_sample(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        X = np.clip(X, 0.0, w - 1.0)
        x0 = np.minimum(X.astype(np.int64), w - 2)
        fx = X - x0
        i = rows + x0
        return (R_flat[i] * (1.0 - fx) + R_flat[i + 1] * fx,
                G_flat[i] * (1.0 - fx) + G_flat[i + 1] * fx)

    d = d0.copy()
    for _ in range(iterations):
        r_val, g = row_sample(U - d[:, None])
        e = IL - r_val
        d = d - (g * e).sum(axis=1) / np.maximum((g * g).sum(axis=1), 1e-9)
    r_val, g = row_sample(U - d[:, None])
    g2 = (g ** 2).sum(axis=1)
    s2 = ((IL - r_val) ** 2).sum(axis=1) / max(U.shape[1] - 1, 1)
    bad = ~(np.abs(d - d0) <= 1.0)
    d[bad] = d0[bad]
    g2[bad] = bilinear(grad_right, u[bad] - d0[bad], v[bad]) ** 2
    s2[bad] = np.nan
    return d, g2, s2


def level_noise(sigma_white: float, s2: np.ndarray) -> float:
    """Intensity noise std [DN] of one pyramid level: the larger of the white-noise value
    ``sigma_white`` (``sigma_int PYR_NOISE_GAIN^l``) and the one the level's stereo match shows,
    ``sqrt(median(s2) / 2)`` (eq. 116-117: ``sigma_rd^2 = 2 sigma_int^2`` is the variance of the
    match residual ``e_d``; ``s2`` from :func:`refine_disparity`).

    ``pyrDown`` divides only white noise by ``PYR_NOISE_GAIN``; what it does not average (aliasing of
    the texture by the subsampling, bilinear interpolation error, noise made spatially correlated by
    the rectification's remap) does not shrink, so at coarser levels the white-noise value is too
    small (measured on rendered V1_01 keyframes: 1.3x at level 1, 5x at level 2), and eq. 114 and
    117 with it make the disparities and eq. 122 overconfident. The match residual contains all of
    it; the median keeps occlusions and wrong matches out.
    """
    s2 = s2[np.isfinite(s2)]
    if s2.size == 0:
        return float(sigma_white)
    return float(max(sigma_white, np.sqrt(0.5 * np.median(s2))))


def make_keyframe(left: np.ndarray, right: np.ndarray, cam: Pinhole, baseline: float,
                  config: DepthConfig = DepthConfig()) -> Keyframe:
    """Keyframe of a rectified pair (module docstring; CPI eq. 116-117).

    Args:
        left, right: rectified images (H, W) of the rectified camera ``cam`` (level 0).
        cam: intrinsics of the rectified left camera.
        baseline: stereo baseline ``b`` [m].
        config: :class:`DepthConfig`.
    """
    if left.shape != right.shape:
        raise VinkitError(f"stereo images differ in size: {left.shape[::-1]} and {right.shape[::-1]}")
    pl, pr = pyramid(left, config.levels), pyramid(right, config.levels)
    out: list[KeyframeLevel | None] = [None] * config.first_level
    for lv in range(config.first_level, config.levels):
        c = cam.level(lv)
        sigma = config.sigma_int * PYR_NOISE_GAIN ** lv
        L, R = pl[lv], pr[lv]
        d = sgbm_disparity(L, R, c.f * baseline / config.min_depth, max(3, config.block - 2 * (lv > 1)))
        gx, _ = gradients(L)
        gxr, _ = gradients(R)
        h, w = L.shape
        v, u = np.mgrid[0:h, 0:w]
        b = config.border
        ok = (np.isfinite(d) & (d >= config.min_disparity) & (np.abs(gx) >= config.min_gradient * sigma
                                                                / config.sigma_int)
              & (u >= b) & (u < w - b) & (v >= b) & (v < h - b))
        idx = _best_per_cell(np.where(ok, np.abs(gx), -1.0), max(1, config.cell >> (lv - config.first_level)))
        if idx.size > config.max_pixels:
            idx = idx[np.argpartition(-np.abs(gx.ravel()[idx]), config.max_pixels)[:config.max_pixels]]
            idx.sort()
        uu, vv, dd = u.ravel()[idx].astype(float), v.ravel()[idx].astype(float), d.ravel()[idx].astype(float)
        dd, g2, s2 = refine_disparity(L, R, gxr, uu, vv, dd, config.window // 2)
        sig_l = level_noise(sigma, s2)
        # eq. 117 with sigma_rd^2 = 2 sigma_int^2; a flat right match would give an infinite variance
        var_d = 2.0 * sig_l ** 2 / np.maximum(g2, (0.25 * config.min_gradient * sigma / config.sigma_int) ** 2)
        z = c.f * baseline / dd
        pts = np.column_stack([(uu - c.cu) / c.f * z, (vv - c.cv) / c.f * z, z])
        out.append(KeyframeLevel(c, np.column_stack([uu, vv]), pts, bilinear(L, uu, vv).astype(float), dd, var_d,
                                 sig_l, L))
    return Keyframe(out, float(baseline))
