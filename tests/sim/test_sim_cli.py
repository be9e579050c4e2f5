"""``vinkit simulate``: writes a recording load_euroc reads, JSON output, clear errors (exit status 2)."""

from __future__ import annotations

import json

import numpy as np

from vinkit.cli.main import main
from vinkit.datasets import load_euroc


def test_simulate_writes_a_dataset(tmp_path, capsys):
    out = tmp_path / "sim"
    rc = main(["simulate", "--trajectory", "random-icra", "--duration", "2", "--imu-rate", "400",
               "--cam-rate", "10", "--noise", "xsens", "--seed", "5", "--features", "30",
               "--no-stereo", "--out", str(out), "--json"])
    assert rc == 0
    report = json.loads(capsys.readouterr().out)
    assert report["imu_samples"] == 801 and report["config"]["noise"] == "xsens"
    ds = load_euroc(out)
    assert len(ds.imu) == 801 and len(ds.cameras) == 1
    assert np.all(np.unique(ds.features.t_ns, return_counts=True)[1] == 30)
    # --config replays the recorded parameters.
    rc = main(["simulate", "--config", str(out / "sim.yaml"), "--out", str(tmp_path / "again")])
    assert rc == 0
    assert (out / "mav0/features.csv").read_bytes() == (tmp_path / "again/mav0/features.csv").read_bytes()


def test_simulate_errors_name_the_argument(tmp_path, capsys):
    assert main(["simulate", "--trajectory", "circle", "--imu-rate", "-5", "--out", str(tmp_path)]) == 2
    assert "imu_rate" in capsys.readouterr().err
    assert main(["simulate", "--noise", "adis", "--out", str(tmp_path)]) == 2
    assert "unknown IMU noise preset 'adis'" in capsys.readouterr().err
    short = tmp_path / "short.txt"
    short.write_text("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n")
    assert main(["simulate", "--trajectory", str(short), "--out", str(tmp_path / "o")]) == 2
    assert "at least 4" in capsys.readouterr().err


def test_simulate_trials(tmp_path, capsys):
    rc = main(["simulate", "--trajectory", "circle", "--duration", "1", "--features", "10",
               "--trials", "3", "--workers", "1", "--out", str(tmp_path / "mc"), "--json"])
    assert rc == 0
    report = json.loads(capsys.readouterr().out)
    assert report["trials"] == 3 and report["failed"] == 0
    summary = json.loads((tmp_path / "mc/summary.json").read_text())
    row = next(r for r in summary["summary"] if r["metric"] == "features_per_frame")
    assert row["mean"] == 10 and row["count"] == 3
