"""Simulated recordings: EuRoC layout read back by load_euroc, sim.yaml reproduces runs bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.datasets import load_euroc
from vinkit.errors import VinkitError
from vinkit.geometry import Log
from vinkit.sim.dataset import SimConfig, simulate_dataset
from vinkit.sim.presets import EUROC_CAM0, FNT_EXTRINSIC_ERROR, XSENS_MTX_BG


def test_written_dataset_reads_back(tmp_path):
    cfg = SimConfig(trajectory="figure-eight", duration=3.0, n_features=40, seed=2)
    data = simulate_dataset(cfg, tmp_path / "run")
    ds = load_euroc(tmp_path / "run")
    np.testing.assert_array_equal(ds.imu.t_ns, data.imu.t_ns)
    np.testing.assert_array_equal(ds.imu.gyro, data.imu.gyro)
    np.testing.assert_array_equal(ds.imu.accel, data.imu.accel)
    assert ds.imu_rate_hz == 200.0
    assert ds.imu_noise.sigma_g == pytest.approx(1.6968e-04)
    gt = ds.ground_truth
    np.testing.assert_allclose(gt.p, data.ground_truth.p, atol=1e-12)
    np.testing.assert_allclose(gt.v, data.ground_truth.v, atol=1e-12)
    np.testing.assert_allclose(gt.R, data.ground_truth.R, atol=1e-12)
    np.testing.assert_allclose(gt.bg, data.ground_truth.bg, atol=1e-15)
    np.testing.assert_array_equal(ds.features.feature_id, data.tracks.feature_id)
    np.testing.assert_array_equal(ds.features.uv, data.tracks.uv)
    assert [c.calib.intrinsics for c in ds.cameras] == [c.intrinsics for c in data.calibs]
    np.testing.assert_allclose(ds.cameras[0].calib.T_BS, EUROC_CAM0.T_BS)
    lm = np.loadtxt(tmp_path / "run/mav0/landmarks.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(lm[:, 1:], data.landmarks)


def test_sim_yaml_reproduces_the_run_bit_for_bit(tmp_path):
    cfg = SimConfig(trajectory="random-icra", duration=2.0, n_features=30, outlier_rate=0.1,
                    max_track_length=5, seed=11)
    simulate_dataset(cfg, tmp_path / "a")
    again = SimConfig.from_yaml(tmp_path / "a" / "sim.yaml")
    assert again == cfg
    simulate_dataset(again, tmp_path / "b")
    for rel in ("mav0/imu0/data.csv", "mav0/features.csv", "mav0/landmarks.csv",
                "mav0/state_groundtruth_estimate0/data.csv", "sim.yaml"):
        assert (tmp_path / "a" / rel).read_bytes() == (tmp_path / "b" / rel).read_bytes(), rel
    other = simulate_dataset(SimConfig.from_dict({**cfg.to_dict(), "seed": 12}))
    assert not np.array_equal(other.imu.gyro, simulate_dataset(cfg).imu.gyro)


def test_ready_made_trajectory(tmp_path):
    from vinkit.sim import RandomMotionTrajectory

    traj = RandomMotionTrajectory.icra(1.5, seed=4, v0=(1.0, 0.0, 0.0))
    data = simulate_dataset(SimConfig(n_features=10), tmp_path, trajectory=traj)
    assert data.trajectory is traj and data.imu.t[-1] == pytest.approx(1.5)
    np.testing.assert_allclose(data.ground_truth.v[0], [1.0, 0.0, 0.0])
    assert "RandomMotionTrajectory" in (tmp_path / "sim.yaml").read_text()


def test_xsens_preset_and_extrinsic_error():
    cfg = SimConfig(trajectory="random-fnt", duration=2.0, noise="xsens", extrinsic_error=True,
                    cameras="body", n_features=20, pixel_noise=None, angular_noise_deg=1.0, seed=1)
    data = simulate_dataset(cfg)
    assert len(data.calibs) == 1 and np.all(np.eye(4) == data.calibs[0].T_BS)
    assert np.all(np.unique(data.tracks.t_ns, return_counts=True)[1] == 20)
    np.testing.assert_array_equal(data.ground_truth.bg, np.tile(XSENS_MTX_BG, (len(data.imu), 1)))
    nominal, true = data.calibs[0].T_BS, data.true_calibs[0].T_BS
    err = np.linalg.inv(nominal) @ true
    np.testing.assert_allclose(err, FNT_EXTRINSIC_ERROR)
    # FnT 3.3.2: roll 0.4, pitch -0.6, yaw 0.3 deg.
    assert np.rad2deg(np.linalg.norm(Log(err[:3, :3]))) == pytest.approx(np.sqrt(.16 + .36 + .09), rel=0.02)


@pytest.mark.parametrize("kwargs, name", [
    ({"noise": "adis"}, "noise"),
    ({"landmarks": "forest"}, "landmarks"),
    ({"cameras": "kinect"}, "cameras"),
    ({"trajectory": "spiral"}, "trajectory"),
    ({"imu_rate": -100.0}, "imu_rate"),
    ({"cam_rate": 0.0}, "cam_rate"),
    ({"duration": -1.0}, "duration"),
])
def test_invalid_config_names_the_argument(kwargs, name):
    with pytest.raises(VinkitError, match=name):
        simulate_dataset(SimConfig(**{"duration": 1.0, **kwargs}))


def test_unknown_yaml_field(tmp_path):
    (tmp_path / "sim.yaml").write_text("config:\n  trajectory: circle\n  speed: 3\n")
    with pytest.raises(VinkitError, match="sim.yaml.*speed"):
        SimConfig.from_yaml(tmp_path / "sim.yaml")
