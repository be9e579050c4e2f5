"""Pieces both EKFs share: IMU step, bearing model, Joseph update, input screening.

The two filters of ICRA 2011 Sec. VI.C (full state ``[r, v, q]`` and observable modes
``[F, V, m_1, m_2]``) discretize the same continuous dynamics (ICRA eq. 1 and eq. 6) with the same
scheme, so that any difference between them comes from the state they estimate, not from the
integrator. Each IMU reading is held over its interval ``[t_k, t_k + dt]`` (the papers' 100 Hz
piecewise-constant inputs, ICRA Sec. VI.A; ICRA eq. 9 is the same first-order scheme):

* rotation ``R_{k+1} = R_k E`` with ``E = Exp(w dt)``, ``w = w_m - b_g``;
* specific force ``A = a_m - b_a`` taken constant in the body frame at ``t_k``, so
  ``v_{k+1} = v_k + (R_k A + g) dt`` and ``r_{k+1} = r_k + v_k dt + (R_k A + g) dt^2 / 2`` are exact
  when the world acceleration is constant over the step.

Noise: per-step gyro and accelerometer noise with covariance ``sigma^2 / dt`` (continuous
densities, ``../shared/CONVENTIONS.md``); bias random walks ``sigma_b^2 dt``.
"""

from __future__ import annotations

import warnings
from collections import Counter
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import block_diag

from vinkit.errors import VinkitError
from vinkit.geometry import Exp, Jr
from vinkit.geometry.so3 import Array

#: Bearings whose predicted depth along the optical axis is below this [m] are skipped: the
#: projection ``(F_x/F_z, F_y/F_z)`` is singular there and the feature is behind the camera.
MIN_DEPTH = 1e-3


class CovarianceError(VinkitError):
    """The filter covariance stopped being symmetric positive definite (or became non-finite)."""


class EkfInputWarning(UserWarning):
    """An IMU sample or bearing was skipped; the filter's ``rejected`` counter says how many."""


@dataclass(frozen=True)
class ImuStep:
    """Quantities of one IMU interval ``[t_k, t_k + dt]`` shared by propagation and Jacobians.

    Attributes:
        dt: interval [s].
        E: ``Exp(w dt)``, rotation of the body frame over the interval (``R_{k+1} = R_k E``).
        J: ``Jr(w dt) dt``: a rate error ``dw`` (``w_true = w - dw``, as noise and bias enter the
            gyro reading) changes the increment to ``E Exp(-J dw)``.
        a: bias-corrected specific force [m/s^2] in the body frame at ``t_k``.
    """

    dt: float
    E: Array
    J: Array
    a: Array


def imu_step(
    dt: float, gyro: Array, accel: Array, bg: Array | None = None, ba: Array | None = None
) -> ImuStep:
    """Rotation increment and specific force of one interval (biases subtracted when given)."""
    w = gyro if bg is None else gyro - bg
    a = accel if ba is None else accel - ba
    phi = w * dt
    return ImuStep(dt=dt, E=Exp(phi), J=Jr(phi) * dt, a=a)


def check_imu_sample(dt: float, *vectors: Array) -> bool:
    """True when ``dt > 0`` and every vector is finite (callers skip and count the sample otherwise)."""
    return bool(dt > 0.0 and np.isfinite(dt) and all(np.all(np.isfinite(v)) for v in vectors))


def projection_jacobian(F: Array) -> tuple[Array, Array]:
    """Normalized coordinates ``y = (F_x/F_z, F_y/F_z)`` (ICRA eq. 7) and ``dy/dF`` (2x3)."""
    inv_z = 1.0 / F[2]
    y = F[:2] * inv_z
    H = inv_z * np.array([[1.0, 0.0, -y[0]], [0.0, 1.0, -y[1]]])
    return y, H


