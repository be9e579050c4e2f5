"""The relative-pose factor of the loosely-coupled direct VINS (CPI eq. 125, App. D).

A direct alignment (:mod:`vinkit.vision.direct.alignment`) measures the pose of the query IMU
frame ``j`` in the keyframe IMU frame ``k``, ``(R_kj_m, p_kj_m)``, with covariance ``Sigma_i`` of
``[dtheta, dp]`` (eq. 123-124: ``R_kj = R_kj_m Exp(dtheta)``, ``p_kj = p_kj_m + dp`` in frame k).

Residual, in vinkit's conventions (``R_Wk`` body to world, right perturbations)::

    e_theta = Log(R_kj_m^T R_Wk^T R_Wj)          e_p = R_Wk^T (p_Wj - p_Wk) - p_kj_m

Eq. 125 writes it with JPL quaternions, ``2 vec(q_jG (x) q_kG^-1 (x) q_jk_m^-1)``; that quaternion
is the rotation ``R_Gj^T R_Gk R_kj_m = Exp(-e_theta)`` with JPL's sign, so the paper's ``e_theta``
equals ``Log(R_kj_m^T R_Wk^T R_Wj)`` to first order (``2 vec`` instead of ``Log``: the same
linearization at the solution); its position row is eq. 125's second row unchanged.

Jacobians (App. D, eq. 180-182, in the right-perturbation form): with ``R_kj = R_Wk^T R_Wj``,
``d e_theta / d theta_j = Jr^-1(e_theta)``, ``d e_theta / d theta_k = -Jr^-1(e_theta) R_kj^T``,
``d e_p / d theta_k = [R_Wk^T (p_Wj - p_Wk)]_x``, ``d e_p / d p_Wj = R_Wk^T`` (eq. 181),
``d e_p / d p_Wk = -R_Wk^T`` (eq. 182).

:func:`relative_pose_factor` wraps it as a ``gtsam.CustomFactor`` on two ``Pose3`` keys (GTSAM's
tangent ``[omega, u]``, ``p + R u``, so ``d e / d u = d e / d p R``), beside the CPI factors of
:func:`vinkit.gtsam.cpi_factor`.
"""

from __future__ import annotations

import gtsam
import numpy as np

from vinkit.geometry.so3 import Array, Jr_inv, Log, skew


def relative_pose_residual(R_Wk: Array, p_Wk: Array, R_Wj: Array, p_Wj: Array, R_kj_m: Array, p_kj_m: Array
                           ) -> tuple[Array, dict[str, Array]]:
    """Residual (6,) ``[e_theta, e_p]`` of eq. 125 and its Jacobians (App. D), module docstring.

    Args:
        R_Wk, p_Wk: keyframe IMU pose (body to world) [-, m].
        R_Wj, p_Wj: query IMU pose [-, m].
        R_kj_m, p_kj_m: measured pose of j in k [-, m].

    Returns:
        ``(e, J)`` with ``J["theta_k"]``, ``J["p_k"]``, ``J["theta_j"]``, ``J["p_j"]`` (6x3 each):
        derivatives for ``R_W* Exp(dtheta)`` and additive world positions.
    """
    R_kj = R_Wk.T @ R_Wj
    dp = R_Wk.T @ (p_Wj - p_Wk)
    e_th = Log(R_kj_m.T @ R_kj)
    Ji = Jr_inv(e_th)
    Z = np.zeros((3, 3))
    J = {"theta_k": np.vstack([-Ji @ R_kj.T, skew(dp)]), "p_k": np.vstack([Z, -R_Wk.T]),
         "theta_j": np.vstack([Ji, Z]), "p_j": np.vstack([Z, R_Wk.T])}
    return np.r_[e_th, dp - p_kj_m], J


def relative_pose_factor(key_k: int, key_j: int, R_kj_m: Array, p_kj_m: Array, cov: Array,
                         robust_k: float | None = None, key_c: int | None = None) -> gtsam.CustomFactor:
    """``gtsam.CustomFactor`` of eq. 125 between ``Pose3`` keys ``key_k`` (keyframe) and ``key_j``.

    Args:
        key_k, key_j: GTSAM keys of the two IMU poses.
        R_kj_m, p_kj_m: measured relative pose [-, m].
        cov: 6x6 covariance ``Sigma_i`` of ``[dtheta, dp]`` (eq. 124).
        robust_k: Huber threshold (in sigmas) on the whitened residual, or None (Gaussian).
        key_c: key of the keyframe's ``Vector6`` error ``c_k`` [rad, m] (the part of the
            measurement error that every alignment against keyframe k shares), or None. With it the
            residual is ``e + c_k`` (``d/dc_k = I``) and ``cov`` is the rest of the error.
    """
    R_m, p_m = np.array(R_kj_m, float), np.array(p_kj_m, float)
    noise = gtsam.noiseModel.Gaussian.Covariance(np.ascontiguousarray(0.5 * (cov + cov.T)))
    if robust_k is not None:
        noise = gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.Huber.Create(robust_k), noise)

    def error(this: gtsam.CustomFactor, values: gtsam.Values, H):
        Tk, Tj = values.atPose3(key_k), values.atPose3(key_j)
        Rk, Rj = Tk.rotation().matrix(), Tj.rotation().matrix()
        e, J = relative_pose_residual(Rk, Tk.translation(), Rj, Tj.translation(), R_m, p_m)
        if H is not None:
            H[0] = np.ascontiguousarray(np.hstack([J["theta_k"], J["p_k"] @ Rk]))
            H[1] = np.ascontiguousarray(np.hstack([J["theta_j"], J["p_j"] @ Rj]))
            if key_c is not None:
                H[2] = np.eye(6)
        return e + values.atVector(key_c) if key_c is not None else e

    keys = [key_k, key_j] if key_c is None else [key_k, key_j, key_c]
    return gtsam.CustomFactor(noise, keys, error)
