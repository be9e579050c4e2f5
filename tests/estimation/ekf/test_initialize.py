"""Closed-form initialization of both EKFs: frames, covariance mapping, and the real solver."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from vinkit.estimation.ekf import FullStateEkf, ObservableModeEkf
from vinkit.estimation.ekf.initialize import (
    full_start_from_closed_form,
    full_state_from_local,
    observable_start_from_closed_form,
)
from vinkit.estimation.ekf.modes import Chart, gravity_direction
from vinkit.geometry import GRAVITY, Exp, Log
from vinkit.sensors import ImuNoise

RNG = np.random.default_rng(21)
R_TRUE = Exp([0.2, -0.3, 1.1])
R_POS = np.array([0.5, 0.5, 0.5])
FEATS_W = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 1.0], [-1.0, 0.7, 1.5]])
V_W = np.array([0.1, -0.2, 0.05])


def _local(n: int):
    F = (FEATS_W[:n] - R_POS) @ R_TRUE
    return R_TRUE.T @ np.array([0.0, 0.0, -GRAVITY]), R_TRUE.T @ V_W, F


def _random_cov(m: int) -> np.ndarray:
    A = RNG.standard_normal((m, m)) * 1e-2
    return A @ A.T + 1e-6 * np.eye(m)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_frame_of_fnt_sec_3_4_is_recovered_from_local_quantities(n):
    G, V, F = _local(n)
    yaw = float(np.arctan2(R_TRUE[1, 0], R_TRUE[0, 0]))
    x = full_state_from_local(G, V, F, yaw)
    np.testing.assert_allclose(x.R, R_TRUE, atol=1e-12)
    np.testing.assert_allclose(x.r, R_POS, atol=1e-12)
    np.testing.assert_allclose(x.v, V_W, atol=1e-12)
    np.testing.assert_allclose(x.features, FEATS_W[:n], atol=1e-12)


def test_observable_start_covariance_is_the_mapped_closed_form_covariance():
    G, V, F = _local(2)
    C = _random_cov(12)
    start = observable_start_from_closed_form(SimpleNamespace(G=G, V=V, features=F, covariance=C), floor_std=0.0)
    chart = Chart(start.P0_chart)

    def state(u):
        return np.concatenate([u[6:], u[3:6], chart.from_z(-u[0:3] / np.linalg.norm(u[0:3]))[0]])

    u0, h = np.concatenate([G, V, F.ravel()]), 1e-6
    J = np.array([(state(u0 + h * e) - state(u0 - h * e)) / (2 * h) for e in np.eye(12)]).T
    np.testing.assert_allclose(start.P0, J @ C @ J.T, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(start.modes.z, gravity_direction(R_TRUE), atol=1e-12)


def test_full_start_covariance_blocks_that_are_linear():
    """One feature: ``r = -R F`` and ``v = R V`` are linear in ``F`` and ``V`` for a fixed ``G``."""
    G, V, F = _local(1)
    C = np.zeros((9, 9))
    C[3:6, 3:6] = np.diag([1e-4, 4e-4, 9e-4])
    C[6:9, 6:9] = np.diag([4e-4, 1e-4, 1e-4])
    start = full_start_from_closed_form(SimpleNamespace(G=G, V=V, features=F, covariance=C), floor_std=0.0,
                                        sigma_yaw=0.0)
    R = start.x0.R
    np.testing.assert_allclose(start.P0[3:6, 3:6], R @ C[3:6, 3:6] @ R.T, atol=1e-10)
    np.testing.assert_allclose(start.P0[0:3, 0:3], R @ C[6:9, 6:9] @ R.T, atol=1e-10)
    np.testing.assert_allclose(start.P0[6:9, 6:9], 0.0, atol=1e-12)


def test_bias_blocks_of_the_closed_form_covariance_are_dropped():
    G, V, F = _local(2)
    C = _random_cov(18)  # [G, V, F1, F2, b_g, b_a]
    res = SimpleNamespace(G=G, V=V, features=F, covariance=C)
    start = full_start_from_closed_form(res, estimate_bias=True, sigma_ba=0.02, sigma_bg=0.003)
    ekf = FullStateEkf(start.x0, start.P0, ImuNoise(1e-3, 1e-2, 0, 0), estimate_bias=True)
    np.testing.assert_allclose(np.sqrt(np.diag(ekf.P)[ekf._ba]), 0.02, rtol=1e-3)
    with pytest.raises(Exception, match="covariance"):
        full_start_from_closed_form(SimpleNamespace(G=G, V=V, features=F, covariance=np.full((12, 12), np.nan)))


def test_closed_form_start_on_exact_data_is_the_truth(make_scenario):
    """The real solver (``vinkit.init``) on noise-free FnT-like data starts both filters at the truth,
    up to its preintegration error (CPI Model 1 holds the body-frame acceleration constant while
    this motion holds the world-frame one: ~0.3 % in scale)."""
    from vinkit.sim import RandomMotionTrajectory
    from vinkit.studies.ekf_studies import closed_form

    traj = RandomMotionTrajectory.fnt(duration=1.0, seed=4)
    sc = make_scenario(traj, FEATS_W[:2])
    res = closed_form(sc, 7)
    fs = full_start_from_closed_form(res, estimate_bias=True)
    truth = sc.truth_state(0)
    assert np.linalg.norm(fs.x0.r - truth.r) < 0.01
    assert np.linalg.norm(fs.x0.v - truth.v) < 0.01
    assert np.degrees(np.linalg.norm(Log(fs.x0.R.T @ truth.R))) < 0.05
    np.testing.assert_allclose(fs.x0.features, truth.features, atol=0.01)
    os_ = observable_start_from_closed_form(res)
    tm = sc.truth_modes(0)
    np.testing.assert_allclose(os_.modes.F, tm.F, atol=0.01)
    np.testing.assert_allclose(os_.modes.z, tm.z, atol=1e-3)
    # Both filters accept these starts as they are.
    FullStateEkf(fs.x0, fs.P0, sc.noise, estimate_bias=True)
    ObservableModeEkf(os_.modes, os_.P0, sc.noise, P0_chart=os_.P0_chart)
