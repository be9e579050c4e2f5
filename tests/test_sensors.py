"""IMU noise conversions (CONVENTIONS.md) and the convert command."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vinkit.datasets import load_euroc, read_tum
from vinkit.sensors import EUROC_IMU_NOISE, ImuNoise


def test_discrete_conversions():
    n = ImuNoise(1e-3, 2e-2, 3e-5, 4e-4)
    sg, sa = n.discrete_white(0.005)
    assert np.isclose(sg, 1e-3 / np.sqrt(0.005)) and np.isclose(sa, 2e-2 / np.sqrt(0.005))
    bg, ba = n.discrete_bias_step(0.005)
    assert np.isclose(bg, 3e-5 * np.sqrt(0.005)) and np.isclose(ba, 4e-4 * np.sqrt(0.005))
    Q = n.Qc()
    assert np.allclose(np.diag(Q), np.repeat([1e-3, 3e-5, 2e-2, 4e-4], 3) ** 2)
    assert n.scaled(2.0).sigma_a == 4e-2


def test_invalid_noise():
    with pytest.raises(ValueError, match="sigma_g must be a finite value >= 0"):
        ImuNoise(-1.0, 0, 0, 0)


def test_convert_cli(euroc_start: Path, tmp_path: Path):
    out = tmp_path / "gt.txt"
    r = subprocess.run([sys.executable, "-m", "vinkit.cli.main", "convert", str(euroc_start), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    traj = read_tum(out)
    gt = load_euroc(euroc_start).ground_truth
    assert len(traj) == len(gt) and np.allclose(traj.p, gt.p)
    assert np.isclose(traj.t[0], 1403715273.262143, atol=1e-6)
    assert EUROC_IMU_NOISE.sigma_g == 1.6968e-04
