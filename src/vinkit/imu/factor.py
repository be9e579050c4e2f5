"""IMU factor: residual of two navigation states against a preintegrated measurement (App. B).

A state is ``(R_WB, p_W, v_W, b_g, b_a)`` (:class:`ImuState`). Each block is perturbed as
``R_WB Exp(dtheta)`` (right), ``p + dp``, ``v + dv``, ``b_g + db_g``, ``b_a + db_a`` (world-frame
``dp``, ``dv``), as in CONVENTIONS.md. The residual order equals the covariance order
``[r_theta, r_bg, r_beta, r_ba, r_alpha]`` (CPI eq. 72 / 103, partition eq. 127)::

    dbg = b_g,k - bg_lin,   dba = b_a,k - ba_lin,   dR_c = dR Exp(-J_q dbg)
    r_theta = Log(dR_c^T R_k^T R_k+1)
    r_bg    = b_g,k+1 - b_g,k           r_ba = b_a,k+1 - b_a,k
    cpi1/discrete:
    r_beta  = R_k^T (v_k+1 - v_k - g_W dT)                  - (beta  + J_beta dbg  + H_beta dba)
    r_alpha = R_k^T (p_k+1 - p_k - v_k dT - g_W dT^2/2)     - (alpha + J_alpha dbg + H_alpha dba)
    cpi2 (eq. 103, dth_k = Log(R_lin^T R_k)):
    r_beta  = R_k^T (v_k+1 - v_k)            - (Delta v + J_beta dbg + H_beta dba + O_beta dth_k)
    r_alpha = R_k^T (p_k+1 - p_k - v_k dT)   - (Delta p + J_alpha dbg + H_alpha dba + O_alpha dth_k)

with ``g_W = [0, 0, -g]``. The paper's ``2 vec(q)`` of a JPL quaternion is replaced by the exact
``Log`` (same to first order; the Jacobians of App. B.1 then carry ``Jr^{-1}`` factors exactly).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from vinkit.errors import VinkitError
from vinkit.geometry import Exp, Jr, Jr_inv, Log, gravity_vector, skew
from vinkit.imu.preintegrator import PreintegratedImu

BLOCKS = ("R_k", "p_k", "v_k", "bg_k", "ba_k", "R_k1", "p_k1", "v_k1", "bg_k1", "ba_k1")
"""Keys of the Jacobian dict returned by :func:`imu_residual` (each value is 15x3)."""


class ImuState(NamedTuple):
    """Navigation state at one time: ``R_WB`` (3x3), ``p_W`` [m], ``v_W`` [m/s], biases."""

    R_WB: np.ndarray
    p_W: np.ndarray
    v_W: np.ndarray
    b_g: np.ndarray
    b_a: np.ndarray


def _state(x, name: str) -> ImuState:
    try:
        R, p, v, bg, ba = (np.asarray(b, dtype=float) for b in x)
    except (TypeError, ValueError):
        raise VinkitError(f"{name} must be (R_WB, p_W, v_W, b_g, b_a)") from None
    if R.shape != (3, 3) or any(b.shape != (3,) for b in (p, v, bg, ba)):
        raise VinkitError(f"{name} must be (R_WB 3x3, p_W, v_W, b_g, b_a 3-vectors)")
    return ImuState(R, p, v, bg, ba)


def imu_residual(
    pim: PreintegratedImu, state_k: ArrayLike, state_k1: ArrayLike, gravity: float | None = None
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Residual (15,) and its analytic Jacobians for the IMU factor between two states.

    Args:
        pim: preintegrated measurement over ``[t_k, t_k+1]``.
        state_k, state_k1: ``(R_WB, p_W, v_W, b_g, b_a)`` at ``t_k`` and ``t_k+1``.
        gravity: magnitude [m/s^2]; default ``pim.gravity``.

    Returns:
        ``(r, J)`` with ``r`` in the module's order and ``J[key]`` (15x3) the derivative of ``r``
        with respect to the perturbation of block ``key`` (see :data:`BLOCKS`; App. B.1 eq.
        129-146, B.2 eq. 147-161).
    """
    xk = _state(state_k, "state_k")
    xk1 = _state(state_k1, "state_k1")
    g_W = gravity_vector(pim.gravity if gravity is None else gravity)
    dT = pim.dt
    dbg = xk.b_g - pim.bg_lin
    dba = xk.b_a - pim.ba_lin
    phi_b = -pim.J_q @ dbg
    dR_c = pim.dR @ Exp(phi_b)
    Rk_T = xk.R_WB.T
    R_rel = Rk_T @ xk1.R_WB
    E = dR_c.T @ R_rel
    r_theta = Log(E)
    Jri = Jr_inv(r_theta)

    dv = xk1.v_W - xk.v_W
    dp = xk1.p_W - xk.p_W - xk.v_W * dT
    beta_c = pim.beta + pim.J_beta @ dbg + pim.H_beta @ dba
    alpha_c = pim.alpha + pim.J_alpha @ dbg + pim.H_alpha @ dba
    cpi2 = pim.model == "cpi2"
    if not cpi2:
        dv = dv - g_W * dT
        dp = dp - 0.5 * g_W * dT * dT
    vk = Rk_T @ dv
    pk = Rk_T @ dp
    dtheta_beta = skew(vk)
    dtheta_alpha = skew(pk)
    if cpi2:
        dth = Log(pim.R_lin.T @ xk.R_WB)
        beta_c = beta_c + pim.O_beta @ dth
        alpha_c = alpha_c + pim.O_alpha @ dth
        D = Jr_inv(dth)
        dtheta_beta = dtheta_beta - pim.O_beta @ D
        dtheta_alpha = dtheta_alpha - pim.O_alpha @ D

    r = np.concatenate([r_theta, xk1.b_g - xk.b_g, vk - beta_c, xk1.b_a - xk.b_a, pk - alpha_c])

    Z = np.zeros((3, 3))
    eye = np.eye(3)

    def col(theta=Z, bgr=Z, beta=Z, bar=Z, alpha=Z):
        return np.vstack([theta, bgr, beta, bar, alpha])

    J = {
        "R_k": col(theta=-Jri @ R_rel.T, beta=dtheta_beta, alpha=dtheta_alpha),
        "p_k": col(alpha=-Rk_T),
        "v_k": col(beta=-Rk_T, alpha=-Rk_T * dT),
        "bg_k": col(theta=Jri @ E.T @ Jr(phi_b) @ pim.J_q, bgr=-eye, beta=-pim.J_beta, alpha=-pim.J_alpha),
        "ba_k": col(bar=-eye, beta=-pim.H_beta, alpha=-pim.H_alpha),
        "R_k1": col(theta=Jri),
        "p_k1": col(alpha=Rk_T),
        "v_k1": col(beta=Rk_T),
        "bg_k1": col(bgr=eye),
        "ba_k1": col(bar=eye),
    }
    return r, J


class ImuFactor:
    """An IMU factor that re-integrates its samples when the bias estimate moves too far.

    :meth:`linearize` checks :meth:`PreintegratedImu.needs_reintegration` at the current
    ``state_k`` and, if needed, replaces :attr:`pim` by one integrated about the current biases
    (and orientation, for ``cpi2``); the first-order correction covers smaller moves.
    """

    def __init__(self, pim: PreintegratedImu):
        self.pim = pim

    @property
    def cov(self) -> np.ndarray:
        """15x15 covariance of the residual (that of the current :attr:`pim`)."""
        return self.pim.cov

    def linearize(
        self, state_k: ArrayLike, state_k1: ArrayLike
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """``imu_residual`` at the states, after re-integration when the thresholds are passed."""
        xk = _state(state_k, "state_k")
        if self.pim.needs_reintegration(xk.b_g, xk.b_a, xk.R_WB):
            self.pim = self.pim.reintegrated(xk.b_g, xk.b_a, xk.R_WB)
        return imu_residual(self.pim, xk, state_k1)
