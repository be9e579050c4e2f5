"""Front end: bad input, window interpolation, incremental use, bias correction, re-integration."""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.errors import VinkitError
from vinkit.geometry import Exp, Log
from vinkit.imu import (
    ImuFactor,
    ImuState,
    Preintegrator,
    imu_residual,
    preintegrate,
    window_segments,
)


def _data(n=50, seed=5):
    rng = np.random.default_rng(seed)
    t = 0.005 * np.arange(n)
    return t, rng.normal(0, 1.0, (n, 3)), rng.normal(0, 2.0, (n, 3)) + [0, 0, 9.81]


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda t, w, a: (t[::-1].copy(), w, a), "unsorted"),
        (lambda t, w, a: (np.r_[t[:3], t[2], t[4:]], w, a), "duplicate"),
        (lambda t, w, a: (t, np.where(np.arange(len(t))[:, None] == 7, np.nan, w), a), "sample 7"),
        (lambda t, w, a: (t[:1], w[:1], a[:1]), "at least 2"),
        (lambda t, w, a: (t, w[:, :2], a), "shape"),
    ],
)
def test_bad_samples_raise(mutate, match) -> None:
    t, w, a = mutate(*_data())
    with pytest.raises(VinkitError, match=match):
        preintegrate(t, w, a, 0.0, 0.001)


def test_bad_window_and_arguments_raise() -> None:
    t, w, a = _data()
    with pytest.raises(VinkitError, match="outside the IMU data"):
        preintegrate(t, w, a, 0.1, 0.5)
    with pytest.raises(VinkitError, match="outside the IMU data"):
        preintegrate(t, w, a, -0.01, 0.1)
    with pytest.raises(VinkitError, match="t0 < t1"):
        preintegrate(t, w, a, 0.1, 0.1)
    with pytest.raises(VinkitError, match="model must be one of"):
        preintegrate(t, w, a, 0.0, 0.1, model="rk4")
    with pytest.raises(VinkitError, match="bg must be 3 finite"):
        preintegrate(t, w, a, 0.0, 0.1, bg=[0.0, np.nan, 0.0])
    with pytest.raises(VinkitError, match="rotation"):
        preintegrate(t, w, a, 0.0, 0.1, model="cpi2", R_lin=2 * np.eye(3))
    with pytest.raises(VinkitError, match="> 0"):
        Preintegrator().integrate(0.0, np.zeros(3), np.zeros(3))


def test_window_segments_interpolate_the_partial_first_interval() -> None:
    t, w, a = _data()
    dts, W, A = window_segments(t, w, a, 0.012, 0.0335)
    np.testing.assert_allclose(dts, [0.003, 0.005, 0.005, 0.005, 0.0035], atol=1e-15)
    s = (0.012 - 0.010) / 0.005
    np.testing.assert_allclose(W[0], (1 - s) * w[2] + s * w[3], atol=1e-15)
    np.testing.assert_allclose(A[1:], a[3:7], atol=0)  # later intervals hold their own sample
    dts, W, _ = window_segments(t, w, a, 0.010, 0.020)  # on-sample edges: plain samples
    np.testing.assert_allclose(dts, [0.005, 0.005], atol=1e-15)
    np.testing.assert_array_equal(W, w[2:4])


@pytest.mark.parametrize("model", ["cpi1", "cpi2", "discrete"])
def test_incremental_equals_batch(model: str) -> None:
    t, w, a = _data()
    R_lin = Exp([0.1, 0.2, -0.3])
    batch = preintegrate(t, w, a, t[0], t[-1], model, R_lin=R_lin)
    integ = Preintegrator(model, R_lin=R_lin)
    for i in range(t.size - 1):
        integ.integrate(t[i + 1] - t[i], w[i], a[i])
    inc = integ.result()
    for name in ("dR", "alpha", "beta", "cov", "J_q", "J_alpha", "H_beta"):
        np.testing.assert_allclose(getattr(inc, name), getattr(batch, name), rtol=1e-12, atol=1e-18)
    assert inc.dt == pytest.approx(batch.dt, abs=1e-15)


@pytest.mark.parametrize("model", ["cpi1", "cpi2", "discrete"])
def test_first_order_correction_is_second_order_accurate(model: str) -> None:
    t, w, a = _data()
    pim = preintegrate(t, w, a, t[0], t[-1], model)
    errs = []
    for scale in (1e-3, 2e-3):
        dbg, dba = scale * np.array([1.0, -2.0, 0.5]), scale * np.array([3.0, 1.0, -2.0])
        dR, alpha, beta = pim.corrected(dbg, dba)
        ref = pim.reintegrated(dbg, dba)
        errs.append(
            [np.linalg.norm(Log(dR.T @ ref.dR)), np.linalg.norm(alpha - ref.alpha), np.linalg.norm(beta - ref.beta)]
        )
    ratio = np.array(errs[1]) / np.array(errs[0])
    assert np.all((ratio > 3.5) & (ratio < 4.5)), ratio  # error ~ |db|^2


def test_factor_reintegrates_past_the_threshold() -> None:
    t, w, a = _data()
    pim = preintegrate(t, w, a, t[0], t[-1], "cpi1")
    x = ImuState(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    small = x._replace(b_g=np.array([0.005, 0.0, 0.0]))
    big = x._replace(b_g=np.array([0.05, 0.0, 0.0]))
    assert not pim.needs_reintegration(small.b_g, small.b_a)
    assert pim.needs_reintegration(big.b_g, big.b_a)
    factor = ImuFactor(pim)
    factor.linearize(small, x)
    assert factor.pim is pim
    r, _ = factor.linearize(big, x)
    np.testing.assert_allclose(factor.pim.bg_lin, big.b_g)
    np.testing.assert_allclose(r, imu_residual(pim.reintegrated(big.b_g, big.b_a), big, x)[0], atol=1e-14)
