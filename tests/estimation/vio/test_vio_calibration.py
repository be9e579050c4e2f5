"""Online camera-IMU calibration in the window (issue 16): Jacobians, assembly, convergence."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from test_vio_factors import stereo_rig
from test_vio_window import run
from vio_simdata import circle_sequence

from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.factors import _track_kernel
from vinkit.estimation.vio.solver import WindowProblem
from vinkit.estimation.vio.window import Calibration, NavState
from vinkit.geometry import Exp, Log

#: Camera 0 radial-tangential, camera 1 equidistant: ``[fu, fv, cu, cv, d0..d3]``.
INTR = np.array([[458.0, 457.0, 367.0, 248.0, -0.28, 0.07, 2e-4, 1.8e-5],
                 [280.0, 281.0, 256.0, 255.0, 0.01, -0.005, 0.002, -0.001]])
MODELS = np.array([1, 2])


def _kernel(lm, Rs, ps, slot, cams, xy, R_BC, p_BC, k, td, vel, n_calib=13, intr=INTR, pix=False):
    ext_col = np.array([0, 6]) if n_calib else np.full(2, -1)
    intr_col = np.array([13, 21]) if n_calib > 13 else np.full(2, -1)
    sigma = 1.0 if n_calib > 13 or pix else 0.01
    return _track_kernel(lm, Rs, ps, slot, cams, xy, R_BC, p_BC, sigma, k, True, td, vel, ext_col,
                         12 if n_calib else -1, n_calib, intr, MODELS, intr_col, pix)


def _random_track(seed: int) -> tuple:
    """A landmark seen at the anchor time by both cameras and from three later frames: ``(ext, Rs,
    ps, lm, slot, cams, xy, vel)`` with random poses, measurements and image velocities."""
    rng = np.random.default_rng(seed)
    Rs = np.array([Exp(rng.normal(0, 0.3, 3)) for _ in range(4)])
    ps = rng.normal(0, 0.5, (4, 3))
    xy = rng.normal(0, 0.3, (6, 2))
    vel = rng.normal(0, 0.5, (6, 2))
    return (stereo_rig(), Rs, ps, np.array([0.1, -0.2, 0.25]), np.array([0, 0, 1, 1, 2, 3]), np.array([0, 1, 0, 1, 1, 0]),
            xy, vel)


@pytest.mark.parametrize(("cauchy_k", "pixels"), [(0.0, False), (1.0, False), (0.0, True), (1.0, True)])
def test_calibration_jacobians_match_finite_differences(cauchy_k, pixels):
    """Columns: camera 0 and camera 1 extrinsics (right perturbation of R_BC, then p_BC), the
    time offset and, with pixel residuals (CPI eq. 104), both cameras' intrinsics (camera 0
    radial-tangential, camera 1 equidistant), for observations at the anchor time (both cameras)
    and at three later frames."""
    ext, Rs, ps, lm, slot, cams, xy, vel = _random_track(5)
    if pixels:
        xy = xy * 450.0 + 300.0
    td = 0.004
    nc = 29 if pixels else 13
    r, H, Jc = _kernel(lm, Rs, ps, slot, cams, xy, ext.R_BC, ext.p_BC, cauchy_k, td, vel, nc)
    if not pixels:
        r0, H0, _ = _kernel(lm, Rs, ps, slot, cams, xy, ext.R_BC, ext.p_BC, cauchy_k, td, vel, n_calib=0)
        np.testing.assert_array_equal(r, r0)  # the calibration Jacobian changes nothing else
        np.testing.assert_array_equal(H, H0)
    eps = 1e-6
    num = np.zeros_like(Jc)
    for col in range(nc):
        out = []
        for sign in (1.0, -1.0):
            R_BC, p_BC, t, intr = ext.R_BC.copy(), ext.p_BC.copy(), td, INTR.copy()
            if col >= 13:
                j, q = divmod(col - 13, 8)
                intr[j, q] += sign * eps * (100.0 if q < 4 else 1.0)
            elif col == 12:
                t += sign * eps
            else:
                j, i = divmod(col, 6)
                d = np.zeros(3)
                d[i % 3] = sign * eps
                if i < 3:
                    R_BC[j] = R_BC[j] @ Exp(d)
                else:
                    p_BC[j] = p_BC[j] + d
            out.append(_kernel(lm, Rs, ps, slot, cams, xy, R_BC, p_BC, cauchy_k, t, vel, nc, intr)[0])
        num[:, col] = (out[0] - out[1]) / (2 * eps * (100.0 if col >= 13 and (col - 13) % 8 < 4 else 1.0))
    assert np.abs(num).max() > 1.0
    np.testing.assert_allclose(Jc, num, atol=1e-6 * np.abs(num).max())
    if pixels:  # and the pose and landmark columns, now through the lens model
        num_l = np.zeros((len(r), 3))
        for i in range(3):
            d = np.zeros(3)
            d[i] = eps
            num_l[:, i] = (_kernel(lm + d, Rs, ps, slot, cams, xy, ext.R_BC, ext.p_BC, cauchy_k, td, vel, nc)[0]
                           - _kernel(lm - d, Rs, ps, slot, cams, xy, ext.R_BC, ext.p_BC, cauchy_k, td, vel, nc)[0]) / (2 * eps)
        np.testing.assert_allclose(H[:, :3], num_l, atol=1e-6 * np.abs(num_l).max())
    # Camera 0 at the anchor time sees the anchor's own bearing: no calibration dependence.
    np.testing.assert_allclose(Jc[:2, :12], 0.0, atol=1e-9)


@pytest.mark.parametrize("cauchy_k", [0.0, 1.0])
def test_pixel_noise_jacobians_match_finite_differences(cauchy_k):
    """White pixel noise in the raw image (``pix_noise``): the landmark, later-pose and
    calibration columns (extrinsics, time offset) of the residuals whitened by the lens Jacobian at
    each measurement, against central differences (camera 0 radial-tangential, camera 1
    equidistant)."""
    ext, Rs, ps, lm, slot, cams, xy, vel = _random_track(6)
    td = 0.004
    args = (slot, cams, xy, ext.R_BC, ext.p_BC, cauchy_k, td, vel)
    r, H, Jc = _kernel(lm, Rs, ps, *args, pix=True)
    eps = 1e-6
    num = np.zeros((len(r), 9))
    for i in range(9):  # landmark, then frame 2's rotation (right perturbation) and position
        out = []
        for sign in (1.0, -1.0):
            d = np.zeros(9)
            d[i] = sign * eps
            R2, p2 = Rs.copy(), ps.copy()
            R2[2] = Rs[2] @ Exp(d[3:6])
            p2[2] = ps[2] + d[6:]
            out.append(_kernel(lm + d[:3], R2, p2, *args, pix=True)[0])
        num[:, i] = (out[0] - out[1]) / (2 * eps)
    rows = np.flatnonzero(np.repeat(slot == 2, 2))
    np.testing.assert_allclose(H[:, :3], num[:, :3], atol=1e-6 * np.abs(num).max())
    np.testing.assert_allclose(H[rows, 9:15], num[rows, 3:], atol=1e-6 * np.abs(num).max())
    num_c = np.zeros_like(Jc)
    for col in range(13):
        out = []
        for sign in (1.0, -1.0):
            R_BC, p_BC, t = ext.R_BC.copy(), ext.p_BC.copy(), td + (sign * eps if col == 12 else 0.0)
            if col < 12:
                j, i = divmod(col, 6)
                d = np.zeros(3)
                d[i % 3] = sign * eps
                R_BC[j], p_BC[j] = (R_BC[j] @ Exp(d), p_BC[j]) if i < 3 else (R_BC[j], p_BC[j] + d)
            out.append(_kernel(lm, Rs, ps, slot, cams, xy, R_BC, p_BC, cauchy_k, t, vel, pix=True)[0])
        num_c[:, col] = (out[0] - out[1]) / (2 * eps)
    np.testing.assert_allclose(Jc, num_c, atol=1e-6 * np.abs(num_c).max())


def test_pixel_noise_whitening_is_the_first_order_pixel_error():
    """Observations near the edge of the EuRoC-like radial-tangential lens: the residual whitened
    by the lens Jacobian at the (undistorted) measurement is the raw-image pixel error over
    ``sigma`` to first order, while the isotropic ``f / sigma`` whitening is off by the lens's local
    scale (about 2x radially there), i.e. it claimed up to 4x the information."""
    from vinkit.estimation.vio.factors import _distort_project
    from vinkit.sensors import CameraCalibration
    from vinkit.sim.camera import undistort

    calib = CameraCalibration(tuple(INTR[0, :4]), "radial-tangential", tuple(INTR[0, 4:]), (752, 480), np.eye(4), 20.0)
    rng = np.random.default_rng(2)
    # Landmark in camera 0 at the anchor (identity rig and pose): the prediction is its bearing.
    m = np.array([[0.7, 0.45], [-0.75, -0.4], [0.05, 0.02]])
    Jt = np.zeros((2, 8))
    uv = np.array([_distort_project(x, y, INTR[0], 1, Jt)[:2] for x, y in m])
    # Pixel errors of 1e-3 px (first order exact to ~1e-6), along the image radius: where the
    # lens compresses the image most.
    radial = uv - INTR[0, 2:4]
    delta = 1e-3 * radial / np.linalg.norm(radial, axis=1, keepdims=True) * rng.choice([-1.0, 1.0], (len(uv), 1))
    z = undistort(calib, uv + delta)
    sigma_px = 0.8
    for n in range(len(m)):
        lm = np.array([m[n, 0], m[n, 1], 0.2])
        args = (np.eye(3)[None], np.zeros((1, 3)), np.array([0]), np.array([0]), z[n:n + 1], np.eye(3)[None],
                np.zeros((1, 3)), sigma_px, 0.0, False, 0.0, np.zeros((1, 2)), np.full(1, -1), -1, 0, INTR[:1],
                MODELS[:1], np.full(1, -1))
        r_pix = _track_kernel(lm, *args, True)[0]
        np.testing.assert_allclose(r_pix, -delta[n] / sigma_px, atol=2e-3 * np.abs(delta[n]).max() / sigma_px)
        r_iso = _track_kernel(lm, *args[:7], sigma_px / INTR[0, 0], *args[8:], False)[0]
        if n < 2:  # at the edge the isotropic model misreads the error by the lens scale
            assert np.linalg.norm(r_iso) > 1.5 * np.linalg.norm(r_pix)
        else:  # near the centre the two agree
            np.testing.assert_allclose(r_iso, r_pix, rtol=0.02)


def _calibrated_window(groups: str):
    from vinkit.estimation.vio.estimator import SlidingWindowVio
    from vinkit.sensors import EUROC_IMU_NOISE, CameraCalibration

    seq = circle_sequence(duration=2.0, n_landmarks=250, stereo=True, pixel_sigma=1.0, seed=3)
    cfg = VioConfig(inertial_window=3, pose_window=3, calibrate=groups)
    s0 = NavState(seq.R[0], seq.p[0], seq.v[0], np.zeros(3), np.zeros(3))
    cams = [CameraCalibration((450.0, 450.0, 376.0, 240.0), "radial-tangential", (-0.1, 0.02, 1e-4, -2e-4),
                              (752, 480), np.eye(4), 10.0)] * 2
    vio = SlidingWindowVio(seq.ext, seq.imu_t, seq.gyro, seq.accel, EUROC_IMU_NOISE, 450.0, cfg, cams)
    vio.initialize(seq.frame_t[0], 0, *seq.obs[0], s0)
    for i in range(1, len(seq.frame_t)):
        vio.add_frame(seq.frame_t[i], i, *seq.obs[i])
    return vio


@pytest.mark.parametrize(("groups", "dim"), [("extrinsics,time-offset", 13),
                                             ("extrinsics,time-offset,intrinsics", 29)])
def test_window_system_with_calibration_equals_dense_elimination(groups, dim):
    """The native assembly (calibration rows, landmark Schur complement) against the same system
    built densely in numpy from the kernel's per-track Jacobians; with the intrinsics the
    residuals are raw pixels (the file's lens model applied to the normalized tracks)."""
    vio = _calibrated_window(groups)
    st = vio.store
    assert st.calib.dim == dim and st.prior is not None
    assert {b for b in st.prior.blocks if b[0] < 0} == set(st.calib.blocks())  # kept in the prior
    rng = np.random.default_rng(1)
    st.calib = st.calib.retract(rng.normal(0, 1e-3, dim))
    prob = WindowProblem(st, vio.ext, vio.sigma, vio.cfg.robust_k)
    x = prob.states()
    S, s, _, _ = prob.system(x)
    H, g, _ = prob.linearize_others(x)
    pk, cal = prob.pack, st.calib
    n, c0 = prob.n, prob.calib_off
    for t in range(len(pk.rows)):
        f0, f1 = pk.fr_start[t], pk.fr_start[t + 1]
        o0, o1 = pk.obs_start[t], pk.obs_start[t + 1]
        lm = st.lm_x[pk.rows[t]]
        # Without intrinsics states the pixel noise is white in the raw image (the file's lens).
        z, sigma, intr, models, pix = ((pk.px, vio.sigma * cal.px_scale, cal.intr, cal.models, False) if cal.intrinsics
                                       else (pk.xy, vio.sigma * st.pixel_noise.focal, st.pixel_noise.intr,
                                             st.pixel_noise.models, True))
        r, Jt, Jc = _track_kernel(lm, st.R[pk.fr[f0:f1]], st.p[pk.fr[f0:f1]], pk.slot[o0:o1], pk.cams[o0:o1],
                                  z[o0:o1], cal.R_BC, cal.p_BC, sigma, vio.cfg.robust_k, True, cal.td,
                                  pk.vel[o0:o1], cal.ext_col, cal.td_col, cal.dim, intr, models, cal.intr_col, pix)
        J = np.zeros((len(r), n + 3))
        J[:, n:] = Jt[:, :3]
        for row in range(len(r)):
            sl = pk.slot[o0 + row // 2]
            if sl > 0:
                a, b = prob.frame_off[pk.fr[f0]], prob.frame_off[pk.fr[f0 + sl]]
                J[row, a:a + 6] += Jt[row, 3:9]
                J[row, b:b + 6] += Jt[row, 9:15]
        J[:, c0:prob.slam_off] = Jc  # the SLAM landmarks' rows follow the calibration's
        iv = st.lm_iv[pk.rows[t]]
        Ht = J.T @ J
        Ht[n:, n:] += np.diag(iv)
        gt = -J.T @ r
        gt[n:] -= iv * (lm - st.lm_mean[pk.rows[t]])
        K = Ht[:n, n:] @ np.linalg.inv(Ht[n:, n:])
        H += Ht[:n, :n] - K @ Ht[n:, :n]
        g += gt[:n] - K @ gt[n:]
    scale = np.abs(H).max()
    # The calibration rows are informed (the SLAM landmarks' J^T J on the poses is not
    # Schur-reduced, so the frames' block can be 1e3 larger than theirs).
    calib = np.abs(H[c0:prob.slam_off, c0:prob.slam_off]).max()
    assert calib > 1e-6 * np.abs(H[:c0, :c0]).max() and calib > 0
    np.testing.assert_allclose(S, H, atol=1e-9 * scale)
    np.testing.assert_allclose(s, g, atol=1e-9 * np.abs(g).max())


def test_calibration_blocks_stay_in_the_prior_and_retract():
    cal = Calibration(stereo_rig().R_BC, stereo_rig().p_BC, 0.0, True, True)
    d = np.arange(13) * 1e-3
    new = cal.retract(d)
    np.testing.assert_allclose(Log(cal.R_BC[1].T @ new.R_BC[1]), d[6:9], atol=1e-12)
    np.testing.assert_allclose(new.p_BC[0] - cal.p_BC[0], d[3:6])
    assert new.td == pytest.approx(0.012)
    assert cal.blocks() == [(-1, "x0"), (-1, "x1"), (-1, "t")]


@pytest.fixture(scope="module")
def wrong_calibration(shared_dir: Path):
    from vinkit.sim import SimConfig, simulate_dataset

    traj = shared_dir / "data" / "trajectories" / "euroc_V1_01_easy.txt"
    if not traj.is_file():
        pytest.skip(f"{traj} is absent")
    cfg = SimConfig(trajectory=str(traj), duration=25.0, t_offset=20.0, n_features=80, seed=2, cam_rate=10.0,
                    calib_error="rot=2deg,trans=3cm,focal=1%,td=8ms")
    return simulate_dataset(cfg)


def _run(data, calibrate: str, exact: bool = False, **cfg):
    from vinkit.datasets import groundtruth_to_tum
    from vinkit.estimation.vio.pipeline import VioInput, run_vio
    from vinkit.eval import associate, ate
    from vinkit.sensors import EUROC_IMU_NOISE
    from vinkit.sim.dataset import true_tracks

    # The exact calibration: the true one, and the tracks as it gives them.
    feats = true_tracks(data) if exact else data.tracks
    inp = VioInput(data.imu, EUROC_IMU_NOISE, feats, data.true_calibs if exact else data.calibs,
                   data.trajectory.t_origin_ns, "sim")
    res = run_vio(inp, VioConfig(calibrate=calibrate, **cfg), init="auto")
    est, ref = associate(res.trajectory(), groundtruth_to_tum(data.ground_truth))
    return res, ate(est, ref, "posyaw").rmse_m


def test_stereo_calibration_converges_from_a_wrong_file(wrong_calibration):
    """2 deg, 3 cm, 1 % focal, 8 ms off: the window's estimate approaches the truth (the offset
    within 3 sigma of its covariance), and the trajectory is far better than with the file taken
    as exact."""
    data = wrong_calibration
    res, a_cal = _run(data, "extrinsics,time-offset,intrinsics")
    cal = res.calibration
    true_T = [c.T_BS for c in data.true_calibs]
    for j in range(2):
        rot_err = np.degrees(np.linalg.norm(Log(true_T[j][:3, :3].T @ cal["T_BS"][j][:3, :3])))
        trans_err = np.linalg.norm(cal["T_BS"][j][:3, 3] - true_T[j][:3, 3])
        focal_err = np.abs(np.array(cal["intrinsics"][j][:2]) / data.true_calibs[j].intrinsics[:2] - 1)
        assert rot_err < 0.3 and trans_err < 0.015 and focal_err.max() < 0.005, (j, rot_err, trans_err, focal_err)
    td_err = cal["td_s"] - data.calib_error.td_ns * 1e-9
    assert abs(td_err) < 1e-3
    assert abs(td_err) < 3 * cal["sigma"]["td_s"]
    # Compared with the same robust loss (calibrating runs use ``calib_cauchy_k``).
    k = VioConfig().calib_cauchy_k
    _, a_wrong = _run(data, "", cauchy_k=k)
    _, a_exact = _run(data, "", exact=True, cauchy_k=k)
    # The lever arm keeps a few mm of error (module docstring of scripts/vio_calibration.py: the
    # window's prior holds what it learnt from the first, wrong seconds), which costs some ATE.
    assert a_cal < 2.0 * a_exact + 0.002 and a_cal < 0.5 * a_wrong, (a_cal, a_exact, a_wrong)


def test_unobservable_extrinsic_translation_stays_at_its_prior():
    """Monocular rig on a planar circle at constant speed and yaw rate: the camera's offset
    ``p_BC`` is unobservable in every direction (along the one rotation axis a shift moves every
    landmark with it; across it the lever arm's centripetal term ``w x (w x p_BC)`` is constant in
    the body frame, the same as an accelerometer bias), so the window keeps it at the file's value
    with the prior's sigma instead of drifting, while the rotation about the two axes across the
    motion is learnt. (``vinkit observability vi-extrinsics``: observable under general motion.)"""
    seq = circle_sequence(duration=4.0, n_landmarks=300, stereo=False)
    cfg = VioConfig(inertial_window=4, pose_window=4, calibrate="extrinsics")
    s0 = NavState(seq.R[0], seq.p[0], seq.v[0], np.zeros(3), np.zeros(3))
    vio, out = run(seq, cfg, s0)
    sd = np.sqrt(np.diag(vio.calibration_covariance()))
    assert np.all(sd[3:] > 0.85 * cfg.calib_sigma_trans)
    assert sd[0] < 0.2 * cfg.calib_sigma_rot and sd[2] < 0.2 * cfg.calib_sigma_rot
    np.testing.assert_allclose(vio.ext.p_BC, seq.ext.p_BC, atol=1e-9)
    ep = max(np.linalg.norm(e.state.p - seq.p[i + 1]) for i, e in enumerate(out))
    assert ep < 1e-6  # noise-free: the trajectory does not drift either


def test_run_calibrate_writes_the_estimate_as_a_kalibr_camchain(shared_dir: Path, tmp_path: Path, capsys):
    from vinkit.cli.main import main
    from vinkit.datasets.kalibr import read_camchain

    traj = shared_dir / "data" / "trajectories" / "euroc_V1_01_easy.txt"
    data = tmp_path / "sim"
    assert main(["simulate", "--trajectory", str(traj), "--t-offset", "20", "--duration", "4", "--features", "40",
                 "--cam-rate", "10", "--calib-error", "rot=1deg,td=5ms", "--seed", "1", "--out", str(data)]) == 0
    capsys.readouterr()
    out = tmp_path / "traj.txt"
    assert main(["run", str(data), "--out", str(out), "--calibrate", "extrinsics,time-offset,intrinsics", "--json",
                 "--quiet", "--calib-passes", "2", "--calib-plot", str(tmp_path / "calib.png")]) == 0
    summary = json.loads(capsys.readouterr().out)
    cal = summary["calibration"]
    assert cal["groups"] == ["extrinsics", "time-offset", "intrinsics"] and len(cal["T_BS"]) == 2
    assert cal["passes"] == 2
    assert (tmp_path / "calib.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(cal["sigma"]["rot_deg"]) == 2 and cal["sigma"]["td_s"] > 0
    calibs, shifts = read_camchain(cal["camchain"])
    assert Path(cal["camchain"]) == tmp_path / "traj.camchain.yaml"
    np.testing.assert_allclose(calibs[1].T_BS, cal["T_BS"][1], atol=1e-12)
    np.testing.assert_allclose(calibs[0].intrinsics, cal["intrinsics"][0][:4], rtol=1e-12)
    np.testing.assert_allclose(calibs[0].distortion, cal["intrinsics"][0][4:], rtol=1e-12)
    assert len(cal["sigma"]["intrinsics"][1]) == 8
    assert shifts[0] == pytest.approx(cal["td_s"])
    assert abs(cal["td_s"] - 5e-3) < 2e-3  # 4 s are enough to see most of it


@pytest.mark.parametrize(("argv", "message"), [
    (["--calib-out", "x.yaml"], "--calib-out needs --calibrate"),
    (["--calib-plot", "x.png"], "--calib-plot needs --calibrate"),
    (["--calibrate", "intrinsics,focal"], "unknown group 'focal'"),
    (["--calibrate", "extrinsic"], "unknown group 'extrinsic'"),
])
def test_run_calibrate_bad_arguments_exit_2(tmp_path: Path, capsys, argv, message):
    from vinkit.cli.main import main

    assert main(["run", str(tmp_path), "--out", str(tmp_path / "t.txt"), *argv]) == 2
    assert message in capsys.readouterr().err


def test_recalibrated_input_with_the_true_calibration_gives_the_true_tracks(wrong_calibration):
    """Re-making the written tracks with the true calibration (what a second pass does with its
    estimate) gives what the true calibration itself gives: the simulator's own undistortion of
    the noisy pixels with the true lens, and the true capture times."""
    from vinkit.estimation.vio.pipeline import VioInput, recalibrated_input
    from vinkit.sensors import EUROC_IMU_NOISE
    from vinkit.sim.dataset import true_tracks

    data = wrong_calibration
    inp = VioInput(data.imu, EUROC_IMU_NOISE, data.tracks, data.calibs, data.trajectory.t_origin_ns, "sim")
    truth = {"T_BS": [c.T_BS for c in data.true_calibs],
             "intrinsics": [list(c.intrinsics) + list(c.distortion) for c in data.true_calibs]}
    out = recalibrated_input(inp, truth, data.calib_error.td_ns * 1e-9)
    ref = true_tracks(data)
    np.testing.assert_array_equal(out.features.t_ns, ref.t_ns)
    assert np.abs(data.tracks.xy - ref.xy).max() > 1e-3  # the focal error moves them
    np.testing.assert_allclose(out.features.xy, ref.xy, atol=1e-9)
    np.testing.assert_allclose(out.calibs[1].intrinsics, data.true_calibs[1].intrinsics)


@pytest.mark.parametrize("option", ["--calib-out", "--calib-plot"])
def test_run_calibration_outputs_under_a_file_exit_2(tmp_path: Path, capsys, option):
    from vinkit.cli.main import main

    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["run", str(tmp_path), "--out", str(tmp_path / "t.txt"), "--calibrate", "extrinsics", option,
                 str(blocker / "x")]) == 2
    assert f"{option} {blocker / 'x'}: {blocker} is a file, not a folder" in capsys.readouterr().err
