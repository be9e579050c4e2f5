"""Sliding-window VIO on synthetic sequences: exact on noise-free data, bounded error with noise."""

from __future__ import annotations

import numpy as np
import pytest
from vio_simdata import circle_sequence

from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.estimator import NavState, SlidingWindowVio
from vinkit.geometry import Log
from vinkit.sensors import EUROC_IMU_NOISE


def run(seq, cfg: VioConfig, state0: NavState, focal: float = 450.0):
    vio = SlidingWindowVio(seq.ext, seq.imu_t, seq.gyro, seq.accel, EUROC_IMU_NOISE, focal, cfg)
    vio.initialize(seq.frame_t[0], 0, *seq.obs[0], state0)
    out = [vio.add_frame(seq.frame_t[i], i, *seq.obs[i]) for i in range(1, len(seq.frame_t))]
    return vio, out


def errors(seq, out):
    ep = np.array([np.linalg.norm(e.state.p - seq.p[i + 1]) for i, e in enumerate(out)])
    er = np.array([np.linalg.norm(Log(seq.R[i + 1].T @ e.state.R)) for i, e in enumerate(out)])
    return ep, er


@pytest.mark.parametrize(("model", "tol"), [("cpi1", 1e-6), ("cpi2", 1e-6), ("discrete", 2e-4)])
def test_noise_free_window_with_marginalization_reproduces_the_truth(model, tol):
    """Constant body-frame IMU readings make both CPI models exact (the discrete model keeps its
    O(dt) error of holding the world-frame acceleration); after several marginalizations
    (windows 3 + 3) the estimate must still equal the truth to numerical precision."""
    seq = circle_sequence(duration=2.0, n_landmarks=250, stereo=True)
    cfg = VioConfig(model=model, inertial_window=3, pose_window=3, record_landmarks=True)
    s0 = NavState(seq.R[0], seq.p[0], seq.v[0], np.zeros(3), np.zeros(3))
    vio, out = run(seq, cfg, s0)
    ep, er = errors(seq, out)
    assert vio.store.n_frames == 6 and vio.store.n_inertial == 3  # both windows full: marginalized
    assert min(e.n_landmarks for e in out) >= 5
    assert ep.max() < tol and er.max() < tol
    # The landmarks the window reports (inverse depth -> world) are the true points.
    for e in out:
        ids, p_W = e.landmarks
        assert len(ids) == e.n_landmarks
        np.testing.assert_allclose(p_W, seq.landmarks[ids], atol=50 * tol)


@pytest.mark.parametrize("stereo", [False, True])
def test_noisy_run_has_bounded_error(stereo):
    """1 px noise, 3 s (4.6 m of path) from a known start: position error stays at centimetres."""
    seq = circle_sequence(duration=3.0, n_landmarks=300, stereo=stereo, pixel_sigma=1.0, seed=2)
    cfg = VioConfig(inertial_window=4, pose_window=4)
    s0 = NavState(seq.R[0], seq.p[0], seq.v[0], np.zeros(3), np.zeros(3))
    _, out = run(seq, cfg, s0)
    ep, er = errors(seq, out)
    assert ep.max() < 0.1 and er.max() < 0.02
    assert ep.max() > 1e-4  # the noise is really there
    assert all(e.landmarks is None for e in out)  # recorded only on request (hot path)
