"""Kalibr camchain.yaml / imu.yaml in: the same run as the folder's own sensor.yaml."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from vinkit.cli.main import main
from vinkit.datasets import load_euroc, read_tum
from vinkit.datasets.kalibr import read_camchain, read_kalibr_imu
from vinkit.errors import VinkitError


def _kalibr_files(euroc_start, tmp_path, shift=0.0):
    ds = load_euroc(euroc_start)
    chain = {}
    for i, cam in enumerate(ds.cameras):
        c = cam.calib
        chain[f"cam{i}"] = {"camera_model": "pinhole", "intrinsics": list(map(float, c.intrinsics)),
                            "distortion_model": "radtan", "distortion_coeffs": list(map(float, c.distortion)),
                            "resolution": list(map(int, c.resolution)),
                            "T_cam_imu": np.linalg.inv(c.T_BS).tolist(), "timeshift_cam_imu": shift}
    (tmp_path / "camchain.yaml").write_text(yaml.safe_dump(chain))
    n = ds.imu_noise
    (tmp_path / "imu.yaml").write_text(yaml.safe_dump({"imu0": {
        "gyroscope_noise_density": n.sigma_g, "accelerometer_noise_density": n.sigma_a,
        "gyroscope_random_walk": n.sigma_bg, "accelerometer_random_walk": n.sigma_ba, "update_rate": 200.0}}))
    return ds


def test_camchain_round_trip(euroc_start, tmp_path):
    ds = _kalibr_files(euroc_start, tmp_path, shift=0.002)
    calibs, shifts = read_camchain(tmp_path / "camchain.yaml")
    assert shifts == [0.002, 0.002]
    for c, cam in zip(calibs, ds.cameras, strict=True):
        np.testing.assert_allclose(c.T_BS, cam.calib.T_BS, atol=1e-12)
        assert c.distortion_model == "radial-tangential" and c.intrinsics == cam.calib.intrinsics
    noise, rate = read_kalibr_imu(tmp_path / "imu.yaml")
    assert noise == ds.imu_noise and rate == 200.0
    (tmp_path / "bad.yaml").write_text("cam0: {camera_model: omni, intrinsics: [1, 2, 3, 4]}\n")
    with pytest.raises(VinkitError, match="camera_model 'omni' not supported"):
        read_camchain(tmp_path / "bad.yaml")


def test_run_with_kalibr_files_equals_the_folder_run(euroc_start, tmp_path, capsys):
    _kalibr_files(euroc_start, tmp_path)
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    assert main(["run", str(euroc_start), "--out", str(a), "--quiet"]) == 0
    assert main(["run", str(euroc_start), "--out", str(b), "--quiet", "--calib", str(tmp_path / "camchain.yaml"),
                 "--imu-calib", str(tmp_path / "imu.yaml")]) == 0
    capsys.readouterr()
    ta, tb = read_tum(a), read_tum(b)
    np.testing.assert_allclose(ta.p, tb.p, atol=1e-9)
    assert main(["run", str(euroc_start), "--out", str(b), "--calib", str(tmp_path / "nope.yaml")]) == 2
    assert "Kalibr file not found" in capsys.readouterr().err
