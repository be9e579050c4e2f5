"""The bridge from ``vinkit.imu`` (our preintegration and IMU residual) to the window's factors.

The IMU factor is ours, never GTSAM's: ``vinkit.imu.imu_residual`` gives the 15-vector
``[dtheta, db_g, dbeta, db_a, dalpha]`` (CPI App. B) and its analytic Jacobians; here they are
reordered into the blocks of the GTSAM keys ``R, P, V, B = [b_g, b_a]`` of two frames.
"""

from __future__ import annotations

import numpy as np

from vinkit import imu
from vinkit.estimation.vio.factors import imu_factor
from vinkit.geometry import Exp
from vinkit.geometry.so3 import Array
from vinkit.sensors import ImuNoise


def preintegrate(t: Array, gyro: Array, accel: Array, t0: float, t1: float, model: str, bg: Array,
                 ba: Array, noise: ImuNoise, gravity: float, R_lin: Array | None = None):
    """``vinkit.imu.preintegrate`` over ``[t0, t1]`` [s] at the bias estimate ``(bg, ba)``."""
    return imu.preintegrate(t, gyro, accel, t0, t1, model, bg, ba, noise, R_lin=R_lin, gravity=gravity)


def needs_reintegration(pim, bg: Array, ba: Array, R_WB: Array) -> bool:
    """True when the bias (or, for ``cpi2``, the orientation ``R_WB`` of frame k) moved so far from
    the preintegration's linearization point that the first-order correction is not enough."""
    return bool(pim.needs_reintegration(bg, ba, R_WB))


def _blocks(J: dict, suffix: str) -> list[Array]:
    """``imu_residual``'s blocks (``vinkit.imu.BLOCKS``) of one state in key order ``R, P, V, B``;
    the two bias blocks form the 6-column ``B = [b_g, b_a]`` block."""
    return [J["R" + suffix], J["p" + suffix], J["v" + suffix],
            np.hstack([J["bg" + suffix], J["ba" + suffix]])]


def residual(pim, s0: tuple, s1: tuple, g_W: Array) -> tuple[Array, list[Array]]:
    """IMU residual of states ``(R, p, v, bg, ba)`` and its Jacobians in the factor's key order."""
    r, J = imu.imu_residual(pim, s0, s1, gravity=float(-g_W[2]))
    return r, _blocks(J, "_k") + _blocks(J, "_k1")


def factor(pim, k0: int, k1: int, g_W: Array):
    """GTSAM factor between frames ``k0`` and ``k1`` with covariance ``pim.cov``."""
    return imu_factor(k0, k1, lambda s0, s1: residual(pim, s0, s1, g_W), pim.cov)


def predict(pim, s0, g_W: Array):
    """State at the end of ``pim``: the Model-1 propagation (CPI eq. 53–54)
    ``R1 = R0 dR``, ``v1 = v0 + g dt + R0 beta``, ``p1 = p0 + v0 dt + g dt^2/2 + R0 alpha``, then two
    Gauss–Newton steps on the IMU residual itself, so that every model's own definition of
    ``alpha``/``beta`` (Model 2 folds gravity into them) is honoured."""
    from vinkit.estimation.vio.estimator import NavState

    dt = pim.dt
    R1 = s0.R @ pim.dR
    v1 = s0.v + g_W * dt + s0.R @ pim.beta
    p1 = s0.p + s0.v * dt + 0.5 * g_W * dt * dt + s0.R @ pim.alpha
    x0 = (s0.R, s0.p, s0.v, s0.bg, s0.ba)
    for _ in range(2):
        r, J = residual(pim, x0, (R1, p1, v1, s0.bg, s0.ba), g_W)
        A = np.hstack(J[4:7])  # columns dth1, p1, v1
        rows = np.r_[0:3, 6:9, 12:15]  # rows dtheta, dbeta, dalpha
        dx = -np.linalg.lstsq(A[rows], r[rows], rcond=None)[0]
        R1 = R1 @ Exp(dx[:3])
        p1 = p1 + dx[3:6]
        v1 = v1 + dx[6:9]
    return NavState(R1, p1, v1, s0.bg.copy(), s0.ba.copy())
