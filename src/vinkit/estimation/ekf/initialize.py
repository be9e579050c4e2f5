"""Start either EKF from the closed-form VI-SfM solution (ICRA Sec. IV, FnT Sec. 3.1, 3.4).

The closed form (:class:`vinkit.init.ClosedFormSolver`) gives, in the body frame at the first image
``T_in``: gravity ``G``, velocity ``V``, the features ``F^i`` and the covariance of
``[G, V, F^1..F^N, (b_g), (b_a)]`` (``vinkit.init.ClosedFormResult.covariance``; the bias blocks
are dropped: the filters start with zero biases, FnT Sec. 3.4, with their own prior).

* Observable-mode EKF: ``S = [F^i, V, m_1, m_2]`` with ``z = -G/|G|`` (ICRA eq. 17 via the chart).
* Full-state EKF, FnT Sec. 3.4 frame: origin at feature 1, ``z`` up, feature 2 in the ``xz``
  plane; ``r = -R F^1``, ``v = R V``, ``p = R (F^2 - F^1)``, further features ``r + R F^i``.
  With one feature (ICRA) the yaw is unobservable and is set to the value given (default 0, the
  "zero yaw" of ICRA App. A) with a small prior std.

The covariance of the full state is ``J C J^T`` with ``J`` from central differences of that
(smooth, closed-form) map on the manifold; exact data give a zero closed-form covariance, so a
small floor ``floor_std`` keeps ``P0`` positive definite.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vinkit.errors import VinkitError
from vinkit.estimation.ekf._common import tangent_basis
from vinkit.estimation.ekf.full import FullState, FullStateEkf
from vinkit.estimation.ekf.modes import M_CHART, NORTH_CHART, SOUTH_CHART, Chart, ObservableModes
from vinkit.geometry import Exp
from vinkit.geometry.so3 import Array
from vinkit.sensors import ZERO_IMU_NOISE


@dataclass
class ObservableStart:
    """Initial estimate of :class:`ObservableModeEkf`: pass ``modes``, ``P0`` and ``P0_chart``."""

    modes: ObservableModes
    P0: Array
    P0_chart: str


@dataclass
class FullStart:
    """Initial estimate of :class:`FullStateEkf`: pass ``x0`` and ``P0``."""

    x0: FullState
    P0: Array


def _closed_form_parts(result) -> tuple[Array, Array, Array, Array]:
    """``G``, ``V``, features ``F`` (N, 3) and the covariance of ``[G, V, F^1..F^N]``."""
    F = np.atleast_2d(np.asarray(result.features, dtype=float))
    m = 6 + 3 * F.shape[0]
    C = np.asarray(result.covariance, dtype=float)
    if C.ndim != 2 or C.shape[0] < m or C.shape[0] != C.shape[1] or not np.all(np.isfinite(C[:m, :m])):
        raise VinkitError(
            "the closed-form covariance of [G, V, features] is missing or not finite (no redundant "
            "equations: use more images)", source="result.covariance"
        )
    return np.asarray(result.G, float), np.asarray(result.V, float), F, C[:m, :m]


def _best_chart(z: Array, m_enter: float = 0.05) -> Chart:
    if M_CHART.conditioning(z) >= m_enter:
        return M_CHART
    return SOUTH_CHART if z[2] >= 0.0 else NORTH_CHART


def observable_start_from_closed_form(result, floor_std: float = 1e-4) -> ObservableStart:
    """Initial mean and covariance of the observable-mode EKF from a ``ClosedFormResult``.

    Args:
        result: closed-form solution at the first image (``G``, ``V``, ``features``, ``covariance``).
        floor_std: minimal standard deviation added on every state entry (units of the entry).
    """
    G, V, F, C = _closed_form_parts(result)
    n = len(F)
    z = -G / np.linalg.norm(G)
    chart = _best_chart(z)
    J = np.zeros((3 * n + 5, 6 + 3 * n))
    J[: 3 * n, 6:] = np.eye(3 * n)
    J[3 * n : 3 * n + 3, 3:6] = np.eye(3)
    _, ds_dz = chart.from_z(z)
    J[3 * n + 3 :, 0:3] = ds_dz @ (-(np.eye(3) - np.outer(z, z)) / np.linalg.norm(G))
    P0 = J @ C @ J.T + floor_std**2 * np.eye(3 * n + 5)
    return ObservableStart(ObservableModes(F=F, V=V, z=z), P0, chart.name)


def full_state_from_local(G: Array, V: Array, F: Array, yaw: float = 0.0) -> FullState:
    """Full state in the feature-fixed frame from body-frame ``G``, ``V`` and features ``F`` (N, 3)."""
    z = -G / np.linalg.norm(G)
    if len(F) >= 2:
        d = F[1] - F[0]
        x = d - (d @ z) * z
        if np.linalg.norm(x) < 1e-9:
            raise VinkitError("features 1 and 2 lie on the same vertical: the frame of FnT Sec. 3.4 is undefined")
        x /= np.linalg.norm(x)
        R = np.vstack([x, np.cross(z, x), z])
    else:
        a = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = a - (a @ z) * z
        x /= np.linalg.norm(x)
        R0 = np.vstack([x, np.cross(z, x), z])  # some yaw; reset it to the requested one
        heading = np.arctan2(R0[1, 0], R0[0, 0])
        R = Exp([0.0, 0.0, yaw - heading]) @ R0
    r = -R @ F[0]
    feats = F @ R.T + r
    feats[0] = 0.0
    if len(F) >= 2:
        feats[1, 1] = 0.0
    return FullState(r=r, v=R @ V, R=R, features=feats)


def full_start_from_closed_form(
    result,
    *,
    estimate_bias: bool = False,
    sigma_ba: float = 0.01,
    sigma_bg: float = 1e-3,
    yaw: float = 0.0,
    sigma_yaw: float = 1e-3,
    floor_std: float = 1e-4,
    step: float = 1e-6,
) -> FullStart:
    """Initial mean and covariance of the full-state EKF from a ``ClosedFormResult``.

    Args:
        result: closed-form solution at the first image.
        estimate_bias: the filter estimates ``A_bias, W_bias`` (they start at zero).
        sigma_ba, sigma_bg: prior std of the biases [m/s^2], [rad/s].
        yaw: yaw [rad] of the single-feature frame (ignored with two or more features).
        sigma_yaw: prior std [rad] of that unobservable yaw (one feature only).
        floor_std: minimal std on every entry; step: finite-difference step.
    """
    G, V, F, C = _closed_form_parts(result)
    n = len(F)
    x0 = full_state_from_local(G, V, F, yaw)
    template = FullStateEkf(x0, np.eye(9 + 2 * (n >= 2) + 6 * estimate_bias + 3 * max(n - 2, 0)),
                            ZERO_IMU_NOISE, estimate_bias=estimate_bias)
    u0 = np.concatenate([G, V, F.ravel()])
    J = np.zeros((template.dim, len(u0)))
    for k in range(len(u0)):
        e = np.zeros(len(u0))
        e[k] = step
        xs = [full_state_from_local(u[0:3], u[3:6], u[6:].reshape(n, 3), yaw) for u in (u0 + e, u0 - e)]
        J[:, k] = (template.error(xs[0], x0) - template.error(xs[1], x0)) / (2 * step)
    P0 = J @ C @ J.T
    if n == 1:
        P0[6:9, 6:9] += sigma_yaw**2 * np.outer(x0.R[2], x0.R[2])  # yaw about world z, in body axes
    if estimate_bias:
        P0[template._ba, template._ba] += sigma_ba**2 * np.eye(3)
        P0[template._bg, template._bg] += sigma_bg**2 * np.eye(3)
    return FullStart(x0, P0 + floor_std**2 * np.eye(template.dim))


def tilt_covariance(z: Array, sigma_tilt: float, chart: Chart) -> Array:
    """2x2 covariance, in ``chart``, of an isotropic tilt error ``sigma_tilt`` [rad] of ``z``."""
    _, ds_dz = chart.from_z(z)
    A = ds_dz @ tangent_basis(z)
    return sigma_tilt**2 * (A @ A.T)


def observable_prior(modes: ObservableModes, sigma_F: Array, sigma_V: float, sigma_tilt: float) -> ObservableStart:
    """A diagonal-in-physics prior for the observable-mode EKF around ``modes``.

    ``sigma_F`` (N,) std per axis of each feature [m], ``sigma_V`` [m/s], ``sigma_tilt`` [rad]
    (isotropic, expressed in the best-conditioned chart of ``modes.z``).
    """
    n = len(np.atleast_2d(modes.F))
    chart = _best_chart(np.asarray(modes.z, dtype=float))
    P = np.zeros((3 * n + 5, 3 * n + 5))
    P[: 3 * n, : 3 * n] = np.diag(np.repeat(np.asarray(sigma_F, dtype=float) ** 2, 3))
    P[3 * n : 3 * n + 3, 3 * n : 3 * n + 3] = sigma_V**2 * np.eye(3)
    P[3 * n + 3 :, 3 * n + 3 :] = tilt_covariance(modes.z, sigma_tilt, chart)
    return ObservableStart(modes, P, chart.name)


def full_prior(x: FullState, sigma_r: float, sigma_v: float, sigma_tilt: float, sigma_yaw: float,
               sigma_f: float = 0.0) -> FullStart:
    """A prior for the (unbiased) full-state EKF around ``x``.

    Position and velocity std per axis [m], [m/s]; tilt (about the world's horizontal axes) and
    yaw (about its vertical) std [rad], mapped to the body-frame right perturbation
    ``dtheta = R^T dtheta_W``; ``sigma_f`` [m] per estimated feature coordinate (``p_x, p_z``,
    ``f_3..``).
    """
    n = len(x.features)
    dim = 9 + 2 * (n >= 2) + 3 * max(n - 2, 0)
    P = sigma_f**2 * np.eye(dim)
    P[0:3, 0:3] = sigma_r**2 * np.eye(3)
    P[3:6, 3:6] = sigma_v**2 * np.eye(3)
    P[6:9, 6:9] = x.R.T @ np.diag([sigma_tilt**2, sigma_tilt**2, sigma_yaw**2]) @ x.R
    return FullStart(x.copy(), P)


__all__ = [
    "FullStart",
    "ObservableStart",
    "full_prior",
    "full_start_from_closed_form",
    "full_state_from_local",
    "observable_prior",
    "observable_start_from_closed_form",
    "tilt_covariance",
]
