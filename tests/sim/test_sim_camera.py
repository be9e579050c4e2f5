"""Feature simulation: exact projections without noise, FOV/depth limits, tracks, noise, outliers."""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.errors import VinkitError
from vinkit.sim import (
    BoxLandmarks,
    FrustumLandmarks,
    SplineTrajectory,
    WallLandmarks,
    camera_poses,
    figure_eight,
    simulate_features,
)
from vinkit.sim.presets import EUROC_CAM0, EUROC_CAM1

CAMS = [EUROC_CAM0, EUROC_CAM1]


def radtan_project(calib, P_C):
    """Kalibr radial-tangential pinhole projection written out (independent of OpenCV)."""
    fu, fv, cu, cv = calib.intrinsics
    k1, k2, p1, p2 = calib.distortion
    x, y = P_C[:, 0] / P_C[:, 2], P_C[:, 1] / P_C[:, 2]
    r2 = x * x + y * y
    c = 1 + k1 * r2 + k2 * r2 * r2
    xd = c * x + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = c * y + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.column_stack([fu * xd + cu, fv * yd + cv])


@pytest.fixture(scope="module")
def traj():
    return figure_eight(duration=6.0, size=1.5)


def _camera_frame_points(traj, tracks, landmarks, calibs):
    t = (tracks.t_ns - traj.t_origin_ns) * 1e-9
    st = traj.state(t)
    P_C = np.empty((len(tracks), 3))
    for c, calib in enumerate(calibs):
        m = tracks.cam_id == c
        R_WC, p_WC = camera_poses(st.R_WB[m], st.p_W[m], calib)
        P_C[m] = np.einsum("nji,nj->ni", R_WC, landmarks[tracks.feature_id[m]] - p_WC)
    return P_C


def test_noise_free_projections_are_exact_and_within_limits(traj):
    times = np.arange(0, 6.0, 0.05)
    all_lm = BoxLandmarks(n=1500, margin=4.0).initial(traj, np.random.default_rng(1))
    tracks, lm = simulate_features(traj, times, CAMS, all_lm, pixel_noise=0.0, min_depth=0.5,
                                   max_depth=6.0, seed=1)
    assert len(tracks) > 1000 and set(np.unique(tracks.cam_id)) == {0, 1}
    P_C = _camera_frame_points(traj, tracks, lm, CAMS)
    assert P_C[:, 2].min() >= 0.5 and P_C[:, 2].max() <= 6.0
    for c, calib in enumerate(CAMS):
        m = tracks.cam_id == c
        np.testing.assert_allclose(tracks.uv[m], radtan_project(calib, P_C[m]), atol=1e-9)
        np.testing.assert_allclose(tracks.xy[m], P_C[m, :2] / P_C[m, 2:], atol=1e-12)
        w, h = calib.resolution
        assert np.all((tracks.uv[m] >= -0.5) & (tracks.uv[m] < [w - 0.5, h - 0.5]))
    # Every landmark the cameras could see was observed (n_features=None): nothing in view is missed.
    t_k = 20
    st = traj.state(times[t_k])
    R_WC, p_WC = camera_poses(st.R_WB, st.p_W, CAMS[0])
    Pc = (all_lm - p_WC[0]) @ R_WC[0]
    uv = radtan_project(CAMS[0], np.where(Pc[:, 2:] > 0, Pc, 1.0))
    inside = ((Pc[:, 2] >= 0.5) & (Pc[:, 2] <= 6.0) & (uv[:, 0] >= -0.5) & (uv[:, 0] < 751.5)
              & (uv[:, 1] >= -0.5) & (uv[:, 1] < 479.5))
    frame = (tracks.t_ns == tracks.timestamps_ns[t_k]) & (tracks.cam_id == 0)
    assert frame.sum() == inside.sum()


