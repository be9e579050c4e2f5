"""``vinkit track`` on a few real EuRoC frames (linked, not copied), and its errors for bad images."""

from __future__ import annotations

import json
import os
from pathlib import Path

import cv2
import numpy as np
import pytest

from vinkit.cli.main import main
from vinkit.datasets import read_features_csv

N_FRAMES = 6


def make_dataset(src: Path, dst: Path, n: int = N_FRAMES) -> Path:
    """EuRoC folder with the first ``n`` stereo frames of ``src``, files symlinked."""
    mav_src, mav = src / "mav0", dst / "mav0"
    for name in ("imu0", "state_groundtruth_estimate0"):
        (mav / name).mkdir(parents=True)
        for f in (mav_src / name).iterdir():
            os.symlink(f, mav / name / f.name)
    for cam in ("cam0", "cam1"):
        (mav / cam / "data").mkdir(parents=True)
        os.symlink(mav_src / cam / "sensor.yaml", mav / cam / "sensor.yaml")
        lines = (mav_src / cam / "data.csv").read_text().splitlines()
        (mav / cam / "data.csv").write_text("\n".join(lines[: n + 1]) + "\n")
        for line in lines[1 : n + 1]:
            name = line.split(",")[1].strip()
            os.symlink(mav_src / cam / "data" / name, mav / cam / "data" / name)
    return dst


def image_path(ds: Path, cam: str, k: int) -> Path:
    line = (ds / "mav0" / cam / "data.csv").read_text().splitlines()[k + 1]
    return ds / "mav0" / cam / "data" / line.split(",")[1].strip()


def replace_file(path: Path, data: bytes) -> None:
    path.unlink()
    path.write_bytes(data)


def test_track_writes_features_pictures_and_json(euroc_start, tmp_path, capsys):
    ds = make_dataset(euroc_start, tmp_path / "ds")
    out, png = tmp_path / "features.csv", tmp_path / "png"
    assert main(["track", str(ds), "--json", "--out", str(out), "--png", str(png)]) == 0
    report = json.loads(capsys.readouterr().out)
    frames, summary = report["frames"], report["summary"]
    assert len(frames) == N_FRAMES and len(list(png.glob("*.png"))) == N_FRAMES
    assert {"timestamp_ns", "n_tracks", "n_new", "n_stereo", "ms"} <= set(frames[0])
    for key in ("median_tracks", "median_track_length", "epipolar_median_px", "epipolar_p95_px",
                "median_ms"):
        assert summary[key] is not None
    assert summary["median_track_length"] == N_FRAMES  # static rig: every track lasts
    tracks = read_features_csv(out)
    assert len(tracks) == sum(f["n_tracks"] + f["n_stereo"] for f in frames)
    first = tracks.select(tracks.t_ns == frames[0]["timestamp_ns"])
    assert np.sum(first.cam_id == 0) == frames[0]["n_new"] == frames[0]["n_tracks"]
    assert np.sum(first.cam_id == 1) == frames[0]["n_stereo"]
    assert summary["gyro_bias"].startswith("rest interval 0.00-")  # bias from the rest, not from ground truth
    assert all(f["ransac"] == "rotation" for f in frames[1:])  # static: no translation to find


def test_track_text_output_without_imu_and_with_equalization(euroc_start, tmp_path, capsys):
    ds = make_dataset(euroc_start, tmp_path / "ds", 3)
    assert main(["track", str(ds), "--no-imu", "--equalize", "--quiet", "--duration", "0.06"]) == 0
    text = capsys.readouterr().out
    assert "frames               2" in text and "stereo epipolar" in text


@pytest.mark.parametrize("damage, message", [
    ("garbage", "unreadable"),
    ("cropped", "resolution is 752x480"),
    ("missing", "absent"),
])
def test_bad_images_give_clear_errors(euroc_start, tmp_path, capsys, damage, message):
    ds = make_dataset(euroc_start, tmp_path / "ds")
    path = image_path(ds, "cam1", 2)
    if damage == "garbage":
        replace_file(path, b"not a png")
    elif damage == "cropped":
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        path.unlink()
        cv2.imwrite(str(path), img[:, :640])
    else:  # frame 2 of 6: a gap in the middle (a truncated end is only a warning)
        path.unlink()
    # --no-imu: these checks concern the images, not the gyroscope (spares the numba kernels).
    assert main(["track", str(ds), "--quiet", "--no-imu"]) == 2
    err = capsys.readouterr().err
    assert message in err and (path.name in err or "data.csv" in err)


def test_calibration_resolution_must_match_the_images(euroc_start, tmp_path, capsys):
    ds = make_dataset(euroc_start, tmp_path / "ds", 2)
    yaml = ds / "mav0" / "cam1" / "sensor.yaml"
    text = yaml.read_text().replace("resolution: [752, 480]", "resolution: [640, 480]")
    replace_file(yaml, text.encode())
    assert main(["track", str(ds), "--quiet", "--no-imu"]) == 2
    assert "640x480" in capsys.readouterr().err


def test_time_window_outside_the_recording_is_an_error(euroc_start, tmp_path, capsys):
    ds = make_dataset(euroc_start, tmp_path / "ds", 2)
    assert main(["track", str(ds), "--start", "100", "--quiet", "--no-imu"]) == 2
    assert "select no frame" in capsys.readouterr().err
