"""Monte Carlo: the propagated 15x15 covariance matches the spread of the preintegration errors."""

from __future__ import annotations

import numpy as np
import pytest
from _imu_motion import general_motion
from scipy.stats import chi2

from vinkit.geometry import Log
from vinkit.imu import Preintegrator, window_segments
from vinkit.sensors import ImuNoise

TRIALS = 2000
RATE = 200.0
T0, T1 = 0.0, 0.15
# Large densities so that every block, including the bias random walks, is exercised.
NOISE = ImuNoise(sigma_g=0.01, sigma_a=0.1, sigma_bg=0.05, sigma_ba=0.5)


def _run(model, dts, W, A, bg, ba, R_lin):
    integ = Preintegrator(model, bg, ba, NOISE, R_lin)
    integ.integrate_batch(dts, W, A)
    return integ.result()


@pytest.mark.parametrize("model", ["cpi1", "cpi2", "discrete"])
def test_average_nees_within_95_percent_interval(model: str) -> None:
    motion = general_motion()
    t, w, f = motion.samples(RATE, T1)
    dts, W, A = window_segments(t, w, f, T0, T1)
    m = dts.size
    R_lin = motion.pose(T0)[0]
    bg0 = np.array([0.01, -0.02, 0.005])
    ba0 = np.array([0.05, 0.02, -0.1])
    truth = _run(model, dts, W, A, np.zeros(3), np.zeros(3), R_lin)  # noise-free, bias removed
    cov = _run(model, dts, W + bg0, A + ba0, bg0, ba0, R_lin).cov
    info = np.linalg.inv(cov)

    rng = np.random.default_rng(2024)
    sd_g, sd_a = NOISE.sigma_g / np.sqrt(dts), NOISE.sigma_a / np.sqrt(dts)
    nees = np.empty(TRIALS)
    for k in range(TRIALS):
        # Bias random walk, piecewise constant per sample, starting at the linearization bias.
        steps_g = rng.normal(size=(m, 3)) * (NOISE.sigma_bg * np.sqrt(dts))[:, None]
        steps_a = rng.normal(size=(m, 3)) * (NOISE.sigma_ba * np.sqrt(dts))[:, None]
        bg = bg0 + np.vstack([np.zeros(3), np.cumsum(steps_g, axis=0)])
        ba = ba0 + np.vstack([np.zeros(3), np.cumsum(steps_a, axis=0)])
        Wn = W + bg[:-1] + rng.normal(size=(m, 3)) * sd_g[:, None]
        An = A + ba[:-1] + rng.normal(size=(m, 3)) * sd_a[:, None]
        est = _run(model, dts, Wn, An, bg0, ba0, R_lin)
        err = np.concatenate(
            [
                Log(est.dR.T @ truth.dR),
                bg[-1] - bg0,
                truth.beta - est.beta,
                ba[-1] - ba0,
                truth.alpha - est.alpha,
            ]
        )
        nees[k] = err @ info @ err
    lo, hi = chi2.ppf([0.025, 0.975], 15 * TRIALS) / TRIALS
    assert lo < nees.mean() < hi, (nees.mean(), lo, hi)
