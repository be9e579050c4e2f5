"""Every analytic Jacobian against central finite differences (1e-6 relative)."""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.geometry import Exp, Log
from vinkit.imu import BLOCKS, ImuState, imu_residual, preintegrate

MODELS = ["cpi1", "cpi2", "discrete"]


def _samples(seed: int = 0, n: int = 41):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 0.2, n)
    gyro = rng.normal(0.0, 2.0, (n, 3))
    accel = rng.normal(0.0, 3.0, (n, 3)) + [0.0, 0.0, 9.81]
    return t, gyro, accel


def _rel_err(J: np.ndarray, J_fd: np.ndarray) -> float:
    return float(np.linalg.norm(J - J_fd) / max(np.linalg.norm(J_fd), 1e-300))


R_LIN = Exp([0.3, -0.2, 0.5])
BG = np.array([0.02, -0.01, 0.03])
BA = np.array([0.1, -0.2, 0.05])


def _pim(model, bg=BG, ba=BA, R_lin=R_LIN):
    t, gyro, accel = _samples()
    return preintegrate(t, gyro, accel, 0.0031, 0.1987, model, bg, ba, R_lin=R_lin)


@pytest.mark.parametrize("model", MODELS)
def test_bias_jacobians(model: str) -> None:
    base = _pim(model)
    h = 1e-5
    fd = {k: np.zeros((3, 3)) for k in ("J_q", "J_alpha", "J_beta", "H_alpha", "H_beta")}
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        gp, gm = _pim(model, bg=BG + e), _pim(model, bg=BG - e)
        fd["J_q"][:, i] = -Log(gm.dR.T @ gp.dR) / (2 * h)
        fd["J_alpha"][:, i] = (gp.alpha - gm.alpha) / (2 * h)
        fd["J_beta"][:, i] = (gp.beta - gm.beta) / (2 * h)
        ap, am = _pim(model, ba=BA + e), _pim(model, ba=BA - e)
        fd["H_alpha"][:, i] = (ap.alpha - am.alpha) / (2 * h)
        fd["H_beta"][:, i] = (ap.beta - am.beta) / (2 * h)
    for name, J_fd in fd.items():
        assert _rel_err(getattr(base, name), J_fd) < 1e-6, name


def test_model2_orientation_jacobians() -> None:
    base = _pim("cpi2")
    h = 1e-5
    O_a, O_b = np.zeros((3, 3)), np.zeros((3, 3))
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        p, m = _pim("cpi2", R_lin=R_LIN @ Exp(e)), _pim("cpi2", R_lin=R_LIN @ Exp(-e))
        O_a[:, i] = (p.alpha - m.alpha) / (2 * h)
        O_b[:, i] = (p.beta - m.beta) / (2 * h)
    assert _rel_err(base.O_alpha, O_a) < 1e-6
    assert _rel_err(base.O_beta, O_b) < 1e-6
    assert _pim("cpi1").O_alpha is None


def _random_state(rng) -> ImuState:
    return ImuState(
        Exp(rng.normal(0.0, 1.0, 3)),
        rng.normal(0.0, 2.0, 3),
        rng.normal(0.0, 1.0, 3),
        BG + rng.normal(0.0, 0.005, 3),
        BA + rng.normal(0.0, 0.05, 3),
    )


def _perturb(x: ImuState, block: str, d: np.ndarray) -> ImuState:
    R, p, v, bg, ba = x
    kind = block.split("_")[0]
    if kind == "R":
        R = R @ Exp(d)
    elif kind == "p":
        p = p + d
    elif kind == "v":
        v = v + d
    elif kind == "bg":
        bg = bg + d
    else:
        ba = ba + d
    return ImuState(R, p, v, bg, ba)


@pytest.mark.parametrize("model", MODELS)
def test_residual_jacobians(model: str) -> None:
    rng = np.random.default_rng(11)
    pim = _pim(model)
    for _ in range(3):
        xk, xk1 = _random_state(rng), _random_state(rng)
        if model == "cpi2":  # keep the start orientation near the linearization point
            xk = xk._replace(R_WB=R_LIN @ Exp(rng.normal(0.0, 0.05, 3)))
        r0, J = imu_residual(pim, xk, xk1)
        assert r0.shape == (15,)
        assert set(J) == set(BLOCKS)
        h = 1e-6
        for block in BLOCKS:
            J_fd = np.zeros((15, 3))
            for i in range(3):
                e = np.zeros(3)
                e[i] = h
                if block.endswith("k1"):
                    rp = imu_residual(pim, xk, _perturb(xk1, block, e))[0]
                    rm = imu_residual(pim, xk, _perturb(xk1, block, -e))[0]
                else:
                    rp = imu_residual(pim, _perturb(xk, block, e), xk1)[0]
                    rm = imu_residual(pim, _perturb(xk, block, -e), xk1)[0]
                J_fd[:, i] = (rp - rm) / (2 * h)
            assert _rel_err(J[block], J_fd) < 1e-6, block


@pytest.mark.parametrize("model", MODELS)
def test_residual_vanishes_on_consistent_states(model: str) -> None:
    """States built from the corrected measurement give a zero residual (checks all signs)."""
    pim = _pim(model)
    g_W = np.array([0.0, 0.0, -9.81])
    Rk = R_LIN @ Exp([0.01, -0.02, 0.015]) if model == "cpi2" else Exp([0.4, 0.1, -0.3])
    xk = ImuState(Rk, np.array([1.0, 2.0, 3.0]), np.array([0.5, -0.3, 0.2]), BG + 0.001, BA - 0.01)
    dR, alpha, beta = pim.corrected(xk.b_g, xk.b_a, xk.R_WB)
    T = pim.dt
    grav = 0.0 if model == "cpi2" else 1.0
    v1 = xk.v_W + Rk @ beta + grav * g_W * T
    p1 = xk.p_W + xk.v_W * T + Rk @ alpha + grav * 0.5 * g_W * T * T
    xk1 = ImuState(Rk @ dR, p1, v1, xk.b_g, xk.b_a)
    r, _ = imu_residual(pim, xk, xk1)
    np.testing.assert_allclose(r, 0.0, atol=1e-12)
