"""The compiled IMU factor (``vinkit.imu.factor_kernel``) vs ``imu_residual`` and finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.geometry import Exp
from vinkit.imu import BLOCKS, imu_residual, preintegrate
from vinkit.imu.factor_kernel import imu_factor_kernel, pack


def _pim(model: str, seed: int = 0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 0.2, 41)
    gyro = rng.normal(0.0, 0.5, (41, 3))
    accel = rng.normal(0.0, 1.0, (41, 3)) + [0.0, 0.0, 9.81]
    return preintegrate(t, gyro, accel, 0.0, 0.2, model, bg=[0.01, -0.02, 0.005], ba=[0.05, 0.0, -0.1],
                        R_lin=Exp([0.1, -0.2, 0.3]))


def _states(seed: int = 1):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(2):
        out.append((Exp(rng.normal(0, 0.5, 3)), rng.normal(0, 1, 3), rng.normal(0, 1, 3),
                    np.concatenate([rng.normal(0, 0.02, 3), rng.normal(0, 0.1, 3)])))
    return out


def _call(pk, s0, s1, jac=True):
    return imu_factor_kernel(pk, s0[0], s0[1], s0[2], s0[3], s1[0], s1[1], s1[2], s1[3], jac)


@pytest.mark.parametrize("model", ["cpi1", "cpi2", "discrete"])
def test_kernel_equals_imu_residual_whitened(model):
    pim = _pim(model)
    s0, s1 = _states()
    pk = pack(pim)
    rw, Jw = _call(pk, s0, s1)
    r, J = imu_residual(pim, (s0[0], s0[1], s0[2], s0[3][:3], s0[3][3:]),
                        (s1[0], s1[1], s1[2], s1[3][:3], s1[3][3:]))
    W = pk[96:].reshape(15, 15)
    assert np.allclose(W.T @ W, np.linalg.inv(pim.cov), rtol=1e-8)
    np.testing.assert_allclose(rw, W @ r, rtol=1e-10, atol=1e-10 * np.abs(W @ r).max())
    J_ref = W @ np.hstack([J[b] for b in BLOCKS])
    np.testing.assert_allclose(Jw, J_ref, rtol=1e-9, atol=1e-9 * np.abs(J_ref).max())
    r_only, empty = _call(pk, s0, s1, jac=False)
    assert np.array_equal(r_only, rw) and empty.size == 0


@pytest.mark.parametrize("model", ["cpi1", "cpi2", "discrete"])
def test_kernel_jacobian_against_finite_differences(model):
    pk = pack(_pim(model, seed=3))
    s0, s1 = _states(seed=4)
    rw, Jw = _call(pk, s0, s1)
    h = 1e-6
    J_fd = np.zeros((15, 30))
    for c in range(30):
        side, blk, i = c // 15, (c % 15) // 3, c % 3
        for sign in (1.0, -1.0):
            st = [list(s0), list(s1)]
            x = st[side]
            d = np.zeros(3)
            d[i] = sign * h
            if blk == 0:
                x[0] = x[0] @ Exp(d)  # right perturbation
            elif blk < 3:
                x[blk] = x[blk] + d
            else:
                b = x[3].copy()
                b[3 * (blk - 3) + i] += sign * h
                x[3] = b
            J_fd[:, c] += sign * _call(pk, st[0], st[1], jac=False)[0] / (2 * h)
    np.testing.assert_allclose(Jw, J_fd, atol=1e-5 * np.abs(J_fd).max())
