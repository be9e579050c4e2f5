"""Stereo KLT front end (CPI Sec. 7.1): grid FAST, temporal + left-to-right KLT, RANSAC, re-detection.

Per stereo frame:

1. image checks (size against the calibration and between the two cameras), optional CLAHE;
2. temporal KLT of the active left tracks (initial guess rotated by the gyroscope when given), a
   forward-backward check, then outlier rejection between the two frames: IMU-aided 2-point RANSAC
   (FnT eq. 4.5-4.6) with the given rotation, OpenCV 8-point RANSAC (as in CPI Sec. 7.1) without
   one or when the 2-point consensus is poor;
3. re-detection when fewer than ``redetect_ratio * n_features`` tracks survive: FAST corners on a
   uniform grid, at least ``min_distance`` px from each other and from the live tracks, new ids;
4. left-to-right KLT, forward-backward and calibrated epipolar checks: tracks matched in the last
   frame start from their right position moved with the left one; new features try a few depth
   hypotheses (CPI Sec. 7.1: stereo matches are made when features are initialized, then kept).

Observations come out as :class:`vinkit.datasets.FeatureTracks` rows: cam 0 for every live track,
cam 1 (same ``feature_id``) for its stereo matches; ids are never reused.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from vinkit.datasets import FeatureTracks
from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.geometry.so3 import Array
from vinkit.vision.camera import (
    CameraModel,
    epipolar_distance,
    essential_matrix,
    inverse_depth,
    relative_pose,
)
from vinkit.vision.ransac import RansacResult, ransac_2pt, ransac_8pt


@dataclass(frozen=True)
class TrackerConfig:
    """Front-end settings (pixels unless stated).

    Attributes:
        n_features: target number of live tracks in the left image.
        redetect_ratio: detect new features when live tracks fall below this fraction of the target
            (and always when there are none).
        grid: ``(columns, rows)`` of the detection grid; each cell gets an equal share of new corners.
        min_distance: minimum distance between features [px].
        fast_threshold: FAST intensity threshold.
        win_size: KLT window side [px]. 11 rather than the common 21: a translational KLT
            window is biased by the perspective change of what it sees, and the bias adds up
            along a track (rendered V1_01 path, 30 s: median drift 0.27 px and 3.8 % tracks more
            than 2 px off with 11; 0.35 px and 10.5 % with 21; ``scripts/render_results.md``).
        stereo_win_size: left-to-right KLT window side [px]. A stereo match is made afresh from
            the left point every frame (no drift to add up), and the two cameras' gains differ:
            the larger window matches more (real static V1_01 frames: median 106 stereo matches
            of 200 with 21, 78 with 11).
        pyramid_levels: temporal KLT pyramid levels above the full image.
        stereo_levels: left-to-right KLT pyramid levels. Kept low: coarse levels average near and
            far structure with different disparities and pull converged matches away.
        stereo_depths: depth hypotheses [m] that seed the left-to-right KLT of new features
            (``inf`` = the rotation-only guess); tried in order on the still unmatched ones.
        max_track_length: end a track after this many frames (None: never). KLT re-finds a
            point from its previous position every frame, so a track drifts with its age (on
            rendered sequences with exact ground truth, ``scripts/render_results.md``); ending
            old tracks bounds that drift, and a new feature takes the place. 40 frames (2 s at
            20 Hz) is longer than the VIO window, so the estimator loses no constraint.
        fb_threshold: forward-backward KLT error limit [px].
        epipolar_threshold: stereo point-to-epipolar-line limit [px, undistorted].
        disparity_tolerance: a stereo match may lie at most this far [px, approximately] beyond
            the infinity point of its epipolar line (negative depth) before it is rejected.
        ransac_threshold: temporal RANSAC Sampson-distance limit [px].
        fallback_inlier_ratio: below this 2-point inlier fraction the 8-point RANSAC is tried too
            and the larger consensus kept (guards against a wrong gyro rotation).
        border: keep features this far from the image edge [px].
        equalize: apply CLAHE before detection and tracking.
        seed: RANSAC sampling seed.
    """

    n_features: int = 200
    redetect_ratio: float = 0.9
    grid: tuple[int, int] = (8, 5)
    min_distance: float = 15.0
    fast_threshold: int = 15
    win_size: int = 11
    stereo_win_size: int = 21
    pyramid_levels: int = 3
    stereo_levels: int = 1
    stereo_depths: tuple[float, ...] = (np.inf, 3.0, 1.5, 0.9, 0.6)
    max_track_length: int | None = 40
    fb_threshold: float = 0.5
    epipolar_threshold: float = 2.0
    disparity_tolerance: float = 1.0
    ransac_threshold: float = 1.5
    fallback_inlier_ratio: float = 0.5
    border: int = 8
    equalize: bool = False
    seed: int = 0


@dataclass(frozen=True)
class FrameStats:
    """What one call of :meth:`StereoTracker.process` did.

    Attributes:
        timestamp_ns: frame time [ns].
        n_tracks: live left tracks after the frame.
        n_new: tracks started in this frame.
        n_lost: tracks lost (KLT failure, forward-backward, RANSAC outlier, left the image).
        n_stereo: live tracks with a right-image match.
        inlier_ratio: temporal RANSAC inlier fraction (NaN on the first frame).
        ransac_method: ``"2pt"``, ``"rotation"``, ``"8pt"`` or ``""`` (not run).
        ms: processing time [ms].
    """

    timestamp_ns: int
    n_tracks: int
    n_new: int
    n_lost: int
    n_stereo: int
    inlier_ratio: float
    ransac_method: str
    ms: float


class StereoTracker:
    """KLT tracker for a calibrated stereo (or monocular, ``cam1=None``) camera.

    Call :meth:`process` once per frame in time order; :meth:`tracks` returns every observation so
    far; :attr:`ages` maps each live feature id to the number of frames it has been seen;
    :attr:`last_ransac` is the temporal RANSAC of the last frame (its ``t`` is the translation
    direction between the two left cameras when the motion was not a pure rotation).
    """

    def __init__(self, cam0: CameraModel, cam1: CameraModel | None = None,
                 config: TrackerConfig | None = None):
        self.cam0, self.cam1 = cam0, cam1
        self.config = config or TrackerConfig()
        c = self.config
        self._fast = cv2.FastFeatureDetector_create(c.fast_threshold, nonmaxSuppression=True)
        self._clahe = cv2.createCLAHE(clipLimit=2.0, tileGridSize=(8, 8)) if c.equalize else None
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 20, 0.03)
        self._lk = {"winSize": (c.win_size, c.win_size), "criteria": criteria}
        self._lk_stereo = {"winSize": (c.stereo_win_size, c.stereo_win_size), "criteria": criteria}
        if cam1 is not None:
            self.T_10 = relative_pose(cam0, cam1)
            self.E_10 = essential_matrix(self.T_10)
            # Disparity tolerance as inverse depth: d [px] ~ f b rho.
            baseline = float(np.linalg.norm(self.T_10[:3, 3]))
            self._min_rho = c.disparity_tolerance / (cam1.focal * max(baseline, 1e-12))
        self._next_id = 0
        self._ids = np.zeros(0, np.int64)
        self._uv0 = np.zeros((0, 2), np.float32)
        self._xy0 = np.zeros((0, 2))  # undistorted normalized coordinates of _uv0
        self._uv1 = np.zeros((0, 2), np.float32)  # NaN where no right match
        self._xy1 = np.zeros((0, 2))
        self._age = np.zeros(0, np.int64)
        self._prev0: np.ndarray | None = None
        self._last_t: int | None = None
        self.last_ransac: RansacResult | None = None
        self._rows: list[FeatureTracks] = []

    # ------------------------------------------------------------------------------ public
    @property
    def ages(self) -> dict[int, int]:
        """Live feature id -> frames in which it was observed (including this one)."""
        return dict(zip(self._ids.tolist(), self._age.tolist(), strict=True))

    def tracks(self) -> FeatureTracks:
        """All observations so far (``features.csv`` rows)."""
        return FeatureTracks.concatenate(self._rows)

    def process(self, timestamp_ns: int, img0: np.ndarray, img1: np.ndarray | None = None,
                R_cur_prev: Array | None = None) -> FrameStats:
        """Track one frame.

        Args:
            timestamp_ns: frame time [ns].
            img0, img1: left and right grayscale uint8 images (``img1`` required iff ``cam1``).
            R_cur_prev: rotation from the previous left camera frame to this one (e.g. from the
                gyroscope, see :func:`vinkit.vision.ransac.camera_rotation`); enables the
                IMU-aided 2-point RANSAC and rotation-predicted KLT.
        """
        start = time.perf_counter()
        if self._last_t is not None and timestamp_ns <= self._last_t:
            raise VinkitError(f"frame timestamps must increase: {timestamp_ns} ns after "
                              f"{self._last_t} ns")
        img0, img1 = self._prepare(img0, img1)
        self._last_t = int(timestamp_ns)
        n_before = len(self._ids)
        inlier_ratio, method = float("nan"), ""
        self.last_ransac = None
        if self._prev0 is not None and n_before:
            self.last_ransac = res = self._track_temporal(img0, R_cur_prev)
            if res is not None:
                inlier_ratio, method = res.inlier_ratio, res.method
        n_lost = n_before - len(self._ids)
        n_new = self._detect(img0)
        if self.cam1 is not None:
            self._match_stereo(img0, img1, n_new)
        self._prev0 = img0
        self._record(timestamp_ns)
        ms = 1e3 * (time.perf_counter() - start)
        return FrameStats(int(timestamp_ns), len(self._ids), n_new, n_lost,
                          int(np.sum(np.isfinite(self._xy1[:, 0]))), inlier_ratio, method, ms)

    # ------------------------------------------------------------------------------ steps
    def _prepare(self, img0: np.ndarray, img1: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        for name, img in (("img0", img0), ("img1", img1)):
            if img is not None and (not isinstance(img, np.ndarray) or img.dtype != np.uint8):
                raise VinkitError(f"{name} must be a grayscale uint8 numpy image, got "
                                  f"{type(img).__name__} {getattr(img, 'dtype', '')}")
        self.cam0.check_image(img0, "img0 (cam0)")
        if self.cam1 is None:
            if img1 is not None:
                raise VinkitError("img1 given but the tracker has no cam1 calibration")
        else:
            if img1 is None:
                raise VinkitError("stereo tracker needs img1 (the cam1 image)")
            if img1.shape != img0.shape:
                raise VinkitError(f"stereo images differ in size: img0 is {img0.shape[1]}x"
                                  f"{img0.shape[0]}, img1 is {img1.shape[1]}x{img1.shape[0]}")
            self.cam1.check_image(img1, "img1 (cam1)")
        if self._clahe is not None:
            img0 = self._clahe.apply(img0)
            img1 = None if img1 is None else self._clahe.apply(img1)
        return img0, img1

    def _forward(self, img_a: np.ndarray, img_b: np.ndarray, pts: np.ndarray,
                 guess: np.ndarray | None, cam: CameraModel,
                 levels: int, lk: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Pyramidal KLT of ``pts`` from image a to b; returns (points in b, ok mask).

        OpenCV's Python binding cannot take prebuilt pyramids, so each call builds its own.
        """
        flags = cv2.OPTFLOW_USE_INITIAL_FLOW if guess is not None else 0
        nxt = None if guess is None else guess.astype(np.float32)
        fwd, st, _ = cv2.calcOpticalFlowPyrLK(img_a, img_b, pts, nxt, flags=flags,
                                              maxLevel=levels, **(lk or self._lk))
        return fwd, (st.ravel() == 1) & cam.in_image(fwd, self.config.border)

    def _backward_check(self, img_a: np.ndarray, img_b: np.ndarray, pts: np.ndarray,
                        fwd: np.ndarray, ok: np.ndarray, levels: int, lk: dict | None = None) -> np.ndarray:
        """``ok`` restricted to points that KLT back from b lands within ``fb_threshold`` px.

        Only the points still ``ok`` are tracked back (the check is the costliest step).
        """
        idx = np.flatnonzero(ok)
        if not len(idx):
            return ok
        back, st, _ = cv2.calcOpticalFlowPyrLK(img_b, img_a, fwd[idx], pts[idx].copy(),
                                               flags=cv2.OPTFLOW_USE_INITIAL_FLOW,
                                               maxLevel=levels, **(lk or self._lk))
        good = (st.ravel() == 1) & (np.linalg.norm(back - pts[idx], axis=1) < self.config.fb_threshold)
        out = ok.copy()
        out[idx[~good]] = False
        return out

    def _track_temporal(self, img0: np.ndarray, R_cur_prev: Array | None) -> RansacResult | None:
        prev = self._uv0
        guess = None
        if R_cur_prev is not None:
            rays = np.hstack([self._xy0, np.ones((len(prev), 1))])
            guess = self.cam0.project(rays @ np.asarray(R_cur_prev, dtype=float).T)
            guess = np.where(np.isfinite(guess), guess, prev)
        levels = self.config.pyramid_levels
        cur, ok = self._forward(self._prev0, img0, prev, guess, self.cam0, levels)
        ok = self._backward_check(self._prev0, img0, prev, cur, ok, levels)
        idx = np.flatnonzero(ok)
        xy_cur = self.cam0.undistort(cur[idx])
        has_ray = np.isfinite(xy_cur[:, 0])  # fisheye pixels >= 90 deg off-axis have none
        idx, xy_cur = idx[has_ray], xy_cur[has_ray]
        res = self._ransac(self._xy0[idx], xy_cur, R_cur_prev) if len(idx) >= 8 else None
        if res is not None:
            idx, xy_cur = idx[res.inliers], xy_cur[res.inliers]
        if self.config.max_track_length is not None:
            young = self._age[idx] < self.config.max_track_length
            idx, xy_cur = idx[young], xy_cur[young]
        self._ids, self._age = self._ids[idx], self._age[idx] + 1
        # The right point is predicted to move with the left one (small baseline).
        self._uv1 = self._uv1[idx] + (cur[idx] - prev[idx])
        self._uv0, self._xy0, self._xy1 = cur[idx], xy_cur, self._xy1[idx]
        return res

    def _ransac(self, x_prev: Array, x_cur: Array, R_cur_prev: Array | None) -> RansacResult | None:
        """Gyro-aided 2-point RANSAC; the 8-point one without a rotation or when it explains
        fewer than ``fallback_inlier_ratio`` of the tracks (a wrong gyro rotation or bias)."""
        thr = self.config.ransac_threshold / self.cam0.focal
        res = None
        if R_cur_prev is not None:
            res = ransac_2pt(x_prev, x_cur, R_cur_prev, thr, seed=self.config.seed)
            if res.inlier_ratio >= self.config.fallback_inlier_ratio:
                return res
        try:
            alt = ransac_8pt(x_prev, x_cur, thr)
        except DegenerateProblemError:
            return res
        return alt if res is None or alt.inliers.sum() > res.inliers.sum() else res

    def _detect(self, img0: np.ndarray) -> int:
        c = self.config
        want = c.n_features - len(self._ids)
        if want <= 0 or (len(self._ids) and len(self._ids) >= c.redetect_ratio * c.n_features):
            return 0
        mask = np.zeros(img0.shape, np.uint8)
        mask[c.border:-c.border, c.border:-c.border] = 255
        for u, v in np.round(self._uv0).astype(int):
            cv2.circle(mask, (int(u), int(v)), int(c.min_distance), 0, -1)
        new = detect_on_grid(self._fast, img0, mask, want, c.grid, c.min_distance)
        xy_new = self.cam0.undistort(new)
        has_ray = np.isfinite(xy_new[:, 0])
        new, xy_new = new[has_ray], xy_new[has_ray]
        n = len(new)
        self._ids = np.concatenate([self._ids, np.arange(self._next_id, self._next_id + n)])
        self._next_id += n
        self._age = np.concatenate([self._age, np.ones(n, np.int64)])
        self._uv0 = np.vstack([self._uv0, new]).astype(np.float32)
        self._xy0 = np.vstack([self._xy0, xy_new])
        self._uv1 = np.vstack([self._uv1, np.full((n, 2), np.nan, np.float32)])
        self._xy1 = np.vstack([self._xy1, np.full((n, 2), np.nan)])
        return n

    def _match_stereo(self, img0: np.ndarray, img1: np.ndarray, n_new: int) -> None:
        """Right-image matches of the tracks matched last frame and of the ``n_new`` new ones."""
        n = len(self._ids)
        uv1 = np.full((n, 2), np.nan, np.float32)
        known = np.flatnonzero(np.isfinite(self._uv1[:, 0]))
        self._stereo_klt(img0, img1, known, self._uv1[known], uv1)
        rays = np.hstack([self._xy0, np.ones((n, 1))])
        pending = np.arange(n - n_new, n)
        for depth in self.config.stereo_depths:
            if not len(pending):
                break
            P = rays[pending] if np.isinf(depth) else depth * rays[pending]
            shift = 0.0 if np.isinf(depth) else self.T_10[:3, 3]
            guess = self.cam1.project(P @ self.T_10[:3, :3].T + shift)
            ok = np.isfinite(guess[:, 0])
            self._stereo_klt(img0, img1, pending[ok], guess[ok], uv1)
            pending = pending[~np.isfinite(uv1[pending, 0])]
        self._uv1 = uv1
        self._xy1 = np.full((n, 2), np.nan)
        matched = np.isfinite(uv1[:, 0])
        self._xy1[matched] = self.cam1.undistort(uv1[matched])

    def _stereo_klt(self, img0: np.ndarray, img1: np.ndarray, idx: np.ndarray, guess: np.ndarray,
                    out: np.ndarray) -> None:
        """KLT left points ``idx`` into the right image from ``guess``; write passing ones to out."""
        if not len(idx):
            return
        levels = self.config.stereo_levels
        pts = self._uv0[idx]
        uv1, ok = self._forward(img0, img1, pts, guess, self.cam1, levels, self._lk_stereo)
        good = np.flatnonzero(ok)
        xy0, xy1 = self._xy0[idx[good]], self.cam1.undistort(uv1[good])
        d = epipolar_distance(self.E_10, xy0, xy1) * self.cam1.focal
        # Written as "not (passes)" so that NaN (no ray) is rejected too.
        ok[good[~(d < self.config.epipolar_threshold)]] = False
        ok[good[~(inverse_depth(self.T_10, xy0, xy1) >= -self._min_rho)]] = False
        ok = self._backward_check(img0, img1, pts, uv1, ok, levels, self._lk_stereo)
        out[idx[ok]] = uv1[ok]

    def _record(self, timestamp_ns: int) -> None:
        rows = [(0, self._ids, self._uv0, self._xy0)]
        stereo = np.isfinite(self._xy1[:, 0])
        if stereo.any():
            rows.append((1, self._ids[stereo], self._uv1[stereo], self._xy1[stereo]))
        for cam_id, ids, uv, xy in rows:
            n = len(ids)
            self._rows.append(FeatureTracks(np.full(n, timestamp_ns, np.int64),
                                            np.full(n, cam_id, int), ids.copy(),
                                            uv.astype(float), xy.copy()))


