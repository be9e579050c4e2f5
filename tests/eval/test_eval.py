"""Alignment and metrics against known transforms, and evo where it computes the same thing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vinkit.datasets import PoseTrajectory, write_tum
from vinkit.errors import VinkitError
from vinkit.eval import align, associate, ate, rpe_segments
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
