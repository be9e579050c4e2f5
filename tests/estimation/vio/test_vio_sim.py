"""VIO on ``vinkit.sim`` data along a real trajectory: closed-form (in-motion) vs true initialization."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vinkit.datasets import groundtruth_to_tum
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.estimator import NavState
from vinkit.estimation.vio.pipeline import VioInput, run_vio
from vinkit.eval import associate, ate, pose_nees
from vinkit.geometry import Log
from vinkit.sensors import EUROC_IMU_NOISE
from vinkit.sim import SimConfig, simulate_dataset


@pytest.fixture(scope="module")
def sim(shared_dir: Path):
    traj = shared_dir / "data" / "trajectories" / "euroc_V1_01_easy.txt"
    if not traj.is_file():
        pytest.skip(f"{traj} is absent")
    cfg = SimConfig(trajectory=str(traj), duration=3.0, t_offset=20.0, n_features=40, seed=1)
    data = simulate_dataset(cfg)
    inp = VioInput(data.imu, EUROC_IMU_NOISE, data.tracks, data.calibs, data.trajectory.t_origin_ns, "sim")
    return data, inp


def _ate(data, res) -> float:
    est, ref = associate(res.trajectory(), groundtruth_to_tum(data.ground_truth))
    return ate(est, ref, "posyaw").rmse_m


def test_stereo_sim_closed_form_init_matches_true_init(sim):
    data, inp = sim
    gt = data.ground_truth
    res_dyn = run_vio(inp, VioConfig(), init="auto")
    assert res_dyn.init["method"] == "dynamic"  # the rig is moving: no rest interval
    k = int(np.argmin(np.abs(gt.t - res_dyn.t[0])))
    # The closed-form start is close to the truth (body-frame velocity, gravity direction); its
    # world frame has an arbitrary yaw.
    v_body = res_dyn.R[0].T @ res_dyn.init["v"]
    assert np.linalg.norm(v_body - gt.R[k].T @ gt.v[k]) < 0.1
    tilt = Log(gt.R[k] @ res_dyn.R[0].T)[:2]  # yaw is free
    assert np.degrees(np.linalg.norm(tilt)) < 2.0
    s0 = NavState(gt.R[k], gt.p[k], gt.v[k], gt.bg[k], gt.ba[k])
    res_true = run_vio(inp, VioConfig(), init="given", initial_state=s0)
    assert len(res_dyn.t) == len(res_true.t) == res_true.n_input_frames
    a_dyn, a_true = _ate(data, res_dyn), _ate(data, res_true)
    assert a_true < 0.02
    assert a_dyn < 2.0 * a_true + 0.005


def test_pose_covariance_is_consistent_nees(sim):
    """Average NEES of the per-frame poses (6 DoF, expected 6) within the documented band [2, 20]:
    a sliding window that relinearizes everything but its prior is mildly overconfident (measured
    mean 7-11 over seeds, 10 Hz stereo, 40 features); a covariance off by 5x in either direction
    would leave the band."""
    data, inp = sim
    gt = data.ground_truth
    s0 = NavState(gt.R[0], gt.p[0], gt.v[0], gt.bg[0], gt.ba[0])
    res = run_vio(inp, VioConfig(covariance=True), init="given", initial_state=s0)
    nees = pose_nees(res.t[1:], res.R[1:], res.p[1:], res.cov[1:], gt.t, gt.R, gt.p).nees
    assert 2.0 < np.mean(nees) < 20.0


def test_fast_turns_on_the_spot_no_jump(shared_dir: Path):
    """Hand-held corridor path, 95-115 s: turns on the spot at up to ~200 deg/s at walking speed.
    With the default linear IMU sampling the estimate follows the turns (no jump); holding each
    sample (the earlier default) reads the gyro dt/2 early and drifts several times more."""
    traj = shared_dir / "data" / "trajectories" / "tum_corridor1_512_16_okvis.txt"
    if not traj.is_file():
        pytest.skip(f"{traj} is absent")
    data = simulate_dataset(SimConfig(trajectory=str(traj), duration=20.0, t_offset=95.0, n_features=100,
                                      cam_rate=10.0, seed=0))
    inp = VioInput(data.imu, EUROC_IMU_NOISE, data.tracks, data.calibs, data.trajectory.t_origin_ns, "sim")
    gt = groundtruth_to_tum(data.ground_truth)
    results = {}
    for sampling in ("linear", "hold"):
        res = run_vio(inp, VioConfig(imu_sampling=sampling), init="auto")
        assert len(res.t) == len(res.p) == len(res.t_ns) > 150  # frames before a dynamic start are skipped
        results[sampling] = ate(*associate(res.trajectory(), gt), "posyaw")
    assert results["linear"].max_m < 0.08 and results["linear"].rmse_m < 0.05
    assert results["hold"].rmse_m > 2.0 * results["linear"].rmse_m
