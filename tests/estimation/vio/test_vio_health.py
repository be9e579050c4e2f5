"""The VIO says when it is not to be trusted (issue 17): misfit, IMU-only stretches, divergence
with re-initialization — and stays quiet on a clean run."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vinkit.datasets import groundtruth_to_tum
from vinkit.errors import DegenerateProblemError
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.pipeline import VioInput, run_vio
from vinkit.estimation.vio.window import NavState
from vinkit.eval import associate, ate
from vinkit.sensors import EUROC_IMU_NOISE
from vinkit.sim import SimConfig, simulate_dataset


@pytest.fixture(scope="module")
def v1(shared_dir):
    return simulate_dataset(SimConfig(trajectory=str(shared_dir / "data" / "trajectories" / "euroc_V1_01_easy.txt"),
                                      t_offset=20.0, duration=12.0, n_features=60, seed=0))


def _input(d, imu=None, tracks=None) -> VioInput:
    return VioInput(imu or d.imu, EUROC_IMU_NOISE, tracks or d.tracks, d.calibs, d.trajectory.t_origin_ns, "test")


def test_clean_run_has_no_health_warning(v1):
    res = run_vio(_input(v1), VioConfig())
    assert not [w for w in res.warnings if "miss their observations" in w or "no landmark" in w or "diverged" in w
                or "prediction gate" in w or "IMU factors" in w]
    assert "restarts" not in res.init
    gated = res.summary()["observations_gated"]
    assert gated["dropped"] <= 1e-3 * gated["checked"] and gated["checked"] > 10_000


def test_frozen_bearings_are_reported_as_a_misfit(v1):
    """Tracks whose bearings never change (a frozen tracker) while the IMU moves: once a silent
    14 m divergence on a 0.56 m path."""
    tr = v1.tracks
    xy = tr.xy.copy()
    first: dict[tuple[int, int], int] = {}
    for i, key in enumerate(zip(tr.feature_id.tolist(), tr.cam_id.tolist(), strict=True)):
        xy[i] = xy[first.setdefault(key, i)]
    frozen = _input(v1, tracks=dataclasses.replace(tr, xy=xy))
    # The closed-form start refuses every window (none fits), and says why, window by window.
    with pytest.raises(DegenerateProblemError, match="failed on every window") as err:
        run_vio(frozen, VioConfig())
    msg = str(err.value)  # after the gyro-aided RANSAC, the few tracks left fit no motion
    assert ("chi-square" in msg or "implausible solution" in msg) and "[11.00, 12.00] s" in msg
    assert "[12.00, 13.00] s" not in str(err.value)  # no window past the data
    gt = v1.ground_truth
    start = NavState(gt.R[0], gt.p[0], gt.v[0], gt.bg[0], gt.ba[0])
    res = run_vio(frozen, VioConfig(), init="given", initial_state=start)
    assert any("miss their observations by more than 5 x sigma_px" in w for w in res.warnings)


def test_divergence_restarts_from_the_last_good_state(v1):
    """A 0.3 s accelerometer fault (+300 m/s^2) makes the estimate diverge: the run re-initializes
    on the data after it and says so, instead of stopping or emitting nonsense."""
    imu = v1.imu
    acc = imu.accel.copy()
    acc[(imu.t > 6.0) & (imu.t < 6.3)] += 300.0
    res = run_vio(_input(v1, imu=dataclasses.replace(imu, accel=acc)), VioConfig())
    assert len(res.init["restarts"]) >= 1
    r = res.init["restarts"][0]
    assert 6.0 <= r["diverged_at_s"] < r["restarted_at_s"] < 12.0
    assert any(w.startswith("re-initialized") for w in res.warnings)
    assert np.all(np.isfinite(res.p)) and res.t[-1] > 11.0
    assert np.all(np.diff(res.t) > 0)
    with pytest.raises(Exception, match="diverged"):
        run_vio(_input(v1, imu=dataclasses.replace(imu, accel=acc)), VioConfig(max_restarts=0))


def test_wrong_associations_are_gated_and_reported(shared_dir):
    """20 % of the observations replaced by random pixels (wrong associations): once no start at
    all. The gyro-aided RANSAC clears the closed-form window, the prediction gate keeps them out
    of the sliding window, and the run says how many it dropped (measured: 0.051 m ATE vs 0.013 m
    clean on this path; without the two tests every closed-form window fails)."""
    d = simulate_dataset(SimConfig(trajectory=str(shared_dir / "data" / "trajectories" / "euroc_V1_01_easy.txt"),
                                   t_offset=20.0, duration=12.0, n_features=60, seed=0, outlier_rate=0.2))
    res = run_vio(_input(d), VioConfig())
    assert res.init["method"] == "dynamic"
    est, ref = associate(res.trajectory(), groundtruth_to_tum(d.ground_truth))
    assert ate(est, ref, "posyaw").rmse_m < 0.15
    gated = res.summary()["observations_gated"]
    assert 0.1 < gated["dropped"] / gated["checked"] < 0.3  # about the 20 % put in
    assert any("prediction gate dropped" in w for w in res.warnings)


def test_bias_step_is_reported(v1):
    """A step of 0.2 m/s^2 (accelerometer x) and 0.01 rad/s (gyroscope y) half-way: far outside the
    bias random walk, so the window follows it only slowly (once a silent 16x ATE on udel_gore).
    The IMU factors' cost exposes it; the clean run of the same data stays below the limit."""
    imu = v1.imu
    step = (imu.t > 0.5 * (imu.t[0] + imu.t[-1]))[:, None]
    faulty = dataclasses.replace(imu, accel=imu.accel + step * [0.2, 0.0, 0.0], gyro=imu.gyro + step * [0.0, 0.01, 0.0])
    res = run_vio(_input(v1, imu=faulty), VioConfig())
    assert any("IMU factors stop fitting the window" in w for w in res.warnings), res.warnings
