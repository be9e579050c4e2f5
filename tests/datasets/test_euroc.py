"""EuRoC/TUM/features readers: real data, round trips, and every kind of broken input."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from vinkit.datasets import (
    FeatureTracks,
    GroundTruth,
    ImuData,
    PoseTrajectory,
    groundtruth_to_tum,
    load_euroc,
    load_tracks_csv,
    read_camera_yaml,
    read_features_csv,
    read_imu_yaml,
    read_tum,
    write_camera_yaml,
    write_features_csv,
    write_groundtruth_csv,
    write_imu_csv,
    write_imu_yaml,
    write_tum,
)
from vinkit.errors import VinkitError
from vinkit.geometry import Exp
from vinkit.sensors import EUROC_IMU_NOISE, CameraCalibration

rng = np.random.default_rng(1)


def test_real_euroc_start(euroc_start: Path):
    ds = load_euroc(euroc_start)
    assert len(ds.imu) == 29120 and np.isclose(np.median(np.diff(ds.imu.t)), 0.005, atol=1e-6)
    assert [len(c) for c in ds.cameras] == [95, 95]
    assert ds.cameras[0].calib.resolution == (752, 480)
    assert ds.cameras[0].calib.distortion_model == "radial-tangential"
    assert np.isclose(ds.cameras[0].calib.T_BS[0, 3], -0.0216401454975)
    assert ds.imu_noise == EUROC_IMU_NOISE
    assert ds.ground_truth is not None and np.all(np.isfinite(ds.ground_truth.v))
    # cam1/data.csv of the shared copy lists 4 images it does not ship: trimmed with a warning.
    assert any("cam1" in w and "4 frames" in w for w in ds.warnings)
    img = ds.cameras[1].image(94)
    assert img.shape == (480, 752) and img.dtype == np.uint8
    # EuRoC q_RS gives R_WB: gravity points down in W, so the accelerometer at rest measures +g up.
    R0 = ds.ground_truth.R[0]
    f_W = R0 @ ds.imu.accel[:400].mean(axis=0)
    assert f_W[2] > 9.5


def test_strict_missing_images(euroc_start: Path):
    with pytest.raises(VinkitError, match=r"cam1/data.csv:97: image '1403715278012143104.png' listed but absent"):
        load_euroc(euroc_start, missing_images="error")


def test_real_tracks_csv(shared_dir: Path):
    rec = load_tracks_csv(shared_dir / "data/euroc_v101_tracks30s/eqvio_processed_30s.csv")
    assert len(rec.imu) == 6001 and len(rec.features.timestamps_ns) == 601
    assert np.allclose(rec.calib.T_BS[:3, 3], [-0.0216401454975, -0.064676986768, 0.00981073058949])
    euroc_cam0 = read_camera_yaml(shared_dir / "data/euroc_v101_start/mav0/cam0/sensor.yaml")
    assert np.allclose(rec.calib.T_BS, euroc_cam0.T_BS, atol=1e-8)


def _write_dataset(root: Path, n_imu: int = 50) -> tuple[ImuData, GroundTruth, CameraCalibration]:
    mav0 = root / "mav0"
    for sub in ("imu0", "cam0/data", "state_groundtruth_estimate0"):
        (mav0 / sub).mkdir(parents=True)
    origin = 1_403_715_273_262_142_976
    imu = ImuData(np.arange(n_imu) * 0.005, rng.normal(size=(n_imu, 3)), rng.normal(size=(n_imu, 3)), origin)
    write_imu_csv(mav0 / "imu0/data.csv", imu)
    write_imu_yaml(mav0 / "imu0/sensor.yaml", EUROC_IMU_NOISE, 200.0)
    n = 5
    gt = GroundTruth(np.arange(n) * 0.05, rng.normal(size=(n, 3)),
                     np.stack([Exp(rng.normal(size=3)) for _ in range(n)]),
                     rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), origin)
    write_groundtruth_csv(mav0 / "state_groundtruth_estimate0/data.csv", gt)
    T = np.eye(4)
    T[:3, :3] = Exp([0.1, -0.2, 0.3])
    T[:3, 3] = [0.01, 0.02, 0.03]
    calib = CameraCalibration((400.0, 401.0, 320.0, 240.0), "radial-tangential", (-0.2, 0.05, 1e-4, 2e-4),
                              (64, 48), T, 20.0)
    write_camera_yaml(mav0 / "cam0/sensor.yaml", calib)
    import cv2

    lines = ["#timestamp [ns],filename"]
    for k in range(3):
        t = origin + k * 50_000_000
        cv2.imwrite(str(mav0 / f"cam0/data/{t}.png"), np.full((48, 64), k, np.uint8))
        lines.append(f"{t},{t}.png")
    (mav0 / "cam0/data.csv").write_text("\n".join(lines) + "\n")
    return imu, gt, calib


def test_round_trip(tmp_path: Path):
    imu, gt, calib = _write_dataset(tmp_path)
    ds = load_euroc(tmp_path)
    assert ds.t_origin_ns == imu.t_origin_ns
    assert np.allclose(ds.imu.t, imu.t, atol=1e-9) and np.array_equal(ds.imu.gyro, imu.gyro)
    assert np.allclose(ds.ground_truth.R, gt.R, atol=1e-12) and np.array_equal(ds.ground_truth.ba, gt.ba)
    c = ds.cameras[0].calib
    assert c.intrinsics == calib.intrinsics and c.distortion == calib.distortion
    assert np.allclose(c.T_BS, calib.T_BS)
    assert ds.cameras[0].image(2)[0, 0] == 2
    noise, rate = read_imu_yaml(tmp_path / "mav0/imu0/sensor.yaml")
    assert noise == EUROC_IMU_NOISE and rate == 200.0


def _expect(path: Path, pattern: str, loader=None):
    with pytest.raises(VinkitError, match=pattern):
        (loader or load_euroc)(path)


def _edit_line(path: Path, lineno: int, new: str | None):
    lines = path.read_text().splitlines()
    if new is None:
        del lines[lineno - 1]
    else:
        lines[lineno - 1] = new
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    ("line", "content", "pattern"),
    [
        (4, "1403715273277142976,1,2,3", r"imu0/data.csv:4: expected 7 columns"),
        (5, "1403715273282142976,1,2,x,4,5,6", r"imu0/data.csv:5: field 'x' is not a number"),
        (6, "1403715273287142976,1,2,nan,4,5,6", r"imu0/data.csv:6: NaN or infinite"),
        (7, "1403715273262142976,1,2,3,4,5,6", r"imu0/data.csv:7: IMU timestamp goes backwards"),
        (3, "1403715273262142976,1,2,3,4,5,6", r"imu0/data.csv:3: IMU timestamp repeats"),
        (5, "100000000000000000000000,1,2,3,4,5,6", r"imu0/data.csv:5: integer 1000\d+ is out of range"),
    ],
)
def test_broken_imu_csv(tmp_path: Path, line: int, content: str, pattern: str):
    _write_dataset(tmp_path)
    _edit_line(tmp_path / "mav0/imu0/data.csv", line, content)
    _expect(tmp_path, pattern)


def test_broken_layout(tmp_path: Path):
    _expect(tmp_path / "nope", "dataset folder not found")
    (tmp_path / "empty").mkdir()
    _expect(tmp_path / "empty", "no imu0/ folder")
    _write_dataset(tmp_path / "a")
    (tmp_path / "a/mav0/cam0/data" / "1403715273312142976.png").unlink()
    _expect(tmp_path / "a", r"cam0/data.csv:3: image '1403715273312142976.png' listed but absent")
    _write_dataset(tmp_path / "b")
    yaml_path = tmp_path / "b/mav0/cam0/sensor.yaml"
    yaml_path.write_text(yaml_path.read_text().replace("intrinsics:", "intrinsics: [1, 2]\nold_intrinsics:"))
    _expect(tmp_path / "b", r"cam0/sensor.yaml: field 'intrinsics' must hold 4 finite numbers")
    _write_dataset(tmp_path / "c")
    (tmp_path / "c/mav0/cam0/sensor.yaml").write_text("%YAML:1.0\nT_BS: [1, 2\nrate_hz: 20\n")
    _expect(tmp_path / "c", r"cam0/sensor.yaml:\d+: malformed YAML")
    _write_dataset(tmp_path / "d")
    gt_csv = tmp_path / "d/mav0/state_groundtruth_estimate0/data.csv"
    _edit_line(gt_csv, 3, "1403715273312142976,1,2,3")
    _expect(tmp_path / "d", r"state_groundtruth_estimate0/data.csv:3: expected 17 \(as on line 2\) columns")
    _write_dataset(tmp_path / "e")
    (tmp_path / "e/mav0/imu0/sensor.yaml").unlink()
    _expect(tmp_path / "e", r"imu0/sensor.yaml: file not found \(needed for the IMU noise model")


def test_image_size_mismatch(tmp_path: Path):
    _write_dataset(tmp_path)
    import cv2

    ds = load_euroc(tmp_path)
    cv2.imwrite(str(ds.cameras[0].image_path(1)), np.zeros((10, 10), np.uint8))
    with pytest.raises(VinkitError, match="image is 10x10 but sensor.yaml resolution is 64x48"):
        ds.cameras[0].image(1)
    ds.cameras[0].image_path(2).write_bytes(b"not a png")
    with pytest.raises(VinkitError, match="image missing or unreadable"):
        ds.cameras[0].image(2)


def test_tum_round_trip_and_errors(tmp_path: Path):
    n = 10
    traj = PoseTrajectory(1.4e9 + np.arange(n) * 0.05, rng.normal(size=(n, 3)),
                          np.stack([Exp(rng.normal(size=3)) for _ in range(n)]))
    write_tum(tmp_path / "t.txt", traj)
    back = read_tum(tmp_path / "t.txt")
    assert np.allclose(back.t, traj.t, atol=1e-6) and np.allclose(back.R, traj.R, atol=1e-8)
    # evo reads the same file to the same poses.
    from evo.tools import file_interface

    evo_traj = file_interface.read_tum_trajectory_file(str(tmp_path / "t.txt"))
    assert np.allclose(evo_traj.positions_xyz, traj.p, atol=1e-8)
    assert np.allclose(np.stack(evo_traj.poses_se3)[:, :3, :3], traj.R, atol=1e-8)
    (tmp_path / "bad.txt").write_text("# t x y z qx qy qz qw\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0\n")
    with pytest.raises(VinkitError, match=r"bad.txt:3: expected 8 \(as on line 2\) columns"):
        read_tum(tmp_path / "bad.txt")
    gt = GroundTruth(np.arange(3) * 0.1, np.zeros((3, 3)), np.stack([np.eye(3)] * 3), *(np.zeros((3, 3)),) * 3,
                     t_origin_ns=2_000_000_000)
    assert np.allclose(groundtruth_to_tum(gt).t, [2.0, 2.1, 2.2])


def test_features_round_trip_and_errors(tmp_path: Path):
    n = 20
    tr = FeatureTracks(np.repeat(np.arange(4), 5).astype(np.int64) * 50_000_000 + 10**18,
                       np.tile([0, 1, 0, 1, 0], 4), rng.integers(0, 100, n), rng.normal(size=(n, 2)) * 100,
                       rng.normal(size=(n, 2)))
    write_features_csv(tmp_path / "f.csv", tr)
    back = read_features_csv(tmp_path / "f.csv")
    for a, b in zip((back.t_ns, back.cam_id, back.feature_id, back.uv, back.xy),
                    (tr.t_ns, tr.cam_id, tr.feature_id, tr.uv, tr.xy), strict=True):
        assert np.array_equal(a, b)
    frames = list(back.frames())
    assert len(frames) == 4 and all(len(f) == 5 for _, f in frames)
    (tmp_path / "g.csv").write_text("t,cam\n")
    with pytest.raises(VinkitError, match="g.csv:1: unexpected header"):
        read_features_csv(tmp_path / "g.csv")
    lines = (tmp_path / "f.csv").read_text().splitlines()
    lines[3] = lines[3].replace(lines[3].split(",")[5], "nan", 1)
    (tmp_path / "h.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(VinkitError, match="h.csv:4: x_norm/y_norm must be finite"):
        read_features_csv(tmp_path / "h.csv")


def test_tracks_csv_errors(tmp_path: Path, shared_dir: Path):
    src = shared_dir / "data/euroc_v101_tracks30s/eqvio_processed_30s.csv"
    lines = src.read_text().splitlines()[:200]
    bad = [ln for ln in lines]
    k = next(i for i, ln in enumerate(bad) if ln.startswith("imu"))
    bad[k] = bad[k].replace("imu,", "imu?,", 1)
    (tmp_path / "x.csv").write_text("\n".join(bad) + "\n")
    with pytest.raises(VinkitError, match=rf"x.csv:{k + 1}: unknown row_type 'imu\?'"):
        load_tracks_csv(tmp_path / "x.csv")
    shutil.copy(src, tmp_path / "ok.csv")
    assert len(load_tracks_csv(tmp_path / "ok.csv").imu) == 6001


def test_feature_only_streams_and_landmarks(tmp_path: Path):
    from vinkit.datasets import read_landmarks_csv, write_landmarks_csv
    from vinkit.sensors import ImuNoise

    _write_dataset(tmp_path)
    for png in (tmp_path / "mav0/cam0/data").glob("*.png"):
        png.unlink()
    ds = load_euroc(tmp_path)
    assert len(ds.cameras[0]) == 3 and any("no image files" in w for w in ds.warnings)
    with pytest.raises(VinkitError, match="image missing or unreadable"):
        ds.cameras[0].image(0)
    noise = ImuNoise(*np.float64([1e-3, 2e-3, 3e-5, 4e-5]))
    write_imu_yaml(tmp_path / "imu.yaml", noise, np.float64(100.0))
    assert read_imu_yaml(tmp_path / "imu.yaml") == (noise, 100.0)
    pts = rng.normal(size=(7, 3))
    write_landmarks_csv(tmp_path / "lm.csv", pts)
    ids, back = read_landmarks_csv(tmp_path / "lm.csv")
    assert np.array_equal(ids, np.arange(7)) and np.array_equal(back, pts)
    (tmp_path / "lm2.csv").write_text("id,x,y\n0,1,2\n")
    with pytest.raises(VinkitError, match="lm2.csv:1: unexpected header"):
        read_landmarks_csv(tmp_path / "lm2.csv")
