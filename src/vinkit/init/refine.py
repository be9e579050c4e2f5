"""Bearing-space Gauss-Newton refinement around the closed form, with gyro/accelerometer bias.

The closed form minimises the *metric* residual of FnT eq. 3.9, whose noise grows with the range
``lambda``; with weak accelerations that pulls the ranges towards zero (an errors-in-variables
bias). Refining the same unknowns on the bearings themselves -- the maximum-likelihood cost for
isotropic angular noise -- removes it, and is where the gyroscope bias (beyond the papers; the
closed form degrades badly with it) and, optionally, the accelerometer bias are estimated.

Model (frames of :mod:`vinkit.init.system`): feature ``i`` at ``F^i`` in ``B_0``; in image ``j``

    w = F^i - V t_j - G t_j^2 / 2 - alpha_j(b_g, b_a)        (FnT eq. 3.5, in B_0)
    y = R_BC^T (R_0j(b_g)^T w - p_BC),   u = y / |y|          (camera frame)
    r = u - mu_j^i                                            (chordal bearing error ~ angle [rad])

with the first-order bias model ``R_0j(b_g + d) = R_0j Exp(J_R d)``, ``alpha + J_alpha d_g + H_alpha
d_a`` (CPI eq. 71-75). ``G`` moves on the sphere ``|G| = g`` (two tangent parameters), so the
constraint of FnT eq. 3.10 stays exact. Analytic Jacobians::

    du/dy = (I - u u^T) / |y|,   dy/dw = R_BC^T R_0j^T,
    dy/dd_g = R_BC^T ([R_0j^T w]_x J_R - R_0j^T J_alpha),   dy/dd_a = -R_BC^T R_0j^T H_alpha,
    dw/dF^i = I,   dw/dV = -t_j I,   dw/dG = -t_j^2/2 B_G   (B_G: tangent basis at G).

The chordal residual (not its tangent projection) keeps a feature predicted behind the camera
(``u = -mu``) from scoring zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vinkit.geometry.so3 import Array
from vinkit.init.system import ImuTerms, tangent_basis


@dataclass(frozen=True)
class Refined:
    """Refined unknowns: ``G`` (|G| = g), ``V`` [m/s], ``F`` (N_f, 3) [m], bias corrections, cost [rad^2]."""

    G: Array
    V: Array
    F: Array
    dbg: Array
    dba: Array
    cost: float
    jacobian: Array  # at the solution, columns [dG (2), V, F (3 N_f), (d_g), (d_a)]
    tangent: Array  # B_G (3, 2)
    iterations: int
    converged: bool  # stopped on a small step/decrease (or no descent), not on the iteration limit


def _skew_rows(v: Array) -> Array:
    """Skew matrices of (..., 3) vectors."""
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2
    )


def _predict(terms: ImuTerms, T_BS: Array, G: Array, V: Array, F: Array) -> tuple[Array, Array, Array]:
    """``(z, y, Rt)``: features relative to body j in ``B_j`` and camera frame (n_i, N_f, 3), ``R_0j^T``."""
    t = terms.t
    w = F[None] - (V * t[:, None] + 0.5 * G * t[:, None] ** 2 + terms.alpha)[:, None]
    Rt = np.transpose(terms.R, (0, 2, 1))
    z = np.einsum("jab,jib->jia", Rt, w)
    y = (z - T_BS[:3, 3]) @ T_BS[:3, :3]  # R_BC^T (z - p_BC)
    return z, y, Rt


def bearing_residual(
    terms: ImuTerms, mu: Array, T_BS: Array, G: Array, V: Array, F: Array
) -> tuple[Array, Array]:
    """Chordal bearing errors ``u - mu`` (flattened, [rad]) and predicted ranges (n_i, N_f) [m]."""
    _, y, _ = _predict(terms, T_BS, G, V, F)
    ny = np.linalg.norm(y, axis=-1)
    return (y / ny[..., None] - mu).reshape(-1), ny


def bearing_jacobian(
    terms: ImuTerms, mu: Array, T_BS: Array, G: Array, V: Array, F: Array, bg: bool, ba: bool
) -> tuple[Array, Array, Array]:
    """Chordal bearing residual (flattened), its Jacobian (module docstring) with columns
    ``[dG (2), V (3), F (3 N_f), (d_g (3) if bg), (d_a (3) if ba)]``, and the tangent basis of G."""
    n_i, n_f = mu.shape[:2]
    R_BC = T_BS[:3, :3]
    t = terms.t
    B_G = tangent_basis(G / np.linalg.norm(G))
    z, y, Rt = _predict(terms, T_BS, G, V, F)
    ny = np.linalg.norm(y, axis=-1, keepdims=True)
    u = y / ny
    r = (u - mu).reshape(-1)
    P = (np.eye(3) - u[..., :, None] * u[..., None, :]) / ny[..., None]  # du/dy
    Dw = np.einsum("jiab,cb,jcd->jiad", P, R_BC, Rt)  # du/dw = P R_BC^T R_0j^T
    n_par = 5 + 3 * n_f + 3 * bg + 3 * ba
    J = np.zeros((n_i, n_f, 3, n_par))
    J[..., 0:2] = np.einsum("jiab,bk->jiak", Dw, B_G) * (-0.5 * t**2)[:, None, None, None]
    J[..., 2:5] = Dw * (-t)[:, None, None, None]
    for i in range(n_f):
        J[:, i, :, 5 + 3 * i : 8 + 3 * i] = Dw[:, i]
    col = 5 + 3 * n_f
    if bg:
        dy = np.einsum("jiab,jbc->jiac", _skew_rows(z), terms.J_R)
        dy = dy - np.einsum("jab,jbc->jac", Rt, terms.J_alpha)[:, None]
        J[..., col : col + 3] = np.einsum("jiab,cb,jicd->jiad", P, R_BC, dy)
        col += 3
    if ba:
        J[..., col : col + 3] = -np.einsum("jiab,jbc->jiac", Dw, terms.H_alpha)
    return r, J.reshape(-1, n_par), B_G


def _arrowhead_blocks(J: Array, r: Array, n_f: int) -> tuple:
    """Blocks of the normal equations ``J^T J``, ``J^T r`` in the arrowhead structure of the
    problem: each feature's 3 columns couple only with themselves and the global unknowns
    ``[dG, V, (d_g), (d_a)]``. Returns ``(A, B, D, g_g, g_f)``: global block (n_g, n_g), coupling
    (N_f, n_g, 3), feature blocks (N_f, 3, 3), and the two gradient parts."""
    n_par = J.shape[1]
    g_cols = np.r_[0:5, 5 + 3 * n_f:n_par]
    n_rows = (J.shape[0] // (3 * n_f)) * 3 * n_f  # bearing rows; any further rows (a bias
    Jr = J[:n_rows].reshape(-1, n_f, 3, n_par)  # prior) touch the global unknowns only
    rr = r[:n_rows].reshape(-1, n_f, 3)
    Jg = Jr[..., g_cols]  # (n_i, N_f, 3, n_g)
    Jf = np.stack([Jr[:, i, :, 5 + 3 * i:8 + 3 * i] for i in range(n_f)])  # (N_f, n_i, 3, 3)
    Je, re = J[n_rows:][:, g_cols], r[n_rows:]
    A = np.einsum("jirk,jirl->kl", Jg, Jg) + Je.T @ Je
    B = np.einsum("jirk,ijrl->ikl", Jg, Jf)
    D = np.einsum("ijrk,ijrl->ikl", Jf, Jf)
    g_g = np.einsum("jirk,jir->k", Jg, rr) + Je.T @ re
    return A, B, D, g_g, np.einsum("ijrk,jir->ik", Jf, rr)


def _arrowhead_solve(blocks: tuple, damping: float) -> Array | None:
    """Levenberg–Marquardt step ``-(H + damping diag(H))^-1 J^T r`` from :func:`_arrowhead_blocks`
    with the feature blocks eliminated first (3x3 each), so only the global system is solved;
    returned in the column order of :func:`bearing_jacobian`. None when singular."""
    A, B, D, g_g, g_f = blocks
    dA = np.maximum(np.diag(A), 1e-12)
    dD = np.maximum(np.diagonal(D, axis1=1, axis2=2), 1e-12)
    Ad = A + damping * np.diag(dA)
    Dd = D + damping * dD[:, :, None] * np.eye(3)
    try:
        Di_B = np.linalg.solve(Dd, B.transpose(0, 2, 1))  # (N_f, 3, n_g)
        Di_g = np.linalg.solve(Dd, g_f[..., None])[..., 0]  # (N_f, 3)
        S = Ad - np.einsum("ikl,ilm->km", B, Di_B)
        x_g = -np.linalg.solve(S, g_g - np.einsum("ikl,il->k", B, Di_g))
    except np.linalg.LinAlgError:
        return None
    x_f = -Di_g - np.einsum("ilk,k->il", Di_B, x_g)
    return np.concatenate([x_g[:5], x_f.ravel(), x_g[5:]])


def refine_on_bearings(
    terms: ImuTerms,
    mu: Array,
    T_BS: Array,
    G: Array,
    V: Array,
    F: Array,
    gravity: float,
    estimate_gyro_bias: bool = False,
    estimate_accel_bias: bool = False,
    iterations: int = 20,
    accel_prior_weight: float = 0.0,
) -> Refined:
    """Levenberg-Marquardt on the bearing residuals (module docstring), started at the closed form.

    ``accel_prior_weight`` ``w`` adds the prior rows ``w (b_a - terms.ba)``: with bearing noise
    ``sigma`` and a prior ``b_a ~ N(terms.ba, s^2)`` it is ``sigma / s`` (cost scaled by ``sigma^2``).

    With bias unknowns the structure ``(G, V, F)`` is refined first with the biases held, then
    everything together: from a poor closed form the first free-bias steps otherwise jump to
    absurd biases (tenths of rad/s) and end in a wrong local minimum.
    """
    if estimate_gyro_bias or estimate_accel_bias:
        first = refine_on_bearings(terms, mu, T_BS, G, V, F, gravity, False, False, iterations)
        G, V, F = first.G, first.V, first.F
    n_f = mu.shape[1]
    dbg, dba = np.zeros(3), np.zeros(3)
    G, V, F = np.asarray(G, float), np.asarray(V, float), np.asarray(F, float)

    def evaluate(G, V, F, dbg, dba):
        t_k = terms.corrected(dbg) if estimate_gyro_bias else terms
        if estimate_accel_bias:
            t_k = t_k.accel_corrected(dba)
        r, J, B_G = bearing_jacobian(t_k, mu, T_BS, G, V, F, estimate_gyro_bias, estimate_accel_bias)
        if estimate_accel_bias and accel_prior_weight > 0.0:
            prior = np.zeros((3, J.shape[1]))
            prior[:, -3:] = accel_prior_weight * np.eye(3)
            r, J = np.concatenate([r, accel_prior_weight * dba]), np.vstack([J, prior])
        return r, J, B_G

    r, J, B_G = evaluate(G, V, F, dbg, dba)
    cost = float(r @ r)
    damping = 1e-4
    done = 0
    rel = np.inf
    converged = False
    step = None
    for done in range(1, iterations + 1):  # noqa: B007 - the count is reported
        blocks = _arrowhead_blocks(J, r, n_f)
        accepted = False
        while damping < 1e10:
            step = _arrowhead_solve(blocks, damping)
            if step is None:
                damping *= 10.0
                continue
            G_new = G + B_G @ step[:2]
            G_new *= gravity / np.linalg.norm(G_new)
            V_new = V + step[2:5]
            F_new = F + step[5 : 5 + 3 * n_f].reshape(n_f, 3)
            col = 5 + 3 * n_f
            dbg_new, dba_new = dbg, dba
            if estimate_gyro_bias:
                dbg_new = dbg + step[col : col + 3]
                col += 3
            if estimate_accel_bias:
                dba_new = dba + step[col : col + 3]
            r_new, J_new, B_new = evaluate(G_new, V_new, F_new, dbg_new, dba_new)
            cost_new = float(r_new @ r_new)
            if np.isfinite(cost_new) and cost_new <= cost:
                rel = (cost - cost_new) / max(cost, 1e-300)
                G, V, F, dbg, dba = G_new, V_new, F_new, dbg_new, dba_new
                r, J, B_G, cost = r_new, J_new, B_new, cost_new
                damping = max(damping / 10.0, 1e-12)
                accepted = True
                break
            damping *= 10.0
        if not accepted or rel < 1e-9 or step is None or np.linalg.norm(step) < 1e-12:
            converged = True
            break
    return Refined(G, V, F, dbg, dba, cost, J, B_G, done, converged)