def test_feature_count_track_length_and_stereo_ids(traj):
    times = np.arange(0, 6.0, 0.1)
    tracks, lm = simulate_features(traj, times, CAMS, FrustumLandmarks((1.0, 5.0)), n_features=80,
                                   max_track_length=10, seed=3)
    cam0 = tracks.cam_id == 0
    per_frame = np.unique(tracks.t_ns[cam0], return_counts=True)[1]
    assert np.all(per_frame == 80) and len(per_frame) == len(times)
    _, length = np.unique(tracks.feature_id[cam0], return_counts=True)
    assert length.max() == 10
    assert lm.shape == (tracks.feature_id.max() + 1, 3)
    # Re-detection: a landmark still in view after its track ended gets a new feature id.
    _, uses = np.unique(lm, axis=0, return_counts=True)
    assert uses.max() > 1
    # A cam1 row always pairs with the cam0 row of the same feature at the same time.
    pairs0 = set(zip(tracks.t_ns[cam0].tolist(), tracks.feature_id[cam0].tolist(), strict=True))
    pairs1 = set(zip(tracks.t_ns[~cam0].tolist(), tracks.feature_id[~cam0].tolist(), strict=True))
    assert pairs1 <= pairs0 and len(pairs1) > 0.8 * len(pairs0)


def test_random_track_loss_gives_geometric_lengths(traj):
    times = np.arange(0, 6.0, 0.02)
    tracks, _ = simulate_features(traj, times, CAMS[:1], FrustumLandmarks((1.0, 5.0)), n_features=50,
                                  track_loss_rate=0.1, seed=4)
    fid, start, length = np.unique(tracks.feature_id, return_index=True, return_counts=True)
    # Tracks that began early enough to end before the last frame: mean length 1 / 0.1 frames.
    done = tracks.t_ns[start] < tracks.t_ns[-1] - int(3e9)
    assert np.mean(length[done]) == pytest.approx(10.0, rel=0.08)


def test_pixel_noise_statistics_and_reproducibility(traj):
    times = np.arange(0, 6.0, 0.05)
    kw = dict(landmarks=WallLandmarks(n=3000, margin=3.0), n_features=100, seed=5)
    clean, lm = simulate_features(traj, times, CAMS[:1], pixel_noise=0.0, **kw)
    noisy, lm2 = simulate_features(traj, times, CAMS[:1], pixel_noise=1.0, **kw)
    np.testing.assert_array_equal(clean.feature_id, noisy.feature_id)
    err = noisy.uv - clean.uv
    assert len(err) > 5000
    assert err.std() == pytest.approx(1.0, rel=0.03) and abs(err.mean()) < 0.03
    # Normalized coordinates are the undistorted noisy pixels: re-distorting gives the pixels.
    np.testing.assert_allclose(radtan_project(CAMS[0], np.column_stack([noisy.xy, np.ones(len(err))])),
                               noisy.uv, atol=1e-6)
    again, _ = simulate_features(traj, times, CAMS[:1], pixel_noise=1.0, **kw)
    np.testing.assert_array_equal(again.uv, noisy.uv)


def test_angular_noise_statistics(traj):
    times = np.arange(0, 6.0, 0.05)
    kw = dict(landmarks=WallLandmarks(n=3000), n_features=100, seed=6)
    clean, _ = simulate_features(traj, times, CAMS[:1], pixel_noise=0.0, **kw)
    noisy, _ = simulate_features(traj, times, CAMS[:1], angular_noise_deg=1.0, **kw)
    b0 = np.column_stack([clean.xy, np.ones(len(clean))])
    b1 = np.column_stack([noisy.xy, np.ones(len(noisy))])
    cosang = np.sum(b0 * b1, 1) / np.linalg.norm(b0, axis=1) / np.linalg.norm(b1, axis=1)
    angle = np.degrees(np.arccos(np.clip(cosang, -1, 1)))
    # Two independent N(0, 1 deg) components: the angle is Rayleigh, E[angle^2] = 2 deg^2.
    assert np.mean(angle**2) == pytest.approx(2.0, rel=0.05)


