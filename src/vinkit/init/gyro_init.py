"""Gyroscope-bias initialisation from vision-only relative rotations (beyond the papers).

The closed form is badly hurt by a gyro bias (EuRoC's ADIS16448 has ~0.08 rad/s about one axis,
4.6 deg/s of attitude error), and a bearing refinement started from such a closed form can settle
in a wrong minimum. The relative rotations between the first image and the later ones follow from
the bearings alone (essential matrix, OpenCV's five-point RANSAC + ``recoverPose``); comparing them
with the preintegrated ``R_0j(b_g) = R_0j Exp(J_R d)`` (CPI eq. 75) gives ``d`` by Gauss-Newton on

    r_j(d) = Log(Exp(J_R d)^T R_0j^T R_vis,j),   dr_j/dd ~ -J_R,j.

The camera rotation is mapped to the body with the extrinsics: ``R_vis = R_BC R_{C_0 C_j} R_BC^T``.
"""

from __future__ import annotations

import numpy as np

from vinkit.geometry import Exp, Log
from vinkit.geometry.so3 import Array
from vinkit.init.system import ImuTerms


def vision_rotations(mu: Array, T_BS: Array, min_features: int = 8) -> dict[int, Array]:
    """``{j: R_{B_0 B_j}}`` from unit bearings (n_i, N_f, 3) for the images where OpenCV finds one."""
    import cv2

    n_i, n_f = mu.shape[:2]
    if n_f < min_features:
        return {}
    R_BC = T_BS[:3, :3]
    front = mu[..., 2] > 0.05  # the essential-matrix solvers take normalised image points
    out = {}
    for j in range(1, n_i):
        ok = front[0] & front[j]
        if ok.sum() < min_features:
            continue
        p0 = np.ascontiguousarray(mu[0, ok, :2] / mu[0, ok, 2:])
        pj = np.ascontiguousarray(mu[j, ok, :2] / mu[j, ok, 2:])
        if np.max(np.linalg.norm(pj - p0, axis=1)) < 1e-4:
            continue  # no motion at all: nothing to learn
        E, mask = cv2.findEssentialMat(p0, pj, np.eye(3), method=cv2.RANSAC, prob=0.999, threshold=3e-3)
        if E is None or E.shape != (3, 3):
            continue
        _, R, _, _ = cv2.recoverPose(E, p0, pj, np.eye(3), mask=mask)
        # recoverPose: x_j = R x_0 + t, i.e. R = R_{C_j C_0}.
        out[j] = R_BC @ R.T @ R_BC.T
    return out


def gyro_bias_from_rotations(terms: ImuTerms, R_vis: dict[int, Array], iterations: int = 5) -> Array | None:
    """Gyro-bias correction ``d`` [rad/s] (relative to ``terms.bg``), or None without data."""
    if len(R_vis) < 1 or terms.J_R is None:
        return None
    d = np.zeros(3)
    for _ in range(iterations):
        r = [Log((terms.R[j] @ Exp(terms.J_R[j] @ d)).T @ Rv) for j, Rv in R_vis.items()]
        J = [terms.J_R[j] for j in R_vis]
        step, *_ = np.linalg.lstsq(np.vstack(J), np.concatenate(r), rcond=None)
        d = d + step
        if np.linalg.norm(step) < 1e-9:
            break
    return d
