"""The direct VINS' error models against the truth.

The CPI factors: with the preintegration settings of
:class:`~vinkit.estimation.direct.pipeline.DirectConfig` the factors' residuals at the true states of
a point-sampled IMU (the simulator's and the renderer's) follow their covariance; holding each
sample until the next (``imu_sampling="hold"``) reads the signal dt/2 early and leaves residuals
far beyond it, which made the graph's relative poses of far-apart keyframes overconfident. The
loop-closure test's covariance of a systematic translation error of the alignments
(``systematic_covariance``) against composing a chain of biased translations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vinkit.errors import VinkitError
from vinkit.estimation.direct.pipeline import DirectConfig
from vinkit.imu import preintegrate
from vinkit.imu.factor import ImuFactor
from vinkit.imu.preintegrator import window_slice
from vinkit.sensors import EUROC_IMU_NOISE
from vinkit.sim.imu import simulate_imu
from vinkit.sim.trajectory import SplineTrajectory


def _nees(shared_dir: Path, model: str, sampling: str) -> float:
    """Mean NEES (15 dof) of 0.1 s CPI factors (the direct VINS' frame spacing) at the truth of
    12 s of the udel_gore path with EuRoC noise and bias random walk, 200 Hz point samples."""
    traj = SplineTrajectory.from_file(shared_dir / "data/trajectories/udel_gore.txt", duration=12.0, t_offset=20.0)
    imu, bg, ba = simulate_imu(traj, 200.0, EUROC_IMU_NOISE, seed=0)
    st = traj.state(imu.t)
    nees = []
    for n in range(1, 100):
        i0, i1 = 20 * (n - 1), 20 * n
        sl = window_slice(imu.t, imu.t[i0], imu.t[i1])
        a = (st.R_WB[i0], st.p_W[i0], st.v_W[i0], bg[i0], ba[i0])
        b = (st.R_WB[i1], st.p_W[i1], st.v_W[i1], bg[i1], ba[i1])
        pim = preintegrate(imu.t[sl], imu.gyro[sl], imu.accel[sl], imu.t[i0], imu.t[i1], model, bg[i0], ba[i0],
                           noise=EUROC_IMU_NOISE, R_lin=st.R_WB[i0], gravity=9.81, sampling=sampling)
        r, _ = ImuFactor(pim).linearize(a, b)
        nees.append(r @ np.linalg.solve(pim.cov, r))
    return float(np.mean(nees))


@pytest.mark.parametrize("model", ["cpi1", "cpi2", "discrete"])
def test_direct_cpi_factors_are_consistent_at_the_truth_of_a_point_sampled_imu(shared_dir: Path, model: str):
    cfg = DirectConfig(model=model)
    consistent = _nees(shared_dir, model, cfg.imu_sampling)
    held = _nees(shared_dir, model, "hold")
    assert 0.8 * 15 < consistent < 1.25 * 15
    assert held > 10 * 15


def test_unknown_imu_sampling_is_a_clear_error():
    with pytest.raises(VinkitError, match="imu_sampling"):
        DirectConfig(imu_sampling="cubic")


def test_systematic_covariance_matches_composing_a_chain_of_biased_translations():
    """The loop-closure residual's error from a systematic ``A`` (``p_m = (I + A) p`` in every
    alignment), by composing the biased link poses of a random keyframe chain: its sample
    covariance over draws of ``A`` is the closed form of ``systematic_covariance``."""
    from vinkit.estimation.direct.pipeline import systematic_covariance
    from vinkit.geometry import Exp

    rng = np.random.default_rng(4)
    n = 9
    R_W = [np.eye(3)]
    p_W = [np.zeros(3)]
    for _ in range(n - 1):
        R_W.append(R_W[-1] @ Exp(rng.normal(0, 0.4, 3)))
        p_W.append(p_W[-1] + R_W[-2] @ rng.normal(0, 1.0, 3))
    R_W, p_W = np.array(R_W), np.array(p_W)
    p_kj = R_W[0].T @ (p_W[-1] - p_W[0])
    sigma = 1e-3
    Q = systematic_covariance(R_W, p_W, p_kj, sigma)
    errs = []
    for _ in range(4000):
        A = sigma * rng.standard_normal((3, 3))
        R, p = np.eye(3), np.zeros(3)  # the chain's prediction of the last keyframe in the first
        for a in range(n - 1):
            p = p + R @ ((np.eye(3) + A) @ (R_W[a].T @ (p_W[a + 1] - p_W[a])))
            R = R @ (R_W[a].T @ R_W[a + 1])
        errs.append(p - (np.eye(3) + A) @ p_kj)
    C = np.cov(np.array(errs).T)
    assert np.allclose(Q[:3], 0.0) and np.allclose(Q[:, :3], 0.0)
    np.testing.assert_allclose(C, Q[3:, 3:], atol=0.08 * np.abs(Q[3:, 3:]).max())
