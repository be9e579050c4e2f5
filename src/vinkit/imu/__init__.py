"""IMU preintegration: CPI Model 1, Model 2 (Eckenhoff et al., IJRR) and the discrete baseline.

Public API::

    pim = preintegrate(t, gyro, accel, t0, t1, model="cpi1" | "cpi2" | "discrete",
                       bg=..., ba=..., noise=EUROC_IMU_NOISE, R_lin=None, gravity=9.81,
                       sampling="hold" | "linear")
    pim.dR, pim.alpha, pim.beta, pim.cov (15x15, [dtheta, db_g, dbeta, db_a, dalpha]),
    pim.J_q, pim.J_alpha, pim.J_beta, pim.H_alpha, pim.H_beta, pim.O_alpha, pim.O_beta
    pim.corrected(bg, ba[, R_WB]) -> (dR, alpha, beta);  pim.needs_reintegration(bg, ba[, R_WB])
    Preintegrator(model, bg, ba, noise, R_lin, gravity).integrate(dt, w_m, a_m); .result()
    r, J = imu_residual(pim, state_k, state_k1)      # states (R_WB, p_W, v_W, b_g, b_a)
    ImuFactor(pim).linearize(state_k, state_k1)      # with automatic re-integration

Frames and signs follow ``../shared/CONVENTIONS.md``: ``dR = R_{k,k+1}``, right perturbations,
``g_W = [0, 0, -g]``. Modules: :mod:`~vinkit.imu.closed_form` (the integrals of eq. 62-63),
:mod:`~vinkit.imu.model1`, :mod:`~vinkit.imu.model2`, :mod:`~vinkit.imu.discrete` (per-interval
kernels), :mod:`~vinkit.imu.kernel` (the loop and block-sparse covariance propagation),
:mod:`~vinkit.imu.layout` (the kernels' workspace slots), :mod:`~vinkit.imu.preintegrator`
(front end), :mod:`~vinkit.imu.factor` (residuals and Jacobians, App. B).

:mod:`~vinkit.imu.factor_kernel` is the IMU factor as a compiled kernel on packed measurements
(what the VIO's native solver evaluates).

The kernels are compiled by numba on first use (then cached in ``__pycache__``; ``vinkit compile``
compiles them all once).
Numba's cache does not track callees in other modules: after editing a kernel module, delete
``src/vinkit/imu/__pycache__``.
"""

from vinkit.imu.factor import BLOCKS, ImuFactor, ImuState, imu_residual
from vinkit.imu.preintegrator import (
    REINTEGRATE_BA,
    REINTEGRATE_BG,
    REINTEGRATE_THETA,
    PreintegratedImu,
    Preintegrator,
    preintegrate,
    window_segments,
    window_slice,
)

MODELS = ("cpi1", "cpi2", "discrete")

__all__ = [
    "BLOCKS",
    "MODELS",
    "REINTEGRATE_BA",
    "REINTEGRATE_BG",
    "REINTEGRATE_THETA",
    "ImuFactor",
    "ImuState",
    "PreintegratedImu",
    "Preintegrator",
    "imu_residual",
    "preintegrate",
    "window_segments",
    "window_slice",
]
