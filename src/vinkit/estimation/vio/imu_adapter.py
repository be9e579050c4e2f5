"""The bridge from ``vinkit.imu`` (our preintegration and IMU residual) to the window's factors.

The IMU factor is ours, never GTSAM's. The window's solver evaluates it with the compiled
:func:`vinkit.imu.factor_kernel.imu_factor_kernel` on :func:`packed` measurements; the GTSAM
reference path (:func:`factor`) wraps ``vinkit.imu.imu_residual`` (the 15-vector
``[dtheta, db_g, dbeta, db_a, dalpha]`` of CPI App. B and its analytic Jacobians), reordered into
the blocks of the GTSAM keys ``R, P, V, B = [b_g, b_a]`` of two frames.
"""

from __future__ import annotations

import numpy as np

from vinkit import imu
from vinkit.estimation.vio.factors import imu_factor
from vinkit.estimation.vio.window import NavState
from vinkit.geometry import Exp
from vinkit.geometry.so3 import Array
from vinkit.imu.factor_kernel import imu_factor_kernel, pack
from vinkit.sensors import ImuNoise


def preintegrate(t: Array, gyro: Array, accel: Array, t0: float, t1: float, model: str, bg: Array,
                 ba: Array, noise: ImuNoise, gravity: float, R_lin: Array | None = None,
                 sampling: str = "hold"):
    """``vinkit.imu.preintegrate`` over ``[t0, t1]`` [s] at the bias estimate ``(bg, ba)``."""
    return imu.preintegrate(t, gyro, accel, t0, t1, model, bg, ba, noise, R_lin=R_lin, gravity=gravity,
                            sampling=sampling)


def packed(pim, g_W: Array) -> np.ndarray:
    """``pim`` packed for the compiled factor (:func:`vinkit.imu.factor_kernel.pack`)."""
    return pack(pim, float(-g_W[2]))


def needs_reintegration(pim, bg: Array, ba: Array, R_WB: Array) -> bool:
    """True when the bias (or, for ``cpi2``, the orientation ``R_WB`` of frame k) moved so far from
    the preintegration's linearization point that the first-order correction is not enough."""
    return pim.exceeds_linearization(bg, ba, R_WB)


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


def predict(pim, s0: NavState, g_W: Array, packed_pim: np.ndarray | None = None) -> NavState:
    """State at the end of ``pim``: the Model-1 propagation (CPI eq. 53–54)
    ``R1 = R0 dR``, ``v1 = v0 + g dt + R0 beta``, ``p1 = p0 + v0 dt + g dt^2/2 + R0 alpha``, then two
    Gauss–Newton steps on the IMU residual itself, so that every model's own definition of
    ``alpha``/``beta`` (Model 2 folds gravity into them) is honoured."""
    pk = packed(pim, g_W) if packed_pim is None else packed_pim
    dt = pim.dt
    R1 = s0.R @ pim.dR
    v1 = s0.v + g_W * dt + s0.R @ pim.beta
    p1 = s0.p + s0.v * dt + 0.5 * g_W * dt * dt + s0.R @ pim.alpha
    b0 = np.concatenate([s0.bg, s0.ba])
    # Least squares on all 15 whitened rows: the bias rows are zero (b1 = b0), so the minimum is
    # the exact zero of the rotation, velocity and position rows.
    for _ in range(2):
        r, J = imu_factor_kernel(pk, s0.R, s0.p, s0.v, b0, R1, p1, v1, b0, True)
        A = J[:, 15:24]  # columns dth1, p1, v1
        dx = -np.linalg.lstsq(A, r, rcond=None)[0]
        R1 = R1 @ Exp(dx[:3])
        p1 = p1 + dx[3:6]
        v1 = v1 + dx[6:9]
    return NavState(R1, p1, v1, s0.bg.copy(), s0.ba.copy())