def bearing_noise_cov(y: Array, sigma_rad: float) -> Array:
    """2x2 covariance of normalized coordinates from a bearing-angle noise ``sigma_rad`` [rad].

    The papers perturb the two bearing angles ``atan(y_i)`` with independent noise (ICRA Sec. VI.A,
    FnT Sec. 3.3.2); to first order ``dy_i = (1 + y_i^2) d(angle_i)``.
    """
    d = (1.0 + y * y) * sigma_rad
    return np.diag(d * d)


def screen_observations(ids: ArrayLike, obs: ArrayLike, source: str) -> tuple[Array, Array, Array]:
    """Feature ids (K,), observations and a finite-row mask, with shape checks.

    ``obs`` is (K, 2) normalized pinhole coordinates ``(x/z, y/z)`` (ICRA eq. 7) or (K, 3) bearing
    vectors of a spherical bearing sensor (the unit vector ``F/|F|`` of ICRA Sec. II; any length,
    normalized here). Shape errors raise :class:`VinkitError` naming ``source``.
    """
    ids = np.atleast_1d(np.asarray(ids)).astype(int)
    obs = np.asarray(obs, dtype=float)
    if obs.ndim == 1:
        obs = obs[None, :]
    if obs.ndim != 2 or obs.shape[1] not in (2, 3) or obs.shape[0] != ids.shape[0]:
        raise VinkitError(
            f"expected {ids.shape[0]} observations of shape (K, 2) normalized coordinates or "
            f"(K, 3) bearing vectors, got shape {obs.shape}",
            source=source,
        )
    finite = np.all(np.isfinite(obs), axis=1)
    if obs.shape[1] == 3:
        norm = np.linalg.norm(np.where(finite[:, None], obs, 0.0), axis=1)
        finite &= norm > 0.0
        obs = obs / np.where(finite, norm, 1.0)[:, None]
    return ids, obs, finite


def tangent_basis(u: Array) -> Array:
    """3x2 orthonormal basis of the plane orthogonal to the unit vector ``u``."""
    a = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    b1 = np.cross(u, a)
    b1 /= np.linalg.norm(b1)
    return np.column_stack([b1, np.cross(u, b1)])


class Screening:
    """Counts skipped inputs by reason and warns once per reason (``EkfInputWarning``)."""

    def __init__(self, owner: str):
        self.owner = owner
        self.counts: Counter[str] = Counter()

    def skip(self, reason: str, detail: str) -> None:
        """Record one skipped input; the first of each reason also raises a warning."""
        self.counts[reason] += 1
        if self.counts[reason] == 1:
            warnings.warn(
                f"{self.owner}: skipped {detail} ({reason}); further ones are only counted in "
                f"`.rejected['{reason}']`",
                EkfInputWarning,
                stacklevel=3,
            )


def check_covariance(P: Array, where: str, full: bool = True) -> Array:
    """Symmetrize ``P`` and verify it is finite and positive definite, else raise ``CovarianceError``.

    ``full=False`` (after propagations, which keep ``P`` positive definite up to round-off) only
    checks finiteness and a positive diagonal; the Cholesky test runs at initialization and after
    every update, where a loss of definiteness would show.
    """
    P = 0.5 * (P + P.T)
    if not np.all(np.isfinite(P)):
        raise CovarianceError(f"covariance became non-finite {where}")
    if not full:
        if np.min(np.diag(P)) <= 0.0:
            raise CovarianceError(f"covariance stopped being positive definite {where} (diagonal <= 0)")
        return P
    try:
        np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        eig = float(np.linalg.eigvalsh(P).min())
        raise CovarianceError(
            f"covariance stopped being positive definite {where} (smallest eigenvalue {eig:.3e})"
        ) from None
    return P