def test_outliers_at_the_requested_rate(traj):
    times = np.arange(0, 6.0, 0.05)
    tracks, lm, out = simulate_features(traj, times, CAMS[:1], WallLandmarks(n=3000), n_features=50,
                                        pixel_noise=0.0, outlier_rate=0.2, seed=8, return_outliers=True)
    assert out.mean() == pytest.approx(0.2, abs=0.02)
    P_C = _camera_frame_points(traj, tracks, lm, CAMS[:1])
    err = np.linalg.norm(tracks.uv - radtan_project(CAMS[0], P_C), axis=1)
    assert np.all(err[~out] < 1e-9) and np.median(err[out]) > 50


def test_real_path_with_camera_extrinsics(shared_dir):
    traj = SplineTrajectory.from_file(shared_dir / "data/trajectories/euroc_V1_01_easy.txt",
                                      duration=20.0, t_offset=20.0)
    tracks, _ = simulate_features(traj, np.arange(0, 20.0, 0.1), CAMS, WallLandmarks(n=3000),
                                  n_features=80, seed=0)
    per_frame = np.unique(tracks.t_ns[tracks.cam_id == 0], return_counts=True)[1]
    assert np.median(per_frame) == 80


@pytest.mark.parametrize("kwargs, name", [
    ({"outlier_rate": 1.5}, "outlier_rate"),
    ({"track_loss_rate": -0.1}, "track_loss_rate"),
    ({"min_depth": -1.0}, "min_depth"),
    ({"min_depth": 2.0, "max_depth": 1.0}, "max_depth"),
    ({"n_features": 0}, "n_features"),
    ({"pixel_noise": 1.0, "angular_noise_deg": 1.0}, "pixel_noise"),
    ({"calibs": []}, "calibs"),
    ({"cam_times": [1.0, 0.5]}, "cam_times"),
])
def test_invalid_parameters_name_the_argument(traj, kwargs, name):
    args = dict(traj=traj, cam_times=[0.0, 0.1], calibs=CAMS, landmarks=BoxLandmarks(n=10))
    args.update(kwargs)
    with pytest.raises(VinkitError, match=name):
        simulate_features(**args)


def test_equidistant_camera_projection_is_exact(traj):
    from vinkit.sensors import CameraCalibration

    # TUM-VI-like fisheye (Kalibr equidistant), looking along body z.
    fish = CameraCalibration((190.98, 190.97, 254.93, 256.90), "equidistant",
                             (0.0034, 0.0007, -0.0020, 0.0002), (512, 512), np.eye(4), 20.0)
    times = np.arange(0, 6.0, 0.1)
    tracks, lm = simulate_features(traj, times, [fish], WallLandmarks(n=3000), pixel_noise=0.0,
                                   n_features=60, seed=2)
    P_C = _camera_frame_points(traj, tracks, lm, [fish])
    r = np.hypot(P_C[:, 0], P_C[:, 1])
    theta = np.arctan2(r, P_C[:, 2])
    k1, k2, k3, k4 = fish.distortion
    theta_d = theta * (1 + k1 * theta**2 + k2 * theta**4 + k3 * theta**6 + k4 * theta**8)
    xd = theta_d / r * P_C[:, 0]
    yd = theta_d / r * P_C[:, 1]
    fu, fv, cu, cv = fish.intrinsics
    np.testing.assert_allclose(tracks.uv, np.column_stack([fu * xd + cu, fv * yd + cv]), atol=1e-9)
    np.testing.assert_allclose(tracks.xy, P_C[:, :2] / P_C[:, 2:], atol=1e-12)
    noisy, _ = simulate_features(traj, times, [fish], WallLandmarks(n=3000), pixel_noise=1.0,
                                 n_features=60, seed=2)
    assert np.std(noisy.uv - tracks.uv) == pytest.approx(1.0, rel=0.05)
