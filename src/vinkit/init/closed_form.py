"""Closed-form visual-inertial structure from motion (Martinelli, ICRA 2011 Sec. IV; FnT 2013 Ch. 3).

Given IMU samples and unit bearings of ``N_f`` point features in ``n_i`` images over a short
window, recover without any initial guess the velocity ``V`` and gravity ``G`` in the IMU frame at
the first image (so roll and pitch), the feature positions and ranges (so the absolute scale).

Method (:mod:`vinkit.init.system` has the equations and frames):

1. IMU terms ``R_0j``, ``alpha_j`` (FnT's ``S_j``) from :func:`vinkit.imu.preintegrate` (CPI
   Model 1 by default), camera-IMU extrinsics ``T_BS`` folded in.
2. ``Xi X = S`` (FnT eq. 3.9), the ranges ``lambda_j, j >= 1`` eliminated exactly.
3. Solvability from the null space of ``Xi`` (FnT Thm. 6, :mod:`vinkit.init.solvability`); an
   infinite-solution problem raises :class:`InfiniteSolutionsError` instead of returning a guess.
4. Least squares **with** ``|G| = g`` (FnT eq. 3.10) enforced exactly: ``V``, ``lambda_0`` are
   eliminated, leaving ``min |M G - c|^2`` on the sphere ``|G| = g``. Its stationary points solve
   ``(M^T M + mu I) G = M^T c`` with the secular equation ``sum e_k^2 / (d_k + mu)^2 = g^2``
   (a degree-6 polynomial, all real roots taken) plus the "hard case" ``mu = -d_min`` in which the
   null direction of ``M`` is free. This covers ICRA eq. 13-14 (one feature, 4 images: the
   one-parameter family ``w = c chi_gamma + d`` cut by the sphere) and reduces to the
   pseudo-inverse of ICRA eq. 12 when the data determine ``|G|`` themselves. Every local minimum
   is kept; the admissible ones (one for "unique", two for "two") are returned.
5. Roll and pitch from ``G`` (ICRA eq. 15 / 20). Because ``|G| = g`` holds exactly, eq. 15 already
   minimises the cost of eq. 16; without the constraint, the minimiser of eq. 16 is
   ``G / |G|`` (used then).

Extensions: an unknown accelerometer bias as three extra linear unknowns (FnT refs [36-38]; more
images needed), and the gyroscope bias by Levenberg-Marquardt steps around the closed form
(variable projection: the closed form is re-solved for each bias, so only the 3 bias parameters
are iterated; beyond the papers, whose closed form degrades badly with gyro bias).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.geometry import GRAVITY
from vinkit.geometry.so3 import Array
from vinkit.init.solvability import (
    InfiniteSolutionsError,
    Solvability,
    classify,
    default_rank_tol,
)
from vinkit.init.system import (
    ImuTerms,
    Layout,
    ReducedSystem,
    build_system,
    tangent_basis,
    unit_bearings,
)

# ----------------------------------------------------------------------------------------------
# Roll and pitch (ICRA eq. 15, 16, 20)


def roll_pitch_from_gravity(G: Array) -> tuple[float, float]:
    """Roll and pitch [rad] from gravity in the body frame (ICRA eq. 20 inverted, eq. 15/16).

    ``G = |G| [sin P, -sin R cos P, -cos R cos P]``, i.e. roll/pitch of ``R_WB = Rz Ry(P) Rx(R)``
    (ZYX Euler angles) with ``g_W = [0, 0, -g]``. Uses ``G / |G|``, which is the minimiser of the
    eq. 16 cost for any ``|G|`` and equals eq. 15 when ``|G| = g``.
    """
    G = np.asarray(G, dtype=float)
    u = G / np.linalg.norm(G)
    return float(np.arctan2(-u[1], -u[2])), float(np.arcsin(np.clip(u[0], -1.0, 1.0)))


def roll_pitch_from_rotation(R_WB: Array) -> tuple[float, float]:
    """Roll and pitch [rad] of a body-to-world rotation (ZYX convention of :func:`roll_pitch_from_gravity`)."""
    return roll_pitch_from_gravity(np.asarray(R_WB).T @ np.array([0.0, 0.0, -1.0]))


# ----------------------------------------------------------------------------------------------
# Gravity-constrained least squares


@dataclass(frozen=True)
class _Stationary:
    x: Array
    cost: float
    local_min: bool


def _sphere_newton(H: Array, h: Array, u: Array, iterations: int = 8) -> tuple[Array, float, bool]:
    """Polish ``u`` to a stationary point of ``u^T H u - 2 h^T u`` on ``|u| = 1``; report 2nd-order test."""
    min_eig = -np.inf
    for _ in range(iterations):
        u = u / np.linalg.norm(u)
        grad = H @ u - h
        mu = float(u @ h - u @ H @ u)  # Lagrange multiplier: (H + mu I) u = h at a stationary point
        B = tangent_basis(u)
        Hess = B.T @ (H + mu * np.eye(3)) @ B
        g_t = B.T @ grad
        w, Q = np.linalg.eigh(Hess)
        min_eig = w[0]
        if np.linalg.norm(g_t) < 1e-15 * (1.0 + np.linalg.norm(h)):
            break
        # Newton step on the tangent plane, pseudo-inverting (near-)zero curvature directions.
        keep = np.abs(w) > 1e-14 * max(1.0, np.abs(w).max())
        step = -Q[:, keep] @ ((Q[:, keep].T @ g_t) / w[keep])
        u = u + B @ step
    u = u / np.linalg.norm(u)
    scale = max(1.0, float(np.abs(np.linalg.eigvalsh(H)).max()))
    return u, float(u @ H @ u - 2.0 * h @ u), bool(min_eig >= -1e-9 * scale)


def gravity_constrained_lstsq(A: Array, b: Array, layout: Layout, g: float) -> list[_Stationary]:
    """All local minima of ``|A x - b|^2`` subject to ``|x[G]| = g`` (FnT eq. 3.9-3.10), best first.

    Raises:
        DegenerateProblemError: when the non-gravity unknowns are not determined for a given
            ``G`` (their columns are rank deficient); :func:`classify` explains such cases.
    """
    A_G, A_y = A[:, layout.G], A[:, 3:]
    Q1, R1 = np.linalg.qr(A_y)
    diag = np.abs(np.diag(R1))
    if diag.size and diag.min() <= 1e-12 * max(diag.max(), 1e-300):
        raise DegenerateProblemError("velocity/range unknowns are not determined (rank-deficient Xi)")
    M = A_G - Q1 @ (Q1.T @ A_G)
    c = b - Q1 @ (Q1.T @ b)
    # Scale to a unit sphere and unit-size eigenvalues so the polynomial is well conditioned.
    s = max(float(np.linalg.norm(M, 2)) ** 2, 1e-300)
    H = M.T @ M / s
    h = M.T @ c / (s * g)
    d, Qe = np.linalg.eigh(H)
    e = Qe.T @ h

    candidates = []
    # Secular equation sum e_k^2/(d_k+mu)^2 = 1 as a polynomial: sum_k e_k^2 prod_{l!=k}(d_l+mu)^2
    # - prod_l (d_l+mu)^2 = 0 (coefficients highest degree first for numpy.roots).
    lin = [np.poly1d([1.0, dk]) ** 2 for dk in d]
    poly = -(lin[0] * lin[1] * lin[2])
    for k in range(3):
        others = [lin[m] for m in range(3) if m != k]
        poly = poly + e[k] ** 2 * others[0] * others[1]
    for mu in np.roots(poly.coeffs):
        if abs(mu.imag) > 1e-6 * (1.0 + abs(mu.real)):
            continue
        denom = d + mu.real
        if np.all(np.abs(denom) > 1e-10):
            candidates.append(Qe @ (e / denom))
    # Hard case (mu = -d_min): the eigen-direction of d_min is free; the sphere fixes it up to sign.
    u_p = sum(e[k] / (d[k] - d[0]) * Qe[:, k] for k in (1, 2) if d[k] - d[0] > 1e-12)
    u_p = np.asarray(u_p, dtype=float) * np.ones(3)
    rest = 1.0 - float(u_p @ u_p)
    if rest > 0.0:
        for sign in (1.0, -1.0):
            candidates.append(u_p + sign * np.sqrt(rest) * Qe[:, 0])

    found: list[_Stationary] = []
    const = float(c @ c)
    for u0 in candidates:
        if not np.all(np.isfinite(u0)) or np.linalg.norm(u0) < 1e-12:
            continue
        u, f, is_min = _sphere_newton(H, h, u0)
        if not is_min or any(np.linalg.norm(u - o.x[layout.G] / g) < 1e-7 for o in found):
            continue
        G = g * u
        y = np.linalg.solve(R1, Q1.T @ (b - A_G @ G)) if A_y.shape[1] else np.zeros(0)
        cost = max(const + s * g * g * f, 0.0)
        found.append(_Stationary(np.concatenate([G, y]), cost, True))
    found.sort(key=lambda st: st.cost)
    return found


# ----------------------------------------------------------------------------------------------
# Results


@dataclass(frozen=True)
class Solution:
    """One admissible solution, all in the IMU frame ``B_0`` at the first image.

    Attributes:
        V: velocity [m/s]. G: gravity [m/s^2]. roll, pitch: [rad] (ICRA eq. 15).
        features: (N_f, 3) feature positions ``p_{B_0 f}`` [m].
        lambdas: (n_i, N_f) ranges along the unit bearings, camera centre to feature [m].
        ba: accelerometer bias [m/s^2] when estimated, else None.
        cost: sum of squared metric residuals of FnT eq. 3.9 [m^2].
    """

    V: Array
    G: Array
    roll: float
    pitch: float
    features: Array
    lambdas: Array
    ba: Array | None
    cost: float


@dataclass(frozen=True)
class ClosedFormResult:
    """Output of :meth:`ClosedFormSolver.solve`; the top-level fields are the best solution's.

    Attributes:
        V: velocity at the first image, IMU frame [m/s].
        G: gravity at the first image, IMU frame [m/s^2] (``|G| = g`` when constrained).
        roll, pitch: [rad], ZYX Euler angles of ``R_WB`` (ICRA eq. 15/20).
        features: (N_f, 3) feature positions in the IMU frame at the first image [m].
        lambdas: (n_i, N_f) ranges [m].
        residual_rms: RMS metric residual of FnT eq. 3.9 [m].
        covariance: covariance of ``[G, V, (b_a), lambda_0]`` from the linearised problem,
            scaled by the residual variance (zero for exact data; NaN without redundancy).
        solvability: ``"unique"``, ``"two"`` (``"infinite"`` raises instead).
        explanation: why (FnT Thm. 6 / Table 3.1).
        solutions: every admissible solution, best first (``solutions[0]`` is this one).
        bias_gyro: estimated gyroscope bias [rad/s] when refined, else None.
        bias_accel: estimated accelerometer bias [m/s^2] when estimated, else None.
        iterations: Gauss-Newton iterations done for the gyro bias (0 when not refined).
        solvability_detail: the full :class:`Solvability` record.
    """

    V: Array
    G: Array
    roll: float
    pitch: float
    features: Array
    lambdas: Array
    residual_rms: float
    covariance: Array
    solvability: str
    explanation: str
    solutions: list[Solution]
    bias_gyro: Array | None = None
    bias_accel: Array | None = None
    iterations: int = 0
    solvability_detail: Solvability | None = field(default=None, repr=False)

    @property
    def roll_deg(self) -> float:
        return float(np.degrees(self.roll))

    @property
    def pitch_deg(self) -> float:
        return float(np.degrees(self.pitch))


# ----------------------------------------------------------------------------------------------
# IMU terms from the preintegration module


def imu_terms(
    t: Array,
    gyro: Array,
    accel: Array,
    t_images: Array,
    model: str = "cpi1",
    bg: Array | None = None,
    ba: Array | None = None,
    noise=None,
    gravity: float = GRAVITY,
) -> ImuTerms:
    """Preintegrate from the first image time to every image time (``vinkit.imu.preintegrate``).

    Args:
        t: (N,) IMU times [s]; gyro (N,3) [rad/s]; accel (N,3) [m/s^2], IMU frame.
        t_images: (n_i,) image times [s] on the same clock, increasing, inside ``[t[0], t[-1]]``.
        model: ``"cpi1"`` (default), ``"cpi2"`` or ``"discrete"``.
        bg, ba: biases to integrate with [rad/s], [m/s^2].
    """
    from vinkit.imu import preintegrate

    t_images = np.asarray(t_images, dtype=float)
    if t_images.ndim != 1 or t_images.size < 1 or not np.all(np.isfinite(t_images)):
        raise VinkitError(f"t_images must be a finite 1-D array, got shape {t_images.shape}")
    if np.any(np.diff(t_images) <= 0.0):
        raise VinkitError("t_images must increase strictly (zero-length or unordered window)")
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or t_images[0] < t[0] - 1e-9 or t_images[-1] > t[-1] + 1e-9:
        raise VinkitError(
            f"image times [{t_images[0]:.6f}, {t_images[-1]:.6f}] s are not covered by the IMU "
            f"samples [{t[0] if t.size else np.nan:.6f}, {t[-1] if t.size else np.nan:.6f}] s"
        )
    bg = np.zeros(3) if bg is None else np.asarray(bg, dtype=float)
    ba = np.zeros(3) if ba is None else np.asarray(ba, dtype=float)
    kwargs = {"model": model, "bg": bg, "ba": ba, "gravity": gravity}
    if noise is not None:
        kwargs["noise"] = noise
    n = t_images.size
    R, alpha = np.tile(np.eye(3), (n, 1, 1)), np.zeros((n, 3))
    J_R, J_a, H_a = np.zeros((n, 3, 3)), np.zeros((n, 3, 3)), np.zeros((n, 3, 3))
    for j in range(1, n):
        pre = preintegrate(t, gyro, accel, t_images[0], t_images[j], **kwargs)
        R[j], alpha[j] = pre.dR, pre.alpha
        J_R[j], J_a[j], H_a[j] = pre.J_q, pre.J_alpha, pre.H_alpha
    return ImuTerms(t_images - t_images[0], R, alpha, J_R, J_a, H_a, bg, ba)


# ----------------------------------------------------------------------------------------------
# Solver


class ClosedFormSolver:
    """Closed-form VI-SfM solver (module docstring). Construct once, call :meth:`solve` per window.

    Args:
        gravity: gravity magnitude ``g`` [m/s^2].
        T_BS: 4x4 camera pose in the IMU frame (EuRoC ``sensor.yaml``); identity when None.
        model: preintegration model for :meth:`solve` (``"cpi1"``, ``"cpi2"``, ``"discrete"``).
        constrain_gravity: enforce ``|G| = g`` exactly (FnT eq. 3.10); False gives the plain
            pseudo-inverse of ICRA eq. 12 followed by eq. 16.
        estimate_accel_bias: add ``b_a`` as three linear unknowns.
        estimate_gyro_bias: refine ``b_g`` by Levenberg-Marquardt around the closed form.
        gn_iterations: maximum bias iterations.
        bearing_sigma: bearing noise [rad], sets the rank tolerance (``default_rank_tol``).
        rank_tol: explicit relative rank tolerance (overrides ``bearing_sigma``).
        noise: :class:`vinkit.sensors.ImuNoise` passed to the preintegration (covariance only).
    """

    def __init__(
        self,
        gravity: float = GRAVITY,
        T_BS: Array | None = None,
        model: str = "cpi1",
        constrain_gravity: bool = True,
        estimate_accel_bias: bool = False,
        estimate_gyro_bias: bool = False,
        gn_iterations: int = 6,
        bearing_sigma: float | None = None,
        rank_tol: float | None = None,
        noise=None,
    ) -> None:
        if not (np.isfinite(gravity) and gravity > 0.0):
            raise VinkitError(f"gravity must be a positive magnitude [m/s^2], got {gravity!r}")
        if model not in ("cpi1", "cpi2", "discrete"):
            raise VinkitError(f"model must be 'cpi1', 'cpi2' or 'discrete', got {model!r}")
        T = np.eye(4) if T_BS is None else np.asarray(T_BS, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise VinkitError(f"T_BS must be a finite 4x4 pose, got shape {T.shape}")
        if not np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-6):
            raise VinkitError("T_BS rotation part is not orthonormal")
        self.gravity = float(gravity)
        self.T_BS = T
        self.model = model
        self.constrain_gravity = constrain_gravity
        self.estimate_accel_bias = estimate_accel_bias
        self.estimate_gyro_bias = estimate_gyro_bias
        self.gn_iterations = int(gn_iterations)
        self.rank_tol = default_rank_tol(bearing_sigma) if rank_tol is None else float(rank_tol)
        self.noise = noise

    # -- public entry points ------------------------------------------------------------------

    def solve(
        self,
        t: Array,
        gyro: Array,
        accel: Array,
        t_images: Array,
        bearings: Array,
        bg: Array | None = None,
        ba: Array | None = None,
    ) -> ClosedFormResult:
        """Solve from raw IMU samples and bearings.

        Args:
            t, gyro, accel: IMU samples (s, rad/s, m/s^2; IMU frame).
            t_images: (n_i,) image times [s], same clock.
            bearings: (n_i, N_f, 3) camera-frame bearing vectors (any length) or (n_i, N_f, 2)
                normalised image coordinates; every feature must be seen in every image.
            bg, ba: prior/known biases (the solution is relative to... rather, includes them).

        Raises:
            VinkitError: malformed input (NaN bearings, zero-length window, ...).
            InfiniteSolutionsError: the data admit infinitely many solutions (with why).
        """
        mu = unit_bearings(bearings)
        terms = imu_terms(t, gyro, accel, t_images, self.model, bg, ba, self.noise, self.gravity)
        if not self.estimate_gyro_bias:
            return self.solve_terms(terms, mu)
        result = self.solve_terms(terms, mu)
        # The bias steps use first-order corrected terms; re-integrate once at the estimate so
        # the final closed form carries no linearisation error in R_0j, alpha_j.
        terms = imu_terms(t, gyro, accel, t_images, self.model, result.bias_gyro, ba, self.noise, self.gravity)
        final = self._closed_form(terms, mu)
        return _with_bias(final, result.bias_gyro, result.iterations)

    def solve_terms(self, terms: ImuTerms, bearings: Array) -> ClosedFormResult:
        """Solve from precomputed IMU terms (``R_0j``, ``alpha_j``) and bearings (see :meth:`solve`)."""
        mu = unit_bearings(bearings)
        if not self.estimate_gyro_bias:
            return self._closed_form(terms, mu)
        return self._refine_gyro_bias(terms, mu)

    # -- internals ----------------------------------------------------------------------------

    def _system(self, terms: ImuTerms, mu: Array) -> ReducedSystem:
        return build_system(terms, mu, self.T_BS, self.estimate_accel_bias)

    def classify(self, terms: ImuTerms, bearings: Array) -> Solvability:
        """Solvability of the problem (FnT Thm. 6) without solving it."""
        mu = unit_bearings(bearings)
        system = self._system(terms, mu)
        return classify(system.A, system.layout, terms.n_images, self.rank_tol)

    def _closed_form(self, terms: ImuTerms, mu: Array) -> ClosedFormResult:
        return self._solve_system(terms, mu)[0]

    def _solve_system(self, terms: ImuTerms, mu: Array) -> tuple[ClosedFormResult, ReducedSystem, Array]:
        system = self._system(terms, mu)
        solv = classify(system.A, system.layout, terms.n_images, self.rank_tol)
        if solv.kind == "infinite":
            raise InfiniteSolutionsError(solv)
        if self.constrain_gravity:
            stationary = gravity_constrained_lstsq(system.A, system.b, system.layout, self.gravity)
            if not stationary:
                raise DegenerateProblemError("no point satisfies |G| = g (constrained solve failed)")
            keep = stationary[: 2 if solv.kind == "two" else 1]
        else:
            if solv.kind == "two":
                raise DegenerateProblemError(
                    f"without the gravity constraint this problem is underdetermined: {solv.explanation}"
                )
            x, *_ = np.linalg.lstsq(system.A, system.b, rcond=None)
            keep = [_Stationary(x, float(np.sum((system.A @ x - system.b) ** 2)), True)]
        solutions = [self._solution(system, st.x, terms.ba) for st in keep]
        best = solutions[0]
        x = keep[0].x
        cov = self._covariance(system, x)
        n_res = system.rows.shape[0] * system.rows.shape[1]
        result = ClosedFormResult(
            V=best.V,
            G=best.G,
            roll=best.roll,
            pitch=best.pitch,
            features=best.features,
            lambdas=best.lambdas,
            residual_rms=float(np.sqrt(best.cost / max(n_res, 1))),
            covariance=cov,
            solvability=solv.kind,
            explanation=solv.explanation,
            solutions=solutions,
            bias_accel=best.ba,
            solvability_detail=solv,
        )
        return result, system, x

    def _solution(self, system: ReducedSystem, x: Array, ba0: Array) -> Solution:
        lay = system.layout
        lam_rest, r = system.full_residual(x)
        lambdas = np.vstack([x[lay.lam0][None], lam_rest])
        # mu[0] is already R_BC mu_0 (R_00 = I): feature = lambda_0 R_BC mu_0 + p_BC.
        features = x[lay.lam0][:, None] * system.mu[0] + self.T_BS[:3, 3]
        G = x[lay.G]
        roll, pitch = roll_pitch_from_gravity(G)
        return Solution(
            V=x[lay.V].copy(),
            G=G.copy(),
            roll=roll,
            pitch=pitch,
            features=features,
            lambdas=lambdas,
            ba=ba0 + x[lay.ba] if lay.accel_bias else None,
            cost=float(np.sum(r**2)),
        )

    def _covariance(self, system: ReducedSystem, x: Array) -> Array:
        """``sigma^2 (J^T J)^-1`` over ``[G, V, (b_a), lambda_0]``, ``G`` on its tangent plane if constrained."""
        A, lay = system.A, system.layout
        n = A.shape[1]
        if self.constrain_gravity:
            B = tangent_basis(x[lay.G] / np.linalg.norm(x[lay.G]))
            T = np.zeros((n, n - 1))
            T[:3, :2] = B
            T[3:, 2:] = np.eye(n - 3)
        else:
            T = np.eye(n)
        J = A @ T
        dof = J.shape[0] - J.shape[1]
        if dof <= 0:
            return np.full((n, n), np.nan)
        sigma2 = float(np.sum((A @ x - system.b) ** 2)) / dof
        JtJ = J.T @ J
        try:
            cov_p = np.linalg.inv(JtJ)
        except np.linalg.LinAlgError:
            return np.full((n, n), np.nan)
        return sigma2 * (T @ cov_p @ T.T)

    def _refine_gyro_bias(self, terms: ImuTerms, mu: Array) -> ClosedFormResult:
        """Levenberg-Marquardt on ``b_g`` with the closed form re-solved at each bias (variable projection).

        The residual is the metric residual of FnT eq. 3.9 in ``B_0`` with the optimal ranges
        (:meth:`ReducedSystem.full_residual`), a vector whose components keep their meaning as
        the bias changes. Its 3-column Jacobian is taken by central differences of the whole
        closed form (each evaluation re-solves the constrained problem), h = 1e-5 rad/s.
        """

        def residual(dbg: Array) -> tuple[Array, ClosedFormResult]:
            res, system, x = self._solve_system(terms.corrected(dbg), mu)
            return system.full_residual(x)[1].ravel(), res

        dbg = np.zeros(3)
        r, best = residual(dbg)
        cost = float(r @ r)
        damping = 1e-6
        step_h = 1e-5
        iterations = 0
        for _ in range(self.gn_iterations):
            iterations += 1
            J = np.empty((r.size, 3))
            for k in range(3):
                e = np.zeros(3)
                e[k] = step_h
                J[:, k] = (residual(dbg + e)[0] - residual(dbg - e)[0]) / (2.0 * step_h)
            JtJ, Jtr = J.T @ J, J.T @ r
            improved = False
            while damping < 1e6:
                delta = -np.linalg.solve(JtJ + damping * np.diag(np.diag(JtJ) + 1e-18), Jtr)
                try:
                    r_new, res_new = residual(dbg + delta)
                except DegenerateProblemError:
                    damping *= 10.0
                    continue
                cost_new = float(r_new @ r_new)
                if cost_new < cost:
                    dbg, r, best, cost = dbg + delta, r_new, res_new, cost_new
                    damping = max(damping / 10.0, 1e-9)
                    improved = True
                    break
                damping *= 10.0
            if not improved or np.linalg.norm(delta) < 1e-9:
                break
        return _with_bias(best, terms.bg + dbg, iterations)


def _with_bias(res: ClosedFormResult, bg: Array, iterations: int) -> ClosedFormResult:
    from dataclasses import replace

    return replace(res, bias_gyro=np.asarray(bg, dtype=float), iterations=iterations)


__all__ = [
    "ClosedFormResult",
    "ClosedFormSolver",
    "ImuTerms",
    "InfiniteSolutionsError",
    "Solution",
    "gravity_constrained_lstsq",
    "imu_terms",
    "roll_pitch_from_gravity",
    "roll_pitch_from_rotation",
]
