"""Alignment and metrics against known transforms, and evo where it computes the same thing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vinkit.datasets import PoseTrajectory, read_pose_covariance, write_pose_covariance, write_tum
from vinkit.errors import VinkitError
from vinkit.eval import align, associate, ate, nearest_index, pose_nees, rpe_segments
from vinkit.geometry import Exp

rng = np.random.default_rng(3)


def _traj(n: int = 300) -> PoseTrajectory:
    t = 1.4e9 + np.arange(n) * 0.05
    s = np.linspace(0, 4 * np.pi, n)
    p = np.c_[3 * np.cos(s), 2 * np.sin(s), 0.5 * np.sin(3 * s)]
    R = np.stack([Exp([0.1 * np.sin(x), 0.2 * np.cos(x), x]) for x in s])
    return PoseTrajectory(t, p, R)


def _transformed(gt: PoseTrajectory, R: np.ndarray, t: np.ndarray, scale: float = 1.0) -> PoseTrajectory:
    # est = T^-1 * gt, so that aligning est recovers (R, t, scale).
    p = (gt.p - t) @ R / scale
    return PoseTrajectory(gt.t.copy(), p, np.einsum("ji,njk->nik", R, gt.R))


@pytest.mark.parametrize("method", ["se3", "sim3", "posyaw"])
def test_alignment_recovers_known_transform(method):
    gt = _traj()
    R = Exp([0, 0, 1.1]) if method == "posyaw" else Exp([0.3, -0.2, 1.1])
    t, scale = np.array([1.0, -2.0, 0.5]), (1.3 if method == "sim3" else 1.0)
    est = _transformed(gt, R, t, scale)
    R_hat, t_hat, s_hat = align(est.p, gt.p, method)
    assert np.allclose(R_hat, R, atol=1e-10) and np.allclose(t_hat, t, atol=1e-9)
    assert np.isclose(s_hat, scale)
    res = ate(est, gt, method)
    assert res.rmse_m < 1e-9 and res.rot_rmse_deg < 1e-6


def test_posyaw_cannot_absorb_roll():
    gt = _traj()
    est = _transformed(gt, Exp([0.05, 0.0, 0.4]), np.zeros(3))
    assert ate(est, gt, "posyaw").rmse_m > 1e-3 and ate(est, gt, "se3").rmse_m < 1e-9


def test_posyaw_is_least_squares():
    gt = _traj()
    est = PoseTrajectory(gt.t, _transformed(gt, Exp([0, 0, 0.7]), np.ones(3)).p + 0.05 * rng.normal(size=gt.p.shape), gt.R)
    R, t, _ = align(est.p, gt.p, "posyaw")
    base = np.sum((est.p @ R.T + t - gt.p) ** 2)
    for d in ([1e-3, 0, 0, 0], [0, 1e-3, 0, 0], [0, 0, 1e-3, 0], [0, 0, 0, 1e-3]):
        Rp = Exp([0, 0, d[3]]) @ R
        assert np.sum((est.p @ Rp.T + t + d[:3] - gt.p) ** 2) > base


def test_ate_matches_evo_ape():
    from evo.core import metrics

    gt = _traj()
    est = PoseTrajectory(gt.t, gt.p + 0.02 * rng.normal(size=gt.p.shape), gt.R)
    res = ate(est, gt, "se3")
    from vinkit.eval.metrics import _to_evo

    ref_e, est_e = _to_evo(gt), _to_evo(est)
    est_e.align(ref_e)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref_e, est_e))
    assert np.isclose(res.rmse_m, ape.get_statistic(metrics.StatisticsType.rmse), rtol=1e-9)


def test_rpe_zero_for_rigidly_moved_trajectory():
    gt = _traj(200)
    est = _transformed(gt, Exp([0.2, 0.1, 2.0]), np.array([5.0, 1.0, 0.0]))
    rpe = rpe_segments(est, gt, lengths=(7.0, 14.0, 1000.0))
    assert rpe["7"]["n"] > 0 and rpe["7"]["trans_mean_m"] < 1e-9 and rpe["7"]["rot_mean_deg"] < 1e-6
    assert rpe["1000"]["n"] == 0


def test_association_errors():
    gt = _traj(10)
    late = PoseTrajectory(gt.t + 100.0, gt.p, gt.R)
    with pytest.raises(VinkitError, match="fewer than 2 poses matched"):
        associate(late, gt)


def test_eval_cli(tmp_path: Path):
    gt = _traj(100)
    write_tum(tmp_path / "gt.txt", gt)
    write_tum(tmp_path / "est.txt", _transformed(gt, Exp([0, 0, 0.5]), np.ones(3)))
    cmd = [sys.executable, "-m", "vinkit.cli.main", "eval", str(tmp_path / "est.txt"), str(tmp_path / "gt.txt"),
           "--json", "--plot", str(tmp_path / "e.png")]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    import json

    data = json.loads(out.stdout)
    assert data["ate"]["rmse_m"] < 1e-6 and data["ate"]["n"] == 100
    assert (tmp_path / "e.png").stat().st_size > 1000
    bad = subprocess.run(cmd[:4] + [str(tmp_path / "nope.txt"), str(tmp_path / "gt.txt")], capture_output=True, text=True)
    assert bad.returncode == 2 and "nope.txt: file not found" in bad.stderr and "Traceback" not in bad.stderr


def test_alignments_the_path_cannot_determine_are_refused():
    """A rig at rest (2 cm of drift around a point) or a straight line: the alignment would be set
    by noise, so it is refused with the reason; ``none`` still evaluates (scale not determined)."""
    n = 200
    t = 1.4e9 + np.arange(n) * 0.05
    R = np.stack([np.eye(3)] * n)
    still = PoseTrajectory(t, rng.normal(scale=0.01, size=(n, 3)), R)
    drift = PoseTrajectory(t, still.p + rng.normal(scale=0.01, size=(n, 3)), R)
    for method in ("posyaw", "se3", "sim3"):
        with pytest.raises(VinkitError, match="static or too short"):
            ate(drift, still, method)
    res = ate(drift, still, "none")
    assert res.rmse_m < 0.05 and np.isnan(res.scale) and res.rot_rmse_deg == pytest.approx(0.0)
    line = PoseTrajectory(t, np.c_[np.linspace(0, 5, n), np.zeros(n), np.zeros(n)], R)
    with pytest.raises(VinkitError, match="straight line"):
        ate(line, line, "se3")
    assert ate(line, line, "posyaw").rmse_m < 1e-12


def test_zero_quaternion_in_a_tum_file_names_the_line(tmp_path: Path):
    from vinkit.datasets import read_tum

    path = tmp_path / "t.txt"
    path.write_text("# t x y z qx qy qz qw\n1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 0\n")
    with pytest.raises(VinkitError, match=r"t.txt:3: quaternion .* zero or non-finite norm"):
        read_tum(path)


def test_plotted_estimate_is_the_evaluated_one_for_a_scaled_estimate():
    """A 10 % scale error with posyaw: the aligned curve's distance to the reference is the error
    reported (the plot once applied the Sim3 scale on top and drew it elsewhere)."""
    gt = _traj()
    est = _transformed(gt, Exp([0, 0, 0.7]), np.array([1.0, 2.0, 0.0]), scale=1.1)
    res = ate(est, gt, "posyaw")
    assert res.scale == pytest.approx(1.1, rel=1e-9)
    np.testing.assert_allclose(np.linalg.norm(res.p_aligned - gt.p, axis=1), res.errors_m, atol=1e-12)
    sim = ate(est, gt, "sim3")
    assert sim.rmse_m < 1e-9 < res.rmse_m


@pytest.mark.parametrize("method", ["se3", "sim3"])
def test_ate_and_rpe_match_evo_with_scale_and_noise(method):
    from evo.core import metrics
    from evo.core.units import Unit

    from vinkit.eval.metrics import _to_evo

    gt = _traj()
    noisy = PoseTrajectory(gt.t, gt.p + 0.03 * rng.normal(size=gt.p.shape),
                           np.stack([R @ Exp(0.01 * rng.normal(size=3)) for R in gt.R]))
    est = _transformed(noisy, Exp([0.2, -0.1, 0.9]), np.array([0.5, -1.0, 2.0]), 1.2 if method == "sim3" else 1.0)
    res = ate(est, gt, method)
    ref_e, est_e = _to_evo(gt), _to_evo(est)
    est_e.align(ref_e, correct_scale=method == "sim3")
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref_e, est_e))
    assert res.rmse_m == pytest.approx(ape.get_statistic(metrics.StatisticsType.rmse), rel=1e-6)
    ours = rpe_segments(noisy, gt, lengths=(5.0,))["5"]
    rpe = metrics.RPE(metrics.PoseRelation.translation_part, delta=5.0, delta_unit=Unit.meters, all_pairs=True)
    rpe.process_data((_to_evo(gt), _to_evo(noisy)))
    assert ours["trans_mean_m"] == pytest.approx(rpe.get_statistic(metrics.StatisticsType.mean), rel=1e-6)


def test_eval_options_align_first_offset_deltas_and_several_estimates(tmp_path: Path, capsys):
    import json

    from vinkit.cli.main import main

    gt = _traj(200)
    write_tum(tmp_path / "gt.txt", gt)
    drift = PoseTrajectory(gt.t, gt.p + np.linspace(0, 1, len(gt))[:, None] * [0.3, 0.0, 0.0], gt.R)
    write_tum(tmp_path / "drift.txt", drift)
    late = PoseTrajectory(gt.t - 0.5, gt.p, gt.R)  # clock 0.5 s early
    write_tum(tmp_path / "late.txt", late)
    base = [str(tmp_path / "gt.txt"), "--json", "--align", "se3"]
    assert main(["eval", str(tmp_path / "drift.txt"), *base]) == 0
    full = json.loads(capsys.readouterr().out)
    assert main(["eval", str(tmp_path / "drift.txt"), *base, "--align-first", "20"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["ate"]["max_m"] > 0.25 > full["ate"]["max_m"]  # the end's drift shows
    assert main(["eval", str(tmp_path / "late.txt"), *base, "--t-offset", "0.5", "--rpe-deltas", "1,2"]) == 0
    shifted = json.loads(capsys.readouterr().out)
    assert shifted["ate"]["rmse_m"] < 1e-9 and set(shifted["rpe"]) == {"1", "2"}
    png = tmp_path / "both.png"
    assert main(["eval", str(tmp_path / "drift.txt"), str(tmp_path / "late.txt"), *base, "--t-offset", "0.0",
                 "--plot", str(png), "--plot-view", "3d"]) == 0
    both = json.loads(capsys.readouterr().out)
    assert [r["estimate"] for r in both["runs"]] == [str(tmp_path / "drift.txt"), str(tmp_path / "late.txt")]
    assert png.stat().st_size > 1000
    assert main(["eval", str(tmp_path / "drift.txt"), *base, "--rpe-deltas", "0,-1"]) == 2
    assert "--rpe-deltas expects" in capsys.readouterr().err
    assert main(["eval", str(tmp_path / "drift.txt"), str(tmp_path / "gt.txt"), "--rpe-deltas", "500"]) == 0
    assert "shorter than the segment" in capsys.readouterr().out


def test_nearest_index_takes_the_nearest_sample_not_the_next_one():
    ref = np.arange(0.0, 1.0, 0.005)
    # Frame times that equal a sample up to rounding (the first sample after them is 5 ms late),
    # and ones between samples.
    t = np.array([0.1 + 1e-12, 0.2 - 1e-12, 0.3021, 0.3029, 0.0, 0.995])
    assert nearest_index(ref, t).tolist() == [20, 40, 60, 61, 0, 199]
    with pytest.raises(VinkitError, match="1.200000 s is 0.2050 s from the nearest"):
        nearest_index(ref, np.array([0.5, 1.2]))


def test_pose_nees_matches_chi_square_and_splits_world_tilt_from_yaw():
    rng = np.random.default_rng(3)
    n = 4000
    R_ref = np.array([Exp(rng.normal(size=3)) for _ in range(n)])
    p_ref = rng.normal(size=(n, 3))
    # Errors drawn in world axes, yaw 100x the tilt in std; the estimator's covariance is in
    # body axes (right perturbation), R^T S_w R.
    S_w = np.diag([1e-6, 4e-6, 1e-2, 1e-4, 4e-4, 9e-4])
    e_w = rng.multivariate_normal(np.zeros(6), S_w, size=n)
    cov = np.zeros((n, 6, 6))
    R_est, p_est = np.zeros_like(R_ref), p_ref + e_w[:, 3:]
    for i in range(n):
        T = np.zeros((6, 6))
        T[:3, :3], T[3:, 3:] = R_ref[i].T, np.eye(3)
        cov[i] = T @ S_w @ T.T
        R_est[i] = R_ref[i] @ Exp(R_ref[i].T @ e_w[i, :3])
    t = np.arange(n) * 0.1
    res = pose_nees(t + 1e-12, R_est, p_est, cov, t, R_ref, p_ref)
    # Means of chi-square(6, 2, 1, 3) over 4000 draws: std of the mean 0.055, 0.032, 0.022, 0.039.
    assert abs(res.nees.mean() - 6) < 0.25
    assert abs(res.tilt.mean() - 2) < 0.15
    assert abs(res.yaw.mean() - 1) < 0.1
    assert abs(res.pos.mean() - 3) < 0.2
    assert 0.93 < res.in_band() < 0.97
    assert np.array_equal(res.ref_index, np.arange(n))
    # The same errors judged with the world-axes covariance taken as the body one: the large yaw
    # error then falls on directions the covariance calls tight.
    wrong = pose_nees(t, R_est, p_est, np.broadcast_to(S_w, (n, 6, 6)), t, R_ref, p_ref)
    assert wrong.nees.mean() > 50
    with pytest.raises(VinkitError, match=r"cov must have shape \(4000, 6, 6\)"):
        pose_nees(t, R_est, p_est, cov[:10], t, R_ref, p_ref)


def test_eval_nees_of_an_estimate_in_another_world_frame(tmp_path: Path, capsys):
    """Poses drawn about the truth with known covariances, then moved by a yaw and a translation (a
    VIO's own world frame): after the position+yaw alignment their NEES is chi-square(6)'s 6,
    because the position covariance is rotated with the alignment."""
    import json

    from vinkit.cli.main import main

    n = 2000
    gen = np.random.default_rng(5)
    gt = _traj(n)
    A = gen.normal(size=(n, 6, 6)) * [1e-2, 1e-2, 1e-2, 3e-2, 3e-2, 3e-2]
    cov = A @ A.transpose(0, 2, 1) + np.eye(6) * 1e-6
    e = np.einsum("nij,nj->ni", np.linalg.cholesky(cov), gen.standard_normal((n, 6)))
    # R_true = R Exp(dtheta), p_true = p + dp  =>  R = R_true Exp(-dtheta), p = p_true - dp.
    R = np.stack([Rg @ Exp(-d) for Rg, d in zip(gt.R, e[:, :3], strict=True)])
    est = _transformed(PoseTrajectory(gt.t, gt.p - e[:, 3:], R), Exp([0, 0, 1.1]), np.array([2.0, -1.0, 0.3]))
    # In the estimate's world, the position error rotates with it: S_pp -> R_w^T S_pp R_w.
    T = np.zeros((6, 6))
    T[:3, :3], T[3:, 3:] = np.eye(3), Exp([0, 0, 1.1]).T
    write_tum(tmp_path / "gt.txt", gt)
    write_tum(tmp_path / "est.txt", est)
    write_pose_covariance(tmp_path / "cov.txt", est.t, T @ cov @ T.T)
    t_back, cov_back = read_pose_covariance(tmp_path / "cov.txt")
    assert np.allclose(cov_back, T @ cov @ T.T, rtol=1e-8) and np.allclose(t_back, est.t)
    args = ["eval", str(tmp_path / "est.txt"), str(tmp_path / "gt.txt"), "--covariance", str(tmp_path / "cov.txt")]
    assert main([*args, "--json"]) == 0
    nees = json.loads(capsys.readouterr().out)["nees"]
    assert nees["n"] == n and abs(nees["mean"] - 6) < 0.3 and abs(nees["pos"] - 3) < 0.2
    assert abs(nees["tilt"] - 2) < 0.15 and 0.93 < nees["in_band_95"] < 0.97
    assert main([*args, "--align", "none", "--json"]) == 0  # the frames then differ by 1.1 rad and 2 m
    assert json.loads(capsys.readouterr().out)["nees"]["mean"] > 1e3
    assert main(args) == 0 and "NEES (posyaw)  mean" in capsys.readouterr().out
    lines = (tmp_path / "cov.txt").read_text().splitlines()
    (tmp_path / "bad.txt").write_text("\n".join(lines[:3] + [lines[3].replace(lines[3].split()[1], "-1.0", 1)]))
    assert main([*args[:3], "--covariance", str(tmp_path / "bad.txt")]) == 2
    assert "bad.txt:4: covariance is not symmetric positive definite" in capsys.readouterr().err
