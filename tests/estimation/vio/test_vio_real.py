"""The monocular VIO on the real EuRoC V1_01 tracks (no ground truth used by the estimator)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vinkit.datasets import read_tum
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.pipeline import load_input, run_vio
from vinkit.eval.metrics import associate, ate

PREFIX_S = 15.0  # 5 s at rest + 10 s of motion keeps the test short; scripts/vio_real.py runs all 30 s
#: The real ADIS16448 on a MAV vibrates more than its datasheet densities say (a common inflation).
IMU_NOISE_SCALE = 3.0


@pytest.fixture(scope="module")
def tracks_dir(shared_dir: Path) -> Path:
    path = shared_dir / "data" / "euroc_v101_tracks30s"
    if not path.is_dir():
        pytest.skip(f"{path} is absent")
    return path


def test_real_tracks_prefix_static_init_and_ate(tracks_dir: Path):
    inp = load_input(tracks_dir / "eqvio_processed_30s.csv")
    f = inp.features
    inp.features = f.select(f.t_ns < f.t_ns.min() + int(PREFIX_S * 1e9))
    res = run_vio(inp, VioConfig(imu_noise_scale=IMU_NOISE_SCALE))
    assert len(res.t) == res.n_input_frames == 300  # every frame processed
    assert res.init["method"] == "static" and res.init["rest_interval_s"][0] == pytest.approx(0.0, abs=0.1)
    gt = read_tum(tracks_dir / "groundtruth_200hz.txt")
    est, ref = associate(res.trajectory(), gt)
    result = ate(est, ref, "posyaw")
    moved = np.linalg.norm(np.diff(ref.p, axis=0), axis=1).sum()
    assert moved > 1.0  # the prefix really contains motion
    assert result.rmse_m < 0.15
    assert abs(result.scale - 1.0) < 0.05
