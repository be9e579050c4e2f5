"""Cramer-Rao lower bounds of the closed-form VI-SfM unknowns for the papers' protocols.

The question this answers: *what is the best accuracy any unbiased estimator can reach* on one
trial of FnT Sec. 3.3 / ICRA Sec. VI, given only bearings with the stated angular noise? We make
the problem as easy as possible -- the IMU is exact (no noise, no bias, so ``R_0j`` and
``alpha_j`` of FnT eq. 3.5 are known) and the camera-IMU transform is exact -- so the bound is a
lower bound for the paper's harder problem too (more noise can only remove information).

Unknowns ``theta = [dG (2, tangent of |G| = g), V (3), F^i (3 N_f)]`` in ``B_0``; measurements
the unit bearings ``mu_j^i`` with isotropic angular noise ``sigma`` [rad] on their tangent plane,
so the Fisher information is ``J^T J / sigma^2`` with ``J`` the Jacobian of the bearing model of
:mod:`vinkit.init.refine` (chordal residual; its radial row is zero). Errors of derived
quantities ``q(theta)`` have variance ``grad q^T I^-1 grad q`` (delta method); the mean absolute
error of a Gaussian is ``sigma sqrt(2 / pi)``, which is what FnT Table 3.2 averages.
:func:`vinkit.studies.closed_form_bounds.protocol_bound` evaluates it on the papers' protocols.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vinkit.geometry.so3 import Array
from vinkit.init.closed_form import roll_pitch_from_gravity
from vinkit.init.refine import bearing_jacobian, bearing_residual
from vinkit.init.system import ImuTerms, tangent_basis

_MEAN_ABS = float(np.sqrt(2.0 / np.pi))


@dataclass(frozen=True)
class Bound:
    """Lower bounds of one problem: standard deviations and expected absolute errors.

    Attributes:
        cov: Cramer-Rao covariance of ``[dG (2), V, F (3 N_f), (b_a (3))]`` [m/s^2 on the tangent
            plane of ``G``, m/s, m, m/s^2].
        E_v: expected ``|V_hat - V|`` [m/s] (mean norm of the Gaussian, by 4000 fixed draws).
        E_tilt_deg: expected angle between the estimated and true gravity directions [deg].
        E_scale_pct: expected ``100 |s - 1|`` with ``s`` the least-squares range ratio [%].
        E_roll_deg, E_pitch_deg: expected absolute roll / pitch errors [deg].
    """

    cov: Array
    E_v: float
    E_tilt_deg: float
    E_scale_pct: float
    E_roll_deg: float
    E_pitch_deg: float

    def as_dict(self) -> dict:
        return {"E_v": self.E_v, "E_tilt_deg": self.E_tilt_deg, "E_scale_pct": self.E_scale_pct,
                "E_roll_deg": self.E_roll_deg, "E_pitch_deg": self.E_pitch_deg}


def mean_norm(cov: Array) -> float:
    """``E |x|`` for ``x ~ N(0, cov)``, by 4000 fixed draws (no closed form beyond 1-D)."""
    w, U = np.linalg.eigh(cov)
    L = U * np.sqrt(np.clip(w, 0.0, None))
    draws = np.random.default_rng(0).standard_normal((4000, len(cov))) @ L.T
    return float(np.mean(np.linalg.norm(draws, axis=1)))


def _theta_to_state(theta: Array, G: Array, V: Array, F: Array) -> tuple[Array, Array, Array]:
    B_G = tangent_basis(G / np.linalg.norm(G))
    G_new = G + B_G @ theta[:2]
    G_new *= np.linalg.norm(G) / np.linalg.norm(G_new)
    return G_new, V + theta[2:5], F + theta[5:].reshape(F.shape)


def _gradient(fun, n: int, h: float = 1e-6) -> Array:
    """Central-difference gradient of a scalar function of ``theta`` at 0 (smooth, well scaled)."""
    out = np.empty(n)
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        out[k] = (fun(e) - fun(-e)) / (2.0 * h)
    return out


def cramer_rao(terms: ImuTerms, T_BS: Array, G: Array, V: Array, F: Array, sigma: float,
               accel_bias: bool = False) -> Bound:
    """Cramer-Rao bound (module docstring) at the true ``G`` (|G| = g), ``V`` [m/s], ``F`` (N_f, 3) [m].

    ``terms`` must be the exact (noise-free) IMU terms and ``T_BS`` the exact camera pose in the
    body frame; ``sigma`` is the bearing noise [rad] per tangent axis. ``accel_bias`` adds a
    constant accelerometer bias as three more unknowns (``terms.H_alpha`` needed): the bound of
    a problem where ``b_a`` must be estimated from the window itself. Never raises on a singular
    information matrix (unobservable problem): the bounds are then infinite.
    """
    G, V, F = (np.asarray(a, dtype=float) for a in (G, V, F))
    u, lam = bearing_residual(terms, np.zeros((terms.n_images, len(F), 3)), T_BS, G, V, F)
    mu = u.reshape(terms.n_images, len(F), 3)
    _, J, _ = bearing_jacobian(terms, mu, T_BS, G, V, F, False, accel_bias)
    info = J.T @ J / sigma**2
    n = info.shape[0]
    w = np.linalg.eigvalsh(info)
    # Relative rank test: an unobservable direction leaves an eigenvalue at rounding level.
    if not np.all(np.isfinite(w)) or w[0] <= 1e-12 * w[-1]:
        inf = float("inf")
        return Bound(np.full((n, n), inf), inf, inf, inf, inf, inf)
    cov = np.linalg.inv(info)

    n_state = 5 + 3 * len(F)  # the bias columns (last) do not move the ranges or G

    def scale(theta: Array) -> float:
        t_k = terms.accel_corrected(theta[n_state:]) if accel_bias else terms
        _, lam_hat = bearing_residual(t_k, mu, T_BS, *_theta_to_state(theta[:n_state], G, V, F))
        return float(np.sum(lam_hat * lam) / np.sum(lam * lam))

    def angle(index: int):
        return lambda theta: roll_pitch_from_gravity(_theta_to_state(theta[:n_state], G, V, F)[0])[index]

    def std(fun) -> float:
        g = _gradient(fun, n)
        return float(np.sqrt(max(g @ cov @ g, 0.0)))

    return Bound(
        cov=cov,
        E_v=mean_norm(cov[2:5, 2:5]),
        E_tilt_deg=float(np.degrees(mean_norm(cov[:2, :2]) / np.linalg.norm(G))),
        E_scale_pct=100.0 * _MEAN_ABS * std(scale),
        E_roll_deg=float(np.degrees(_MEAN_ABS * std(angle(0)))),
        E_pitch_deg=float(np.degrees(_MEAN_ABS * std(angle(1)))),
    )
