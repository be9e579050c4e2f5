"""Same answers after the native window rewrite (issue 13): whole runs on fixed seeds against the
ATE recorded with the previous implementation (GTSAM-linearized IMU factors and priors, GTSAM
marginalization, dense-LAPACK refinement), within 1 % of that ATE. The previous implementation
held each IMU sample (``imu_sampling="hold"``), kept no long-lived landmarks
(``slam_landmarks=0``), used a Cauchy scale of 2 (``cauchy_k=2``) and isotropic pixel noise in
normalized coordinates (``noise_in_image=False``), so these runs do too."""

from __future__ import annotations

from pathlib import Path

import pytest

from vinkit.datasets import groundtruth_to_tum, read_tum
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.pipeline import VioInput, load_input, run_vio
from vinkit.eval import associate, ate
from vinkit.sensors import EUROC_IMU_NOISE
from vinkit.sim import SimConfig, simulate_dataset

#: posyaw ATE [m] of commit e4c7d6f (before the change) on the same inputs.
BEFORE = {"demo": 0.026397337, "udel_gore": 0.026346558, "real_tracks": 0.040766900}


def _sim_ate(shared_dir: Path, traj: str, **kw) -> float:
    path = shared_dir / "data" / "trajectories" / traj
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    data = simulate_dataset(SimConfig(trajectory=str(path), stereo=True, seed=0, **kw))
    inp = VioInput(data.imu, EUROC_IMU_NOISE, data.tracks, data.calibs, data.trajectory.t_origin_ns, "sim")
    res = run_vio(inp, VioConfig(imu_sampling="hold", slam_landmarks=0, cauchy_k=2.0, noise_in_image=False), init="auto")
    est, ref = associate(res.trajectory(), groundtruth_to_tum(data.ground_truth))
    return ate(est, ref, "posyaw").rmse_m


def test_demo_sequence_same_ate(shared_dir: Path):
    """``vinkit demo``'s recording: 20 s of 20 Hz stereo along V1_01, dynamic initialization."""
    a = _sim_ate(shared_dir, "euroc_V1_01_easy.txt", duration=20.0, t_offset=20.0, n_features=60)
    assert a == pytest.approx(BEFORE["demo"], rel=0.01)


def test_udel_gore_segment_same_ate(shared_dir: Path):
    a = _sim_ate(shared_dir, "udel_gore.txt", duration=20.0, t_offset=10.0, n_features=100, cam_rate=10.0,
                 imu_rate=200.0)
    assert a == pytest.approx(BEFORE["udel_gore"], rel=0.01)


def test_real_tracks_same_ate(shared_dir: Path):
    """The real 30 s monocular EuRoC tracks, static initialization, against ``groundtruth_imu.txt``."""
    folder = shared_dir / "data" / "euroc_v101_tracks30s"
    if not (folder / "groundtruth_imu.txt").is_file():
        pytest.skip(f"{folder} is incomplete")
    res = run_vio(load_input(folder / "eqvio_processed_30s.csv"),
                  VioConfig(imu_noise_scale=3.0, imu_sampling="hold", slam_landmarks=0, cauchy_k=2.0, noise_in_image=False))
    est, ref = associate(res.trajectory(), read_tum(folder / "groundtruth_imu.txt"))
    assert ate(est, ref, "posyaw").rmse_m == pytest.approx(BEFORE["real_tracks"], rel=0.01)
