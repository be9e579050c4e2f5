"""Discretization error of the three models against the continuous truth of an analytic motion."""

from __future__ import annotations

import numpy as np
import pytest
from _imu_motion import G_W, carousel, general_motion, rk4_preintegrals, tumbling

from vinkit.geometry import Log
from vinkit.imu import preintegrate
from vinkit.sensors import ZERO_IMU_NOISE

RATES = [100, 200, 400, 800]
T0, T1 = 0.05, 0.55


def test_rk4_truth_matches_analytic_motion() -> None:
    """The helper's body rate and specific force integrate (RK4, 5 kHz) to its own poses."""
    motion = general_motion()
    R, alpha, beta = rk4_preintegrals(motion, T0, T1, 2500)
    R_ex, alpha_ex, beta_ex = motion.preintegrals(T0, T1)
    assert np.linalg.norm(Log(R_ex.T @ R)) < 1e-10
    np.testing.assert_allclose(alpha, alpha_ex, atol=1e-10)
    np.testing.assert_allclose(beta, beta_ex, atol=1e-10)


def _errors(motion, model: str, rate: float):
    """Orientation [rad], position [m] and velocity [m/s] error of the predicted end state."""
    t, w, f = motion.samples(rate, 1.0)
    R0 = motion.pose(T0)[0]
    pim = preintegrate(t, w, f, T0, T1, model, noise=ZERO_IMU_NOISE, R_lin=R0)
    dR, alpha, beta = motion.preintegrals(T0, T1)
    if model == "cpi2":  # Delta p / Delta v carry gravity inside (eq. 79-80)
        T = T1 - T0
        alpha = alpha + 0.5 * R0.T @ G_W * T * T
        beta = beta + R0.T @ G_W * T
    return (
        np.linalg.norm(Log(dR.T @ pim.dR)),
        np.linalg.norm(pim.alpha - alpha),
        np.linalg.norm(pim.beta - beta),
    )


@pytest.mark.parametrize("model", ["cpi1", "cpi2", "discrete"])
def test_error_is_first_order_in_the_sample_period(model: str) -> None:
    """Zero-order hold of the samples: every model's error halves when the rate doubles."""
    motion = general_motion()
    errs = np.array([_errors(motion, model, r) for r in RATES])
    slopes = -np.diff(np.log(errs), axis=0) / np.log(2.0)
    assert np.all(slopes > 0.85) and np.all(slopes < 1.15), slopes


def test_model_ranking_on_fast_rotation() -> None:
    """Fast yaw spin with a nearly constant local acceleration (CPI Fig. 3): M2 <= M1 < discrete."""
    motion = carousel()
    for rate in RATES:
        e1 = np.array(_errors(motion, "cpi1", rate))
        e2 = np.array(_errors(motion, "cpi2", rate))
        ed = np.array(_errors(motion, "discrete", rate))
        # position and velocity; orientation is integrated identically by all three.
        assert np.all(e2[1:] <= e1[1:]), (rate, e1, e2)
        assert np.all(e1[1:] < ed[1:]), (rate, e1, ed)
        assert e1[0] == pytest.approx(ed[0], rel=1e-9)


def test_model2_handles_gravity_rotating_in_the_body() -> None:
    """Tumbling: held ``a_m`` (Model 1) is wrong by the rotating gravity; Model 2 models it.

    (Here the discrete scheme's constant *global* acceleration is also right for gravity, so it
    is on par with Model 2; see the accuracy study.)
    """
    motion = tumbling()
    for rate in RATES:
        e1 = np.array(_errors(motion, "cpi1", rate))
        e2 = np.array(_errors(motion, "cpi2", rate))
        assert np.all(10.0 * e2[1:] < e1[1:]), (rate, e1, e2)
