"""``vinkit info`` on the real EuRoC start and on bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vinkit.cli.main import main
from vinkit.datasets import ImuData
from vinkit.datasets.inspect import detect_static_intervals


def _vinkit(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "vinkit.cli.main", *args], capture_output=True, text=True)


def test_info_real_data(euroc_start: Path):
    out = _vinkit("info", str(euroc_start), "--json")
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    assert r["imu"]["count"] == 29120 and abs(r["imu"]["rate_hz"] - 200.0) < 0.5
    assert abs(r["duration_s"] - 145.6) < 0.5
    assert [c["count"] for c in r["cameras"]] == [95, 95]
    assert all(abs(c["rate_hz"] - 20.0) < 0.1 for c in r["cameras"])
    assert r["ground_truth"]["present"] is True
    first = r["static_intervals"][0]
    # Ground truth says the rig starts moving at about 5 s.
    assert first["t0_s"] < 0.1 and 4.5 < first["t1_s"] < 5.6
    assert any("cam1" in w for w in r["warnings"])
    text = _vinkit("info", str(euroc_start))
    assert "static       0.00" in text.stdout


def test_info_bad_input(tmp_path: Path):
    out = _vinkit("info", str(tmp_path / "missing"))
    assert out.returncode == 2 and "dataset folder not found" in out.stderr and "Traceback" not in out.stderr


def test_static_detection_synthetic():
    rng = np.random.default_rng(0)
    t = np.arange(0, 10, 0.005)
    gyro = 0.002 * rng.normal(size=(len(t), 3)) + 0.01
    accel = np.array([0, 0, 9.81]) + 0.3 * rng.normal(size=(len(t), 3))  # white vibration as on a MAV at rest
    moving = (t > 4) & (t < 7)
    gyro[moving] += 0.5 * np.sin(2 * np.pi * 0.7 * t[moving])[:, None]
    accel[moving] += 2.0 * np.sin(2 * np.pi * 0.5 * t[moving])[:, None]
    iv = detect_static_intervals(ImuData(t, gyro, accel))
    assert len(iv) == 2
    assert iv[0][0] == 0.0 and 3.4 < iv[0][1] <= 4.1 and 6.9 <= iv[1][0] < 7.6


def test_steady_circle_is_not_rest():
    """Constant-rate motion has constant readings too; the means tell it from rest."""
    from vinkit.sensors import EUROC_IMU_NOISE
    from vinkit.sim import circle, simulate_imu

    traj = circle()
    imu, _, _ = simulate_imu(traj, 200.0, EUROC_IMU_NOISE, seed=0)
    assert detect_static_intervals(imu) == []


@pytest.mark.parametrize("edit, message", [
    (lambda rows: rows.insert(5, rows[5]), "data.csv:7: timestamp .* repeats the previous one"),
    (lambda rows: rows.__setitem__(slice(7, 9), rows[8:6:-1]), "data.csv:9: timestamp .* goes backwards"),
])
def test_repeated_or_swapped_frame_times_are_errors_not_clock_offsets(tmp_path: Path, capsys, edit, message):
    """A duplicated cam0 row once read as "cam1: clock offset of 50 ms" (issue 17)."""
    import re

    from vinkit.sim.dataset import SimConfig, simulate_dataset

    simulate_dataset(SimConfig(duration=2.0, n_features=20), tmp_path)
    csv = tmp_path / "mav0" / "cam0" / "data.csv"
    rows = csv.read_text().splitlines(keepends=True)
    edit(rows)
    csv.write_text("".join(rows))
    assert main(["info", str(tmp_path)]) == 2
    assert re.search(message, capsys.readouterr().err)


def test_negative_feature_and_image_counts_are_refused(tmp_path: Path, capsys):
    from vinkit.sim.dataset import SimConfig, simulate_dataset

    simulate_dataset(SimConfig(duration=2.0, n_features=20, stereo=False), tmp_path)
    base = ["closed-form", "solve", str(tmp_path), "--t0", "0.2", "--duration", "1"]
    assert main([*base, "--max-features", "-3"]) == 2
    assert "--max-features must be a whole number >= 1, got -3" in capsys.readouterr().err
    assert main([*base, "--max-images", "1"]) == 2
    assert "--max-images must be a whole number >= 2" in capsys.readouterr().err
