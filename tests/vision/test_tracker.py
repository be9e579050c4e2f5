"""Stereo KLT tracker: synthetic shifts with known truth, and the real EuRoC V1_01 frames."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vinkit.datasets import load_euroc
from vinkit.errors import VinkitError
from vinkit.geometry import make_T
from vinkit.vision.camera import CameraModel, relative_pose
from vinkit.vision.frontend import stereo_epipolar_errors
from vinkit.vision.tracker import StereoTracker, TrackerConfig, detect_on_grid

W, H = 640, 480
PINHOLE = CameraModel((400.0, 400.0, 319.5, 239.5), "none", (), (W, H), np.eye(4))


def texture(seed: int, w: int = W + 60, h: int = H + 60) -> np.ndarray:
    """Random blob texture with corners everywhere (smoothed noise, contrast-stretched)."""
    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(rng.uniform(0, 255, (h, w)).astype(np.float32), (0, 0), 2.0)
    img = cv2.normalize(img, None, 0, 255, cv2.NORM_MINMAX)
    return img.astype(np.uint8)


def shifted(img: np.ndarray, du: float, dv: float) -> np.ndarray:
    """Crop of ``img`` moved by (du, dv) px (bilinear), so content at uv appears at uv + (du, dv)."""
    M = np.float32([[1, 0, du], [0, 1, dv]])
    return cv2.warpAffine(img, M, (img.shape[1], img.shape[0]), flags=cv2.INTER_LINEAR)[30:30 + H,
                                                                                         30:30 + W]


def test_grid_detection_is_spread_and_respects_min_distance():
    img = texture(0)[:H, :W]
    fast = cv2.FastFeatureDetector_create(10)
    mask = np.full((H, W), 255, np.uint8)
    pts = detect_on_grid(fast, img, mask, 160, (8, 5), 20.0)
    assert len(pts) == 160
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2) + np.eye(len(pts)) * 1e9
    assert d.min() >= 19.0  # rounding to the mask's pixel grid
    cells = np.minimum(pts[:, 0] * 8 // W, 7) * 5 + np.minimum(pts[:, 1] * 5 // H, 4)
    counts = np.bincount(cells.astype(int), minlength=40)
    assert counts.min() >= 2 and counts.max() <= 6  # every cell gets its share (160 / 40 = 4)
    mask[:, : W // 2] = 0
    assert np.all(detect_on_grid(fast, img, mask, 50, (8, 5), 20.0)[:, 0] >= W // 2)


def test_klt_recovers_a_known_subpixel_shift_and_keeps_ids():
    base = texture(1)
    tracker = StereoTracker(PINHOLE, config=TrackerConfig(n_features=150))
    tracker.process(0, shifted(base, 0.0, 0.0))
    first = tracker.tracks()
    stats = tracker.process(50_000_000, shifted(base, 3.3, -1.7))
    assert stats.n_lost <= 5 and stats.n_new == 0
    obs = tracker.tracks()
    a = first.uv[np.argsort(first.feature_id)]
    later = obs.select(obs.t_ns == 50_000_000)
    b = later.uv[np.argsort(later.feature_id)]
    keep = np.isin(np.sort(first.feature_id), later.feature_id)
    disp = b - a[keep]
    np.testing.assert_allclose(np.median(disp, axis=0), [3.3, -1.7], atol=0.02)
    assert np.percentile(np.linalg.norm(disp - [3.3, -1.7], axis=1), 95) < 0.1
    assert set(tracker.ages.values()) == {2}


def test_lost_tracks_are_replaced_with_new_ids():
    base = texture(2)
    tracker = StereoTracker(PINHOLE, config=TrackerConfig(n_features=150))
    tracker.process(0, shifted(base, 0, 0))
    img = shifted(base, 1.0, 0.0)
    img[:, : W // 2] = texture(3)[:H, : W // 2]  # left half changes: its tracks fail
    stats = tracker.process(1, img)
    assert stats.n_lost > 40 and stats.n_new == stats.n_lost
    assert stats.n_tracks == 150
    obs = tracker.tracks()
    first_ids = set(obs.feature_id[obs.t_ns == 0])
    new_ids = set(obs.feature_id[obs.t_ns == 1]) - first_ids
    assert len(new_ids) == stats.n_new and min(new_ids) > max(first_ids)


def test_stereo_matches_on_a_synthetic_rectified_pair():
    """Right camera 0.1 m to the right of a fronto-parallel plane at 4 m: disparity 10 px."""
    cam1 = CameraModel(PINHOLE.intrinsics, "none", (), (W, H), make_T(np.eye(3), [0.1, 0, 0]))
    assert np.allclose(relative_pose(PINHOLE, cam1)[:3, 3], [-0.1, 0, 0])
    base = texture(4)
    tracker = StereoTracker(PINHOLE, cam1, TrackerConfig(n_features=120))
    stats = tracker.process(0, shifted(base, 0, 0), shifted(base, -10.0, 0))
    assert stats.n_stereo >= 100
    obs = tracker.tracks()
    left = obs.select(obs.cam_id == 0)
    right = obs.select(obs.cam_id == 1)
    lookup = dict(zip(left.feature_id.tolist(), left.uv, strict=True))
    disp = np.array([lookup[f] - uv for f, uv in zip(right.feature_id, right.uv, strict=True)])
    np.testing.assert_allclose(np.median(disp, axis=0), [10.0, 0.0], atol=0.02)


def test_fisheye_pixels_without_a_ray_are_not_tracked():
    """TUM-VI-like equidistant camera: corners are > 90 deg off-axis and have no (x/z, y/z)."""
    cam = CameraModel((190.98, 190.97, 254.93, 256.90), "equidistant",
                      (0.00348, 0.000715, -0.00205, 0.000203), (512, 512), np.eye(4))
    base = texture(6, 600, 600)
    tracker = StereoTracker(cam, config=TrackerConfig(n_features=300, min_distance=10))
    tracker.process(0, base[30:542, 30:542])
    tracker.process(1, base[29:541, 31:543])
    obs = tracker.tracks()
    assert len(obs) > 400 and np.all(np.isfinite(obs.xy))
    np.testing.assert_allclose(cam.undistort(obs.uv), obs.xy, atol=1e-12)


R_STEP = cv2.Rodrigues(np.array([0.002, -0.004, 0.003]))[0]
T_STEP = np.array([0.03, -0.01, 0.02])  # per frame, in the new camera frame


def plane_sequence(n_frames: int):
    """Camera moving over a textured plane 2 m ahead (plane homography K (R + t n^T / d) K^-1)."""
    K, n, d = PINHOLE.K, np.array([0.0, 0.0, 1.0]), 2.0
    base = texture(7)[30:30 + H, 30:30 + W]
    frames, M = [base], np.eye(4)  # M: pose of camera k relative to camera 0, P_k = R P_0 + t
    for _ in range(1, n_frames):
        M = np.vstack([np.hstack([R_STEP, T_STEP[:, None]]), [0, 0, 0, 1]]) @ M
        H_k = K @ (M[:3, :3] + np.outer(M[:3, 3], n) / d) @ np.linalg.inv(K)
        frames.append(cv2.warpPerspective(base, H_k, (W, H)))
    return frames


def test_two_point_ransac_finds_the_translation_of_a_moving_camera():
    frames = plane_sequence(5)
    tracker = StereoTracker(PINHOLE, config=TrackerConfig(n_features=150))
    tracker.process(0, frames[0])
    for k in range(1, len(frames)):
        stats = tracker.process(k, frames[k], R_cur_prev=R_STEP)
        res = tracker.last_ransac
        assert stats.ransac_method == "2pt" and res.inlier_ratio > 0.95
        angle = np.arccos(min(1.0, abs(res.t @ T_STEP) / np.linalg.norm(T_STEP)))
        assert angle < np.deg2rad(1.0)
    assert stats.n_tracks >= 120


def test_a_wrong_gyro_rotation_falls_back_to_eight_point():
    frames = plane_sequence(3)
    wrong = R_STEP @ cv2.Rodrigues(np.array([0.0, 0.0, np.deg2rad(2.0)]))[0]  # about the axis
    tracker = StereoTracker(PINHOLE, config=TrackerConfig(n_features=150))
    tracker.process(0, frames[0])
    for k in range(1, len(frames)):
        stats = tracker.process(k, frames[k], R_cur_prev=wrong)
        assert stats.ransac_method == "8pt" and stats.inlier_ratio > 0.9


def test_bad_images_raise():
    cam1 = CameraModel(PINHOLE.intrinsics, "none", (), (W, H), make_T(np.eye(3), [0.1, 0, 0]))
    tracker = StereoTracker(PINHOLE, cam1)
    img = np.zeros((H, W), np.uint8)
    with pytest.raises(VinkitError, match="differ in size"):
        tracker.process(0, img, np.zeros((H, W - 2), np.uint8))
    with pytest.raises(VinkitError, match="calibration resolution is 640x480"):
        tracker.process(0, np.zeros((H - 2, W - 2), np.uint8), np.zeros((H - 2, W - 2), np.uint8))
    with pytest.raises(VinkitError, match="uint8"):
        tracker.process(0, img.astype(float), img)
    with pytest.raises(VinkitError, match="needs img1"):
        tracker.process(0, img)
    tracker.process(5, img, img)
    with pytest.raises(VinkitError, match="timestamps must increase"):
        tracker.process(5, img, img)


# ----------------------------------------------------------------------------- real EuRoC frames
@pytest.fixture(scope="module")
def euroc_tracks(euroc_start):
    ds = load_euroc(euroc_start)
    c0, c1 = ds.cameras
    cam0, cam1 = CameraModel.from_calibration(c0.calib), CameraModel.from_calibration(c1.calib)
    tracker = StereoTracker(cam0, cam1)
    right = {int(t): j for j, t in enumerate(c1.t_ns)}
    stats = [tracker.process(int(t), c0.image(k), c1.image(right[int(t)]), np.eye(3))
             for k, t in enumerate(c0.t_ns)]
    return tracker.tracks(), stats, c0.calib, c1.calib


def test_real_stereo_matches_satisfy_the_calibrated_epipolar_constraint(euroc_tracks):
    """Checked with OpenCV only: cv2.undistortPoints and cv2.computeCorrespondEpilines."""
    obs, _, calib0, calib1 = euroc_tracks
    left = obs.select(obs.cam_id == 0)
    right = obs.select(obs.cam_id == 1)
    key = {(t, f): i for i, (t, f) in enumerate(zip(left.t_ns.tolist(), left.feature_id.tolist(),
                                                     strict=True))}
    i0 = np.array([key[(t, f)] for t, f in zip(right.t_ns.tolist(), right.feature_id.tolist(),
                                               strict=True)])
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)
    x0 = cv2.undistortPoints(left.uv[i0][:, None], calib0.K, np.array(calib0.distortion),
                             criteria=crit).reshape(-1, 2)
    x1 = cv2.undistortPoints(right.uv[:, None], calib1.K, np.array(calib1.distortion),
                             criteria=crit).reshape(-1, 2)
    T_10 = np.linalg.inv(calib1.T_BS) @ calib0.T_BS
    t = T_10[:3, 3]
    E = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]]) @ T_10[:3, :3]
    lines = cv2.computeCorrespondEpilines(x0[:, None], 1, E).reshape(-1, 3)  # unit (a, b)
    d_px = np.abs(np.sum(lines[:, :2] * x1, axis=1) + lines[:, 2]) * calib1.K[0, 0]
    assert len(d_px) > 95 * 60
    assert np.median(d_px) < 0.5 and np.percentile(d_px, 95) < 1.5
    np.testing.assert_allclose(right.xy, x1, atol=1e-6)  # our undistortion agrees with OpenCV's
    cam0, cam1 = CameraModel.from_calibration(calib0), CameraModel.from_calibration(calib1)
    ours = stereo_epipolar_errors(obs, cam0, cam1)  # what `vinkit track` reports
    np.testing.assert_allclose(ours, d_px * cam1.focal / calib1.K[0, 0], atol=1e-4)


def test_real_tracks_persist_on_the_static_segment(euroc_tracks):
    obs, stats, _, _ = euroc_tracks
    assert len(stats) == 95
    left = obs.select(obs.cam_id == 0)
    per_frame = np.array([np.sum(left.t_ns == t) for t in np.unique(left.t_ns)])
    assert per_frame.min() >= 150
    ids, lengths = np.unique(left.feature_id, return_counts=True)
    last = np.array([left.t_ns[left.feature_id == f].max() for f in ids])
    # At rest a track ends only at its age cap (or with the recording).
    cap = TrackerConfig().max_track_length
    ended_early = (lengths < cap) & (last < left.t_ns.max())
    assert np.mean(ended_early) < 0.05
    assert np.median(lengths) == cap
    assert all(s.n_tracks >= 150 for s in stats)


def test_real_track_ids_are_never_reused(euroc_tracks):
    obs, _, _, _ = euroc_tracks
    frames = np.unique(obs.t_ns)
    frame_index = np.searchsorted(frames, obs.t_ns)
    for cam in (0, 1):
        sel = obs.cam_id == cam
        pairs = np.column_stack([obs.feature_id[sel], frame_index[sel]])
        assert len(np.unique(pairs, axis=0)) == len(pairs)  # one observation per id per frame
    left = obs.cam_id == 0
    for fid in np.unique(obs.feature_id[left]):
        k = np.sort(frame_index[left & (obs.feature_id == fid)])
        assert np.all(np.diff(k) == 1), f"feature {fid} reappears after being lost"
    # A stereo observation always has its left observation at the same time.
    left_keys = set(zip(obs.t_ns[left].tolist(), obs.feature_id[left].tolist(), strict=True))
    right_keys = set(zip(obs.t_ns[~left].tolist(), obs.feature_id[~left].tolist(), strict=True))
    assert right_keys <= left_keys


def test_gyro_rotation_predicts_klt_start_under_fast_rotation():
    """Second image = first seen after a 3 deg camera rotation (homography K R K^-1).

    Without a pyramid the KLT converges only from a start within a few px, so tracks survive only
    if the rotation prediction uses ``R_cur_prev`` with the right direction.
    """
    K = PINHOLE.K
    R = cv2.Rodrigues(np.array([0.01, np.deg2rad(3.0), 0.0]))[0]  # ~21 px horizontal image motion
    base = texture(5)[30:30 + H, 30:30 + W]
    warped = cv2.warpPerspective(base, K @ R @ np.linalg.inv(K), (W, H), flags=cv2.INTER_LINEAR)
    config = TrackerConfig(n_features=100, pyramid_levels=0, redetect_ratio=0.0)
    results = {}
    for name, rot in (("gyro", R), ("wrong way", R.T), ("none", None)):
        tracker = StereoTracker(PINHOLE, config=config)
        tracker.process(0, base)
        stats = tracker.process(1, warped, R_cur_prev=rot)
        results[name] = stats
    assert results["gyro"].n_tracks >= 70 and results["gyro"].ransac_method == "rotation"
    assert results["wrong way"].n_tracks < 20 and results["none"].n_tracks < 20