def detect_on_grid(detector: cv2.Feature2D, image: np.ndarray, mask: np.ndarray, n_wanted: int,
                   grid: tuple[int, int], min_distance: float) -> np.ndarray:
    """Up to ``n_wanted`` corners (M, 2) spread over a ``(cols, rows)`` grid.

    Each cell contributes its strongest corners (an equal share, leftovers go to the strongest
    remaining corners anywhere); accepted corners are at least ``min_distance`` px apart and
    inside ``mask`` (non-zero = allowed).
    """
    kps = detector.detect(image, mask)
    if not kps or n_wanted <= 0:
        return np.zeros((0, 2), np.float32)
    pts = np.array([k.pt for k in kps], np.float32)
    resp = np.array([k.response for k in kps])
    cols, rows = grid
    h, w = image.shape
    cell = (np.minimum(pts[:, 0] * cols // w, cols - 1) * rows
            + np.minimum(pts[:, 1] * rows // h, rows - 1)).astype(int)
    order = np.lexsort((-resp, cell))
    # Rank of each corner inside its cell (0 = strongest); visit rank 0 of all cells first, etc.
    first = np.r_[0, np.flatnonzero(np.diff(cell[order])) + 1]
    rank = np.arange(len(order)) - np.repeat(first, np.diff(np.r_[first, len(order)]))
    visit = order[np.lexsort((-resp[order], rank))]
    free = mask.copy()
    r = max(1, int(round(min_distance)))
    chosen: list[int] = []
    for i in visit:
        u, v = int(round(pts[i, 0])), int(round(pts[i, 1]))
        if free[min(v, h - 1), min(u, w - 1)]:
            chosen.append(i)
            if len(chosen) == n_wanted:
                break
            cv2.circle(free, (u, v), r, 0, -1)
    return pts[chosen]