def joseph_update(P: Array, H: Array, Rm: Array, r: Array) -> tuple[Array, Array, float]:
    """EKF update in Joseph form: error-state correction ``dx``, new ``P`` and innovation NIS."""
    S = H @ P @ H.T + Rm
    PHt = P @ H.T
    try:
        K = np.linalg.solve(S, PHt.T).T
        nis = float(r @ np.linalg.solve(S, r))
    except np.linalg.LinAlgError:
        raise CovarianceError("innovation covariance is singular") from None
    IKH = np.eye(P.shape[0]) - K @ H
    return K @ r, IKH @ P @ IKH.T + K @ Rm @ K.T, nis


def nees(dx: Array, P: Array) -> float:
    """Normalized estimation error squared ``dx^T P^{-1} dx`` (chi-square with ``len(dx)`` dof)."""
    return float(dx @ np.linalg.solve(P, dx))


def _pinhole_row(F: Array, y_meas: Array, sigma: float) -> tuple[Array, Array, Array] | None:
    """Residual, ``dr/dF`` and covariance of a normalized-coordinate bearing (None if behind)."""
    if F[2] < MIN_DEPTH:
        return None
    y, Hy = projection_jacobian(F)
    return y_meas - y, Hy, bearing_noise_cov(y_meas, sigma)


def _sphere_row(F: Array, mu_meas: Array, sigma: float) -> tuple[Array, Array, Array] | None:
    """Tangent-plane residual ``B^T mu_meas`` at the predicted ``mu = F/|F|`` (None if opposite)."""
    d = float(np.linalg.norm(F))
    mu = F / d
    if d < MIN_DEPTH or mu @ mu_meas <= 0.0:
        return None
    B = tangent_basis(mu)
    return B.T @ mu_meas, B.T / d, sigma * sigma * np.eye(2)


def fuse_bearings(ekf, ids: ArrayLike, obs: ArrayLike, sigma_rad: float) -> int:
    """Stacked bearing update shared by both filters.

    Pinhole observations (K, 2) use ICRA eq. 7 with the bearing-angle noise mapped to normalized
    coordinates; bearing vectors (K, 3) use the tangent-plane residual of the unit vector (noise
    ``sigma_rad`` per axis). ``ekf`` provides ``measurement(i) -> (F_i, dF_i/d dx)``,
    ``_correct(dx)``, ``P``, ``t``, ``n_features`` and ``_screen`` (where skips are counted):
    non-finite rows (``'nan'``), unknown ids, features predicted behind the pinhole camera or
    opposite to the measured bearing (``'behind_camera'``), and frames with nothing usable
    (``'no_features'``).
    """
    ids, obs, valid = screen_observations(ids, obs, source="update(obs)")
    if not (np.isfinite(sigma_rad) and sigma_rad > 0.0):
        raise VinkitError(
            f"bearing noise must be a positive number of radians, got {sigma_rad!r}",
            source="sigma_rad",
        )
    screen = ekf._screen
    row_model = _sphere_row if obs.shape[1] == 3 else _pinhole_row
    rows, res, covs = [], [], []
    for i, o, ok in zip(ids, obs, valid, strict=True):
        if not ok:
            screen.skip("nan", f"non-finite bearing of feature {i} at t={ekf.t:.3f}s")
            continue
        if not 0 <= i < ekf.n_features:
            screen.skip("unknown_feature", f"bearing of unknown feature id {i}")
            continue
        F, dF = ekf.measurement(int(i))
        row = row_model(F, o, sigma_rad)
        if row is None:
            screen.skip("behind_camera", f"feature {i} predicted behind the camera at t={ekf.t:.3f}s")
            continue
        res.append(row[0])
        rows.append(row[1] @ dF)
        covs.append(row[2])
    if not rows:
        screen.skip("no_features", f"camera frame at t={ekf.t:.3f}s with no usable bearing")
        return 0
    dx, P, _ = joseph_update(ekf.P, np.vstack(rows), block_diag(*covs), np.concatenate(res))
    ekf.P = check_covariance(P, f"after the camera update at t={ekf.t:.3f}s")
    ekf._correct(dx)
    return len(rows)
