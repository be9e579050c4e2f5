"""Camera and feature-track simulation: pinhole projection of landmarks seen from the true trajectory.

Camera pose: ``T_WC = T_WB T_BS`` (``CameraCalibration.T_BS``, Kalibr convention). A landmark
``P_W`` is visible in a camera when its depth ``z_C`` lies in ``[min_depth, max_depth]`` and its
distorted projection falls inside the image, ``-0.5 <= u < W - 0.5`` (pixel centres at integers).
Projection and undistortion use OpenCV (radial-tangential: ``cv2.projectPoints``; equidistant:
``cv2.fisheye``), undistortion iterated to float64 precision.

Noise models: the CPI paper's 1 px white noise on ``(u, v)`` (Sec. 6), or the ICRA / FnT papers'
1 deg on the bearing (ICRA Sec. VI.A, FnT Sec. 3.3.2). Outliers are wrong associations: the
observation is replaced by a uniformly random pixel.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from vinkit.datasets import FeatureTracks, s_to_ns
from vinkit.errors import VinkitError
from vinkit.geometry.so3 import Array
from vinkit.sensors import CameraCalibration
from vinkit.sim.landmarks import LandmarkGenerator
from vinkit.sim.trajectory import Trajectory, check_positive

_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15)


def _dist(calib: CameraCalibration) -> Array:
    return np.asarray(calib.distortion, dtype=float)


def project(calib: CameraCalibration, P_C: Array) -> Array:
    """Pixels (N, 2) of camera-frame points ``P_C`` (N, 3) with ``z > 0``."""
    if len(P_C) == 0:
        return np.zeros((0, 2))
    obj = np.ascontiguousarray(P_C, dtype=np.float64).reshape(-1, 1, 3)
    zero = np.zeros(3)
    model = calib.distortion_model
    if model == "equidistant":
        uv, _ = cv2.fisheye.projectPoints(obj, zero, zero, calib.K, _dist(calib))
    elif model in ("radial-tangential", "none"):
        dist = _dist(calib) if model != "none" else np.zeros(4)
        uv, _ = cv2.projectPoints(obj, zero, zero, calib.K, dist)
    else:
        raise VinkitError(f"unknown distortion model {model!r}", source="calib.distortion_model")
    return uv.reshape(-1, 2)


def undistort(calib: CameraCalibration, uv: Array) -> Array:
    """Undistorted normalized coordinates (N, 2) of pixels ``uv`` (N, 2)."""
    if len(uv) == 0:
        return np.zeros((0, 2))
    pts = np.ascontiguousarray(uv, dtype=np.float64).reshape(-1, 1, 2)
    if calib.distortion_model == "equidistant":
        xy = cv2.fisheye.undistortPoints(pts, calib.K, _dist(calib), criteria=_CRITERIA)
    elif calib.distortion_model == "none":
        return (uv - np.asarray(calib.intrinsics[2:])) / np.asarray(calib.intrinsics[:2])
    else:
        xy = cv2.undistortPoints(pts, calib.K, _dist(calib), criteria=_CRITERIA)
    return xy.reshape(-1, 2)


def _monotonic_radius(k1: float, k2: float) -> float:
    """Largest normalized radius where radial distortion is still one-to-one (fold-over guard)."""
    # d/dr [r (1 + k1 r^2 + k2 r^4)] = 1 + 3 k1 r^2 + 5 k2 r^4 = 0, a quadratic in r^2.
    roots = np.roots([5.0 * k2, 3.0 * k1, 1.0]) if (k1 or k2) else np.array([])
    r2 = [r.real for r in np.atleast_1d(roots) if abs(r.imag) < 1e-12 and r.real > 0]
    return float(np.sqrt(min(r2))) if r2 else np.inf


@functools.lru_cache(maxsize=64)
def _radius_limit(model: str, distortion: tuple, intrinsics: tuple, resolution: tuple) -> float:
    """Normalized radius beyond which no point can project into the image.

    1.2 x the largest radius of the undistorted image border (a cheap pre-filter before projecting),
    capped by the radial-tangential fold-over radius.
    """
    calib = CameraCalibration(intrinsics, model, distortion, resolution)
    w, h = resolution
    u = np.linspace(-0.5, w - 0.5, 33)
    v = np.linspace(-0.5, h - 0.5, 33)
    border = np.vstack([np.column_stack([u, np.full_like(u, v[0])]), np.column_stack([u, np.full_like(u, v[-1])]),
                        np.column_stack([np.full_like(v, u[0]), v]), np.column_stack([np.full_like(v, u[-1]), v])])
    r_border = 1.2 * float(np.max(np.linalg.norm(undistort(calib, border), axis=1)))
    if model == "radial-tangential":
        return min(r_border, _monotonic_radius(*distortion[:2]))
    return r_border


def camera_poses(traj_R_WB: Array, traj_p_W: Array, calib: CameraCalibration) -> tuple[Array, Array]:
    """World poses ``(R_WC (N,3,3), p_WC (N,3))`` of a camera from body poses (``T_WC = T_WB T_BS``)."""
    T_BS = np.asarray(calib.T_BS, dtype=float)
    return traj_R_WB @ T_BS[:3, :3], traj_p_W + traj_R_WB @ T_BS[:3, 3]


def visible(calib: CameraCalibration, P_C: Array, min_depth: float, max_depth: float) -> tuple[Array, Array]:
    """Mask (N,) of points in view and their pixels (N, 2) (NaN where not in view)."""
    z = P_C[:, 2]
    ok = (z >= min_depth) & (z <= max_depth)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.hypot(P_C[:, 0], P_C[:, 1]) / z
    ok &= r < _radius_limit(calib.distortion_model, tuple(calib.distortion), tuple(calib.intrinsics),
                            tuple(calib.resolution))
    uv = np.full((len(P_C), 2), np.nan)
    uv[ok] = project(calib, P_C[ok])
    w, h = calib.resolution
    ok &= (uv[:, 0] >= -0.5) & (uv[:, 0] < w - 0.5) & (uv[:, 1] >= -0.5) & (uv[:, 1] < h - 0.5)
    return ok, uv


def _perturb_bearings(P_C: Array, sigma: float, rng: np.random.Generator) -> Array:
    """Rotate unit bearings by ``sigma`` [rad] per axis about two axes orthogonal to each bearing."""
    b = P_C / np.linalg.norm(P_C, axis=1, keepdims=True)
    helper = np.where(np.abs(b[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    e1 = np.cross(b, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(b, e1)
    n = sigma * rng.standard_normal((len(b), 2))
    rot = Rotation.from_rotvec(n[:, :1] * e1 + n[:, 1:] * e2)
    return rot.apply(b)


def _spawn(calib: CameraCalibration, R_WC: Array, p_WC: Array, n: int, depth: tuple[float, float],
           rng: np.random.Generator) -> Array:
    """``n`` world points at uniformly random pixels of the image and depths in ``depth`` [m]."""
    w, h = calib.resolution
    uv = rng.uniform([-0.5, -0.5], [w - 0.5, h - 0.5], size=(n, 2))
    z = rng.uniform(depth[0], depth[1], size=n)
    xy = undistort(calib, uv)
    P_C = np.column_stack([xy * z[:, None], z])
    return P_C @ R_WC.T + p_WC


def _streams(seed: int | np.random.Generator | None, n: int) -> list[np.random.Generator]:
    """``n`` independent generators derived from ``seed`` (an int, a generator or None)."""
    if isinstance(seed, np.random.Generator):
        return list(seed.spawn(n))
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


def _check_fraction(value: float, name: str) -> float:
    v = float(value)
    if not 0.0 <= v <= 1.0:
        raise VinkitError(f"expected a value in [0, 1], got {value!r}", source=name)
    return v


def simulate_features(
    traj: Trajectory,
    cam_times: ArrayLike,
    calibs: list[CameraCalibration],
    landmarks: ArrayLike | LandmarkGenerator,
    pixel_noise: float | None = None,
    angular_noise_deg: float | None = None,
    n_features: int | None = None,
    max_track_length: int | None = None,
    track_loss_rate: float = 0.0,
    min_depth: float = 0.2,
    max_depth: float = 40.0,
    outlier_rate: float = 0.0,
    seed: int | np.random.Generator | None = None,
    return_outliers: bool = False,
) -> tuple[FeatureTracks, Array] | tuple[FeatureTracks, Array, Array]:
    """Feature tracks of landmarks seen by one (mono) or more (stereo) cameras at ``cam_times``.

    Camera 0 drives tracking: a track continues while its landmark stays in cam0's view and is
    younger than ``max_track_length`` frames, and is lost at random with probability
    ``track_loss_rate`` per frame (geometric track lengths, like a real tracker); when fewer than ``n_features`` tracks remain, new
    ones start on random visible landmarks (a landmark seen again later gets a new ``feature_id``:
    re-detection), and generators with ``spawn_depth`` create new points in view if still short.
    Other cameras observe the tracked landmarks they see, with the same ``feature_id`` (stereo match).

    Args:
        traj: true motion; ``cam_times`` [s] are in its time base (``traj.t_origin_ns``).
        calibs: the true calibrations (with an extrinsic error already applied, if simulated).
        landmarks: (M, 3) world points [m] or a generator of :mod:`vinkit.sim.landmarks`.
        pixel_noise: white noise std on ``u`` and ``v`` [px] (default 1 px when no angular noise).
        angular_noise_deg: bearing noise [deg] per axis instead of pixel noise.
        n_features: features tracked per frame (None: every visible landmark).
        max_track_length: frames after which a track ends (None: unlimited).
        track_loss_rate: probability in [0, 1] that a track ends at a frame.
        min_depth, max_depth: depth limits [m] in the camera frame.
        outlier_rate: probability that an observation is a wrong association (random pixel).
        seed: seed or generator (landmark draws, selection, noise, outliers in a fixed order).
        return_outliers: also return the (N,) boolean outlier mask of the rows.

    Returns:
        ``(tracks, landmarks_by_id)`` (+ ``outliers``): observations sorted by time then camera;
        ``landmarks_by_id[feature_id]`` is the true world point [m] of each track. Noise-free
        observations satisfy ``uv == project(calib, P_C)`` and ``xy == P_C[:2] / P_C[2]``.
    """
    cam_times = np.atleast_1d(np.asarray(cam_times, dtype=float))
    if cam_times.ndim != 1 or len(cam_times) == 0 or np.any(np.diff(cam_times) <= 0):
        raise VinkitError("expected a non-empty, strictly increasing (N,) array [s]", source="cam_times")
    if not calibs:
        raise VinkitError("expected at least one CameraCalibration", source="calibs")
    if pixel_noise is not None and angular_noise_deg is not None and pixel_noise > 0:
        raise VinkitError("give either pixel_noise or angular_noise_deg, not both", source="pixel_noise")
    sigma_px = 1.0 if pixel_noise is None and angular_noise_deg is None else float(pixel_noise or 0.0)
    sigma_ang = np.deg2rad(float(angular_noise_deg or 0.0))
    if sigma_px < 0 or sigma_ang < 0 or not np.isfinite(sigma_px + sigma_ang):
        raise VinkitError("noise standard deviations must be finite and >= 0", source="pixel_noise")
    min_depth = check_positive(min_depth, "min_depth")
    if not max_depth > min_depth:
        raise VinkitError(f"must exceed min_depth={min_depth} m, got {max_depth!r}", source="max_depth")
    _check_fraction(outlier_rate, "outlier_rate")
    _check_fraction(track_loss_rate, "track_loss_rate")
    for name, value in (("n_features", n_features), ("max_track_length", max_track_length)):
        if value is not None and (int(value) != value or value < 1):
            raise VinkitError(f"expected a whole number >= 1 or None, got {value!r}", source=name)
    # Independent streams: the tracks chosen do not depend on the noise or outlier settings.
    rng, noise_rng, outlier_rng = _streams(seed, 3)
    if hasattr(landmarks, "initial"):
        book = _TrackBook(landmarks.initial(traj, rng), landmarks.spawn_depth)
    else:
        book = _TrackBook(np.asarray(landmarks, dtype=float).reshape(-1, 3), None)
    depth_range = (None if book.spawn_depth is None else
                   (max(book.spawn_depth[0], min_depth), min(book.spawn_depth[1], max_depth)))
    st = traj.state(cam_times)
    poses = [camera_poses(st.R_WB, st.p_W, c) for c in calibs]
    t_ns = s_to_ns(cam_times, traj.t_origin_ns)
    rows: list[tuple] = []
    for k in range(len(cam_times)):
        R0, p0 = poses[0][0][k], poses[0][1][k]
        vis0, _ = visible(calibs[0], (book.P_W - p0) @ R0, min_depth, max_depth)
        keep = vis0 & (rng.random(len(vis0)) >= track_loss_rate) if track_loss_rate > 0 else vis0
        book.end_tracks(keep, max_track_length)
        if n_features is None:
            book.start_tracks(np.flatnonzero(vis0 & (book.fid < 0) & ~book.just_ended))
        else:
            book.fill(vis0, int(n_features), rng, functools.partial(
                _spawn, calibs[0], R0, p0, depth=depth_range, rng=rng))
        tracked = book.tracked()
        for c, calib in enumerate(calibs):
            R_WC, p_WC = poses[c][0][k], poses[c][1][k]
            P_C = (book.P_W[tracked] - p_WC) @ R_WC
            ok = (np.ones(len(tracked), dtype=bool) if c == 0
                  else visible(calib, P_C, min_depth, max_depth)[0])
            rows.append((c, k, book.fid[tracked[ok]],
                         *_measure(calib, P_C[ok], sigma_px, sigma_ang, outlier_rate, noise_rng,
                                   outlier_rng)))

    tracks = FeatureTracks.concatenate([
        FeatureTracks(np.full(len(fid), t_ns[k], dtype=np.int64), np.full(len(fid), c, dtype=int),
                      fid, uv, xy)
        for c, k, fid, uv, xy, _ in rows
    ])
    order = np.lexsort((tracks.cam_id, tracks.t_ns))
    tracks = tracks.select(order)
    landmarks_by_id = book.P_W[np.asarray(book.fid_landmark, dtype=int)].reshape(-1, 3)
    if return_outliers:
        outliers = np.concatenate([r[-1] for r in rows])[order] if rows else np.zeros(0, bool)
        return tracks, landmarks_by_id, outliers
    return tracks, landmarks_by_id


class _TrackBook:
    """Landmarks, which of them are tracked (``fid >= 0``: their feature id) and for how long."""

    def __init__(self, P_W: Array, spawn_depth: tuple[float, float] | None):
        self.P_W = P_W
        self.spawn_depth = spawn_depth
        self.fid = np.full(len(P_W), -1, dtype=np.int64)
        self.age = np.zeros(len(P_W), dtype=np.int64)
        self.just_ended = np.zeros(len(P_W), dtype=bool)
        self.fid_landmark: list[int] = []

    def end_tracks(self, keep: Array, max_length: int | None) -> None:
        """Age the tracks; end those not in ``keep`` (out of cam0's view, lost) or too old."""
        active = self.fid >= 0
        self.age[active] += 1
        too_old = self.age >= max_length if max_length is not None else False
        self.just_ended = active & (~keep | too_old)
        self.fid[self.just_ended] = -1

    def start_tracks(self, landmarks: Array) -> None:
        """New feature ids for ``landmarks`` (indices), in order."""
        self.fid[landmarks] = len(self.fid_landmark) + np.arange(len(landmarks))
        self.age[landmarks] = 0
        self.fid_landmark.extend(landmarks.tolist())

    def fill(self, visible0: Array, n: int, rng: np.random.Generator, spawn) -> None:
        """Top up to ``n`` tracks: random visible free landmarks, then ``spawn(k)`` new points."""
        need = n - int(np.sum(self.fid >= 0))
        if need <= 0:
            return
        free = np.flatnonzero(visible0 & (self.fid < 0) & ~self.just_ended)
        pick = rng.permutation(free)[:need]
        short = need - len(pick)
        if short > 0 and self.spawn_depth is not None:
            first = len(self.P_W)
            self.P_W = np.vstack([self.P_W, spawn(short)])
            self.fid = np.concatenate([self.fid, np.full(short, -1, dtype=np.int64)])
            self.age = np.concatenate([self.age, np.zeros(short, dtype=np.int64)])
            self.just_ended = np.concatenate([self.just_ended, np.zeros(short, dtype=bool)])
            pick = np.concatenate([pick, np.arange(first, first + short)])
        self.start_tracks(pick)

    def tracked(self) -> Array:
        """Indices of tracked landmarks, ordered by feature id."""
        idx = np.flatnonzero(self.fid >= 0)
        return idx[np.argsort(self.fid[idx])]


def _measure(calib: CameraCalibration, P_C: Array, sigma_px: float, sigma_ang: float,
             outlier_rate: float, rng: np.random.Generator,
             outlier_rng: np.random.Generator) -> tuple[Array, Array, Array]:
    """Measured pixels, normalized coordinates and outlier flags of camera-frame points."""
    if sigma_ang > 0:
        P_C = _perturb_bearings(P_C, sigma_ang, rng)
    uv = project(calib, P_C)
    xy = P_C[:, :2] / P_C[:, 2:]
    if sigma_px > 0:
        uv = uv + sigma_px * rng.standard_normal(uv.shape)
        xy = undistort(calib, uv)
    outlier = (outlier_rng.random(len(uv)) < outlier_rate if outlier_rate > 0
               else np.zeros(len(uv), bool))
    if outlier.any():
        w, h = calib.resolution
        uv[outlier] = outlier_rng.uniform([-0.5, -0.5], [w - 0.5, h - 0.5], size=(int(outlier.sum()), 2))
        xy[outlier] = undistort(calib, uv[outlier])
    return uv, xy, outlier
