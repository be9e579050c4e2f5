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
6. Refinement (default; ``refine=False`` gives the papers' closed form): Levenberg-Marquardt on
   the bearings (:mod:`vinkit.init.refine`), the maximum-likelihood cost for angular noise. The
   metric least squares of step 4 shrinks the ranges when the excitation is weak (its noise grows
   with them), so the refinement also starts from the closed form rescaled to its best bearing
   cost, and keeps the better end unless it ran away in scale.

Extensions: an unknown accelerometer bias as three extra linear unknowns (FnT refs [36-38]; more
images needed); the gyroscope bias (beyond the papers: the closed form degrades badly with it and
real IMUs have it) initialised from vision-only rotations (:mod:`vinkit.init.gyro_init`), refined
with the structure, and the IMU terms re-integrated at the estimate until it settles.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.geometry import GRAVITY
from vinkit.geometry.so3 import Array
from vinkit.init.gyro_init import gyro_bias_from_rotations, vision_rotations
from vinkit.init.refine import bearing_residual, refine_on_bearings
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
    """A local minimum of the constrained problem: unknowns ``[G, V, (b_a), lambda_0]`` and cost [m^2]."""

    x: Array
    cost: float


def _sphere_newton(H: Array, h: Array, u: Array, iterations: int = 6) -> tuple[Array, float, bool]:
    """Polish ``u`` to a stationary point of ``u^T H u - 2 h^T u`` on ``|u| = 1``; report 2nd-order test.

    ``H`` is scaled to unit largest eigenvalue by the caller, so tolerances are absolute.
    """
    eye = np.eye(3)
    min_eig = -np.inf
    for _ in range(iterations):
        u = u / np.sqrt(u @ u)
        Hu = H @ u
        mu = float(u @ h - u @ Hu)  # Lagrange multiplier: (H + mu I) u = h at a stationary point
        B = tangent_basis(u)
        w, Q = np.linalg.eigh(B.T @ (H + mu * eye) @ B)
        min_eig = w[0]
        g_t = B.T @ (Hu - h)
        if g_t @ g_t < 1e-28:
            break
        # Newton step on the tangent plane, pseudo-inverting (near-)zero curvature directions.
        keep = np.abs(w) > 1e-14
        u = u - B @ (Q[:, keep] @ ((Q[:, keep].T @ g_t) / w[keep]))
    u = u / np.sqrt(u @ u)
    return u, float(u @ H @ u - 2.0 * h @ u), bool(min_eig >= -1e-9)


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
    # Secular equation sum e_k^2/(d_k+mu)^2 = 1 as a degree-6 polynomial:
    # sum_k e_k^2 prod_{l!=k} (d_l+mu)^2 - prod_l (d_l+mu)^2 = 0.
    P = np.polynomial.polynomial
    sq = [P.polymul([dk, 1.0], [dk, 1.0]) for dk in d]  # (d_k + mu)^2, lowest degree first
    poly = -P.polymul(P.polymul(sq[0], sq[1]), sq[2])
    for k in range(3):
        a, c2 = (sq[m] for m in range(3) if m != k)
        poly = P.polyadd(poly, e[k] ** 2 * P.polymul(a, c2))
    # Hard case (mu = -d_min): when e_1 ~ 0 (one-dimensional null space, the "two solutions" rows
    # of FnT Table 3.1) the eigen-direction of d_min is free; the sphere fixes it up to sign.
    # Listed first so that these exact points win the de-duplication below.
    if abs(e[0]) < 1e-4:
        u_p = np.zeros(3)
        for k in (1, 2):
            if d[k] - d[0] > 1e-12:
                u_p += e[k] / (d[k] - d[0]) * Qe[:, k]
        rest = 1.0 - float(u_p @ u_p)
        if rest > 0.0:
            for sign in (1.0, -1.0):
                candidates.append(u_p + sign * np.sqrt(rest) * Qe[:, 0])

    # Local minima on the sphere have mu > -d_2 (Martinez 1994: the global one mu >= -d_1, at most
    # one more with mu in (-d_2, -d_1)); other roots are saddles or maxima and are skipped.
    for mu in P.polyroots(poly):
        if abs(mu.imag) > 1e-6 * (1.0 + abs(mu.real)) or mu.real < -d[1] - 1e-9:
            continue
        denom = d + mu.real
        if np.all(np.abs(denom) > 1e-10):
            candidates.append(Qe @ (e / denom))
    found: list[_Stationary] = []
    const = float(c @ c)
    seen: list[Array] = []
    for u0 in candidates:
        n0 = float(np.sqrt(u0 @ u0))
        if not np.isfinite(n0) or n0 < 1e-12 or any(np.sum((u0 / n0 - v) ** 2) < 1e-14 for v in seen):
            continue
        seen.append(u0 / n0)
        u, f, is_min = _sphere_newton(H, h, u0)
        if not is_min or any(np.linalg.norm(u - o.x[layout.G] / g) < 1e-7 for o in found):
            continue
        G = g * u
        y = np.linalg.solve(R1, Q1.T @ (b - A_G @ G)) if A_y.shape[1] else np.zeros(0)
        cost = max(const + s * g * g * f, 0.0)
        found.append(_Stationary(np.concatenate([G, y]), cost))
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
        lambdas: (n_i, N_f) ranges, camera centre to feature [m].
        bg: gyroscope bias [rad/s] when estimated, else None.
        ba: accelerometer bias [m/s^2] when estimated, else None.
        cost: sum of squared chordal bearing errors [rad^2] (:mod:`vinkit.init.refine`).
        feature_rms: (N_f,) RMS chordal bearing error of each feature [rad].
    """

    V: Array
    G: Array
    roll: float
    pitch: float
    features: Array
    lambdas: Array
    bg: Array | None
    ba: Array | None
    cost: float
    feature_rms: Array


@dataclass(frozen=True)
class ChiSquare:
    """Chi-square test of a fit: statistic, degrees of freedom, upper-tail probability."""

    stat: float
    dof: int
    p_value: float

    def passes(self, alpha: float = 1e-3) -> bool:
        """True unless the fit is worse than the noise at significance ``alpha`` (no redundancy:
        ``dof <= 0`` cannot fail)."""
        return not (self.p_value < alpha)


@dataclass(frozen=True)
class ClosedFormResult:
    """Output of :meth:`ClosedFormSolver.solve`; the top-level fields are the best solution's.

    Attributes:
        V: velocity at the first image, IMU frame [m/s].
        G: gravity at the first image, IMU frame [m/s^2] (``|G| = g`` when constrained).
        roll, pitch: [rad], ZYX Euler angles of ``R_WB`` (ICRA eq. 15/20).
        features: (N_f, 3) feature positions in the IMU frame at the first image [m].
        lambdas: (n_i, N_f) ranges [m].
        residual_rms: RMS chordal bearing error of the solution [rad].
        covariance: covariance of ``[G (3), V (3), features (3 N_f), (b_g (3)), (b_a (3))]`` from
            the linearised problem (bearing space when refined, else the metric system of FnT
            eq. 3.9), scaled by ``bearing_sigma^2`` when given, else by the residual variance;
            NaN without redundancy. ``G`` varies only on the tangent plane of its sphere. With
            ``reject_outliers`` the features block covers the inliers only.
        solvability: ``"unique"`` or ``"two"`` (``"infinite"`` raises instead).
        explanation: why (FnT Thm. 6 / Table 3.1).
        solutions: every admissible solution, best first (``solutions[0]`` is this one).
        bias_gyro: estimated gyroscope bias [rad/s] when refined, else None.
        bias_accel: estimated accelerometer bias [m/s^2] when estimated, else None.
        iterations: refinement iterations of the best solution (0 without refinement).
        inliers: (N_f,) features kept by ``reject_outliers`` (None without it); the rejected ones
            have NaN ``features``/``lambdas``.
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
    inliers: Array | None = None
    solvability_detail: Solvability | None = field(default=None, repr=False)

    @property
    def roll_deg(self) -> float:
        return float(np.degrees(self.roll))

    def chi_square(self, bearing_sigma: float) -> ChiSquare:
        """Goodness of fit of the solution for a bearing noise of ``bearing_sigma`` [rad] per axis.

        ``stat = n_b residual_rms^2 / sigma^2`` with ``n_b`` the bearings used (each a 2-D error:
        chord ~ angle); ``dof = 2 n_b - n_x`` with ``n_x`` the unknowns (``G`` on its sphere: 2,
        ``V``: 3, 3 per feature, 3 per estimated bias). A solution with ``p_value`` ~ 0 explains the
        bearings much worse than their noise: a wrong solution (a flat cost valley, an outlier
        track, a wrong model), however small its residual looks.
        """
        from scipy.stats import chi2

        if not (np.isfinite(bearing_sigma) and bearing_sigma > 0):
            raise VinkitError(f"bearing_sigma must be a positive angle [rad], got {bearing_sigma!r}")
        n_b = int(np.sum(np.isfinite(self.lambdas)))
        n_f = int(np.sum(np.all(np.isfinite(self.features), axis=1)))
        n_x = 5 + 3 * n_f + 3 * (self.bias_gyro is not None) + 3 * (self.bias_accel is not None)
        dof = 2 * n_b - n_x
        stat = n_b * self.residual_rms ** 2 / bearing_sigma ** 2
        p = float(chi2.sf(stat, dof)) if dof > 0 else float("nan")
        return ChiSquare(float(stat), int(dof), p)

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
    R_lin: Array | None = None,
) -> ImuTerms:
    """Preintegrate from the first image time to every image time (``vinkit.imu.preintegrate``).

    Args:
        t: (N,) IMU times [s]; gyro (N,3) [rad/s]; accel (N,3) [m/s^2], IMU frame.
        t_images: (n_i,) image times [s] on the same clock, increasing, inside ``[t[0], t[-1]]``.
        model: ``"cpi1"`` (default), ``"cpi2"`` or ``"discrete"``.
        bg, ba: biases to integrate with [rad/s], [m/s^2].
        noise: :class:`vinkit.sensors.ImuNoise` for the preintegration covariance (not used here).
        R_lin: ``cpi2`` only: orientation ``R_WB`` at the first image whose gravity
            ``R_lin^T g_W`` CPI Model 2 puts inside its integrals; it is taken out again here
            (``alpha = Delta p - R_lin^T g_W t^2 / 2``, CPI eq. 79) so all models give FnT's ``S_j``.
    """
    from vinkit.imu import Preintegrator, window_segments, window_slice

    t_images = np.asarray(t_images, dtype=float)
    if t_images.ndim != 1 or t_images.size < 1 or not np.all(np.isfinite(t_images)):
        raise VinkitError(f"t_images must be a finite 1-D array, got shape {t_images.shape}")
    if np.any(np.diff(t_images) <= 0.0):
        raise VinkitError("t_images must increase strictly (zero-length or unordered window)")
    bg = np.zeros(3) if bg is None else np.asarray(bg, dtype=float)
    ba = np.zeros(3) if ba is None else np.asarray(ba, dtype=float)
    kwargs = {"bg": bg, "ba": ba, "gravity": gravity}
    if noise is not None:
        kwargs["noise"] = noise
    g_k = np.zeros(3)
    if model == "cpi2":
        R_lin = np.eye(3) if R_lin is None else np.asarray(R_lin, dtype=float)
        kwargs["R_lin"] = R_lin
        g_k = R_lin.T @ np.array([0.0, 0.0, -gravity])
    n = t_images.size
    R, alpha = np.tile(np.eye(3), (n, 1, 1)), np.zeros((n, 3))
    J_R, J_a, H_a = np.zeros((n, 3, 3)), np.zeros((n, 3, 3)), np.zeros((n, 3, 3))
    # One incremental integration over the window, read out at every image time.
    integ = Preintegrator(model, **kwargs)
    t, gyro, accel = (np.asarray(x, dtype=float) for x in (t, gyro, accel))
    for j in range(1, n):
        sl = window_slice(t, t_images[j - 1], t_images[j])
        integ.integrate_batch(*window_segments(t[sl], gyro[sl], accel[sl], t_images[j - 1], t_images[j]))
        pre = integ.result()
        dt = t_images[j] - t_images[0]
        R[j], alpha[j] = pre.dR, pre.alpha - 0.5 * dt * dt * g_k
        # CPI eq. 75 sign: dR(b) = dR Exp(-J_q (b - b_lin)).
        J_R[j], J_a[j], H_a[j] = -pre.J_q, pre.J_alpha, pre.H_alpha
    return ImuTerms(t_images - t_images[0], R, alpha, J_R, J_a, H_a, bg, ba)


# ----------------------------------------------------------------------------------------------
# Solver


#: Largest vision-based gyro-bias initialisation trusted [rad/s] (MEMS biases are ~0.01-0.1).
_MAX_GYRO_BIAS_INIT = 0.5

#: Minimum rounds of feature rejection with ``reject_outliers``.
_REJECTION_ROUNDS = 3

#: Maximum re-integrations of the IMU terms at the refined gyro bias (:meth:`ClosedFormSolver.solve`).
_REINTEGRATIONS = 4


class ClosedFormSolver:
    """Closed-form VI-SfM solver (module docstring). Construct once, call :meth:`solve` per window.

    Args:
        gravity: gravity magnitude ``g`` [m/s^2].
        T_BS: 4x4 camera pose in the IMU frame (EuRoC ``sensor.yaml``); identity when None.
        model: preintegration model for :meth:`solve` (``"cpi1"``, ``"cpi2"``, ``"discrete"``).
            ``cpi2`` needs the orientation w.r.t. gravity: a CPI Model 1 pass provides it.
        constrain_gravity: enforce ``|G| = g`` exactly (FnT eq. 3.10); False gives the plain
            pseudo-inverse of ICRA eq. 12 followed by eq. 16 (and no refinement).
        refine: after the closed form, Levenberg-Marquardt on the bearings
            (:mod:`vinkit.init.refine`); False returns the papers' closed form as is.
        estimate_accel_bias: ``b_a`` as three more linear unknowns (and refined).
        accel_bias_sigma: with ``estimate_accel_bias``, a prior ``b_a ~ N(ba, sigma^2)``
            [m/s^2] instead: the closed form keeps ``b_a`` at the given value and only the
            refinement estimates it (needs ``bearing_sigma``; for short windows, where the
            linear unknowns cannot separate ``b_a`` from gravity).
        estimate_gyro_bias: estimate ``b_g`` in the refinement (needs ``refine``).
        iterations: maximum refinement iterations.
        bearing_sigma: bearing noise [rad]: sets the rank tolerance (``default_rank_tol``) and
            scales the covariance.
        rank_tol: explicit relative rank tolerance (overrides the one from ``bearing_sigma``).
        noise: :class:`vinkit.sensors.ImuNoise` passed to the preintegration (covariance only).
        reject_outliers: drop the feature with the largest RMS bearing error while it exceeds
            ``3 bearing_sigma`` (without ``bearing_sigma``: 3x the median feature's), solving
            again each time, for up to ``max(3, N_f / 4)`` rounds (wrong associations in real
            tracks).
    """

    def __init__(
        self,
        gravity: float = GRAVITY,
        T_BS: Array | None = None,
        model: str = "cpi1",
        constrain_gravity: bool = True,
        refine: bool = True,
        estimate_accel_bias: bool = False,
        accel_bias_sigma: float | None = None,
        estimate_gyro_bias: bool = False,
        iterations: int = 30,
        bearing_sigma: float | None = None,
        rank_tol: float | None = None,
        noise=None,
        reject_outliers: bool = False,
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
        if estimate_gyro_bias and not (refine and constrain_gravity):
            raise VinkitError("estimate_gyro_bias needs refine=True and constrain_gravity=True")
        if accel_bias_sigma is not None and not (
            estimate_accel_bias and refine and bearing_sigma is not None and accel_bias_sigma > 0.0
        ):
            raise VinkitError("accel_bias_sigma > 0 needs estimate_accel_bias, refine and bearing_sigma")
        if bearing_sigma is not None and not (np.isfinite(bearing_sigma) and bearing_sigma > 0.0):
            raise VinkitError(f"bearing_sigma must be a positive angle [rad], got {bearing_sigma!r}")
        self.gravity = float(gravity)
        self.T_BS = T
        self.model = model
        self.constrain_gravity = constrain_gravity
        self.refine = refine and constrain_gravity
        self.estimate_accel_bias = estimate_accel_bias
        self.accel_bias_sigma = accel_bias_sigma
        # With a prior the closed form keeps b_a fixed (no linear unknowns): see accel_bias_sigma.
        self._linear_ba = estimate_accel_bias and accel_bias_sigma is None
        self.estimate_gyro_bias = estimate_gyro_bias
        self.iterations = int(iterations)
        self.bearing_sigma = bearing_sigma
        self.rank_tol = default_rank_tol(bearing_sigma) if rank_tol is None else float(rank_tol)
        self.noise = noise
        self.reject_outliers = reject_outliers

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
            bg: gyroscope bias [rad/s] to integrate with (the start of its refinement).
            ba: accelerometer bias [m/s^2] to integrate with (``bias_accel`` is it plus the
                estimated correction when ``estimate_accel_bias``).

        Raises:
            VinkitError: malformed input (NaN bearings, zero-length window, ...).
            InfiniteSolutionsError: the data admit infinitely many solutions (with why).
        """
        mu = unit_bearings(bearings)
        first_model = "cpi1" if self.model == "cpi2" else self.model
        terms = imu_terms(t, gyro, accel, t_images, first_model, bg, ba, self.noise, self.gravity)
        result = self.solve_terms(terms, mu)
        if self.model != "cpi2" and not self.estimate_gyro_bias:
            return result
        # Re-integrate at the estimate: the bias steps use the first-order model of CPI eq. 75,
        # whose error (~|J_q db|^2) is comparable to bearing noise for biases of 0.01 rad/s over
        # seconds; CPI Model 2 needs the orientation w.r.t. gravity (roll, pitch; yaw irrelevant).
        for _ in range(_REINTEGRATIONS):
            bg_k = result.bias_gyro if self.estimate_gyro_bias else bg
            R_lin = _rotation_from_roll_pitch(result.roll, result.pitch)
            terms = imu_terms(t, gyro, accel, t_images, self.model, bg_k, ba, self.noise, self.gravity, R_lin)
            result = self.solve_terms(terms, mu)
            if not self.estimate_gyro_bias or np.linalg.norm(result.bias_gyro - bg_k) < 1e-7:
                break
        return result

    def solve_terms(self, terms: ImuTerms, bearings: Array) -> ClosedFormResult:
        """Solve from precomputed IMU terms (``R_0j``, ``alpha_j``) and bearings (see :meth:`solve`)."""
        mu = unit_bearings(bearings)
        if not self.reject_outliers:
            return self._solve_terms(terms, mu)
        keep = np.ones(mu.shape[1], dtype=bool)
        result = self._solve_terms(terms, mu)
        # One feature per round, the worst: wrong tracks contaminate the whole solution, so only
        # the largest error is a reliable outlier sign until they are gone.
        for _ in range(max(_REJECTION_ROUNDS, mu.shape[1] // 4)):
            rms = result.solutions[0].feature_rms
            # With a known noise level the test is absolute (a contaminated solution inflates the
            # median of every feature's error); otherwise relative to the median feature.
            sigma = self.bearing_sigma
            limit = 3.0 * float(sigma) if sigma is not None else 3.0 * float(np.median(rms))
            worst = int(np.argmax(rms))
            if rms[worst] <= limit or keep.sum() <= 1:
                break
            trial = keep.copy()
            trial[np.flatnonzero(keep)[worst]] = False
            try:
                result, keep = self._solve_terms(terms, mu[:, trial]), trial
            except DegenerateProblemError:
                break
        return _expand(result, keep)

    def _solve_terms(self, terms: ImuTerms, mu: Array) -> ClosedFormResult:
        if self.estimate_gyro_bias:
            if terms.J_R is None or terms.J_alpha is None:
                raise VinkitError("gyro-bias estimation needs ImuTerms.J_R and J_alpha")
            # Start from the bias that makes the IMU rotations agree with vision-only ones.
            d = gyro_bias_from_rotations(terms, vision_rotations(mu, self.T_BS))
            if d is not None and np.linalg.norm(d) < _MAX_GYRO_BIAS_INIT:
                terms = terms.corrected(d)
        system = build_system(terms, mu, self.T_BS, self._linear_ba)
        solv = classify(system.A, system.layout, terms.n_images, self.rank_tol)
        if solv.kind == "infinite":
            raise InfiniteSolutionsError(solv)
        starts = self._closed_form(system, solv)
        candidates = [self._finish(terms, mu, system, x) for x in starts]
        candidates.sort(key=lambda c: c[0].cost)
        # Refinement can bring both closed-form solutions to the same point (e.g. when one of
        # them puts features behind the camera): report distinct solutions only.
        unique = [candidates[0]]
        for c in candidates[1:]:
            if all(np.linalg.norm(c[0].G - u[0].G) + np.linalg.norm(c[0].V - u[0].V) > 1e-6 for u in unique):
                unique.append(c)
        candidates = unique
        solutions = [c[0] for c in candidates]
        best, cov, iterations = candidates[0]
        return ClosedFormResult(
            V=best.V,
            G=best.G,
            roll=best.roll,
            pitch=best.pitch,
            features=best.features,
            lambdas=best.lambdas,
            residual_rms=float(np.sqrt(best.cost / mu[..., 0].size)),
            covariance=cov,
            solvability=solv.kind,
            explanation=solv.explanation,
            solutions=solutions,
            bias_gyro=best.bg,
            bias_accel=best.ba,
            iterations=iterations,
            solvability_detail=solv,
        )

    def classify(self, terms: ImuTerms, bearings: Array) -> Solvability:
        """Solvability of the problem (FnT Thm. 6) without solving it."""
        system = build_system(terms, unit_bearings(bearings), self.T_BS, self._linear_ba)
        return classify(system.A, system.layout, terms.n_images, self.rank_tol)

    # -- internals ----------------------------------------------------------------------------

    def _closed_form(self, system: ReducedSystem, solv: Solvability) -> list[Array]:
        """Closed-form unknowns ``[G, V, (b_a), lambda_0]`` of each admissible solution."""
        if self.constrain_gravity:
            stationary = gravity_constrained_lstsq(system.A, system.b, system.layout, self.gravity)
            if not stationary:
                raise DegenerateProblemError("no point satisfies |G| = g (constrained solve failed)")
            return [st.x for st in stationary[: 2 if solv.kind == "two" else 1]]
        if solv.kind == "two":
            raise DegenerateProblemError(
                f"without the gravity constraint this problem is underdetermined: {solv.explanation}"
            )
        x, *_ = np.linalg.lstsq(system.A, system.b, rcond=None)
        return [x]

    def _finish(
        self, terms: ImuTerms, mu: Array, system: ReducedSystem, x: Array
    ) -> tuple[Solution, Array, int]:
        """Refine one closed-form solution (if asked) and package it with its covariance."""
        lay = system.layout
        G, V = x[lay.G], x[lay.V]
        F = x[lay.lam0][:, None] * system.mu[0] + self.T_BS[:3, 3]
        dba = x[lay.ba] if lay.accel_bias else np.zeros(3)
        n_f = mu.shape[1]
        refined = False
        if self.refine:
            start_terms = terms.accel_corrected(dba) if lay.accel_bias else terms
            # Two starts: the closed form itself and the closed form at its best bearing scale
            # (_best_scale); the refined end with the lower cost wins, unless it ran away: ranges
            # more than 30x from its start, or more than 3x and still moving at the iteration limit.
            starts = [(V, F)]
            V_s, F_s = _best_scale(start_terms, mu, self.T_BS, G, V, F)
            if not np.allclose(V_s, V):
                starts.append((V_s, F_s))
            best_cost = np.inf
            for V0, F0 in starts:
                cand = refine_on_bearings(
                    start_terms, mu, self.T_BS, G, V0, F0, self.gravity,
                    self.estimate_gyro_bias, self.estimate_accel_bias, self.iterations,
                    0.0 if self.accel_bias_sigma is None else self.bearing_sigma / self.accel_bias_sigma,
                )
                ratio = _range_ratio(start_terms, mu, self.T_BS, (G, V0, F0), (cand.G, cand.V, cand.F))
                limit = _MAX_SCALE_CHANGE * (10.0 if cand.converged else 1.0)
                ok = 1.0 / limit < ratio < limit
                if ok and cand.cost < best_cost:
                    ref, best_cost, refined = cand, cand.cost, True
        if refined:
            G, V, F = ref.G, ref.V, ref.F
            bg = start_terms.bg + ref.dbg if self.estimate_gyro_bias else None
            final_terms = start_terms.corrected(ref.dbg) if self.estimate_gyro_bias else start_terms
            if self.estimate_accel_bias:
                final_terms = final_terms.accel_corrected(ref.dba)
            cov = self._bearing_covariance(ref.jacobian, ref.tangent, ref.cost, n_f)
            iterations = ref.iterations
        else:
            # No refinement asked, or it ran away from the closed form (below): keep the closed form.
            bg = terms.bg.copy() if self.estimate_gyro_bias else None
            final_terms, iterations = terms.accel_corrected(dba) if lay.accel_bias else terms, 0
            cov = self._metric_covariance(system, x)
        r, ranges = bearing_residual(final_terms, mu, self.T_BS, G, V, F)
        roll, pitch = roll_pitch_from_gravity(G)
        sol = Solution(
            V=V.copy(), G=G.copy(), roll=roll, pitch=pitch, features=F.copy(), lambdas=ranges,
            bg=bg, ba=final_terms.ba if self.estimate_accel_bias else None, cost=float(r @ r),
            feature_rms=np.sqrt(np.mean(r.reshape(mu.shape) ** 2, axis=(0, 2)) * 1.5),
        )
        return sol, cov, iterations

    def _scale(self, cost: float, dof: int) -> float:
        if self.bearing_sigma is not None:
            return float(self.bearing_sigma) ** 2
        return cost / dof if dof > 0 else np.nan

    def _bearing_covariance(self, J: Array, B_G: Array, cost: float, n_f: int) -> Array:
        """``sigma^2 (J^T J)^-1`` mapped from ``[dG (2), ...]`` to ``[G (3), ...]``."""
        n = J.shape[1]
        # Each chordal residual has 3 components but only 2 degrees of freedom.
        dof = 2 * J.shape[0] // 3 - n
        T = np.zeros((n + 1, n))
        T[:3, :2] = B_G
        T[3:, 2:] = np.eye(n - 2)
        return self._scale(cost, dof) * (T @ _safe_inverse(J.T @ J) @ T.T)

    def _metric_covariance(self, system: ReducedSystem, x: Array) -> Array:
        """Closed-form covariance over ``[G, V, features, (b_a)]`` from the metric system."""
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
        cost = float(np.sum((A @ x - system.b) ** 2))
        dof = J.shape[0] - J.shape[1]
        sigma2 = cost / dof if dof > 0 else np.nan
        cov_x = sigma2 * (T @ _safe_inverse(J.T @ J) @ T.T)
        # [G, V, (b_a), lambda_0] -> [G, V, F = lambda_0 R_BC mu_0 + p_BC, (b_a)]
        n_f = lay.n_features
        D = np.zeros((6 + 3 * n_f + 3 * lay.accel_bias, n))
        D[:6, :6] = np.eye(6)
        for i in range(n_f):
            D[6 + 3 * i : 9 + 3 * i, lay.lam0.start + i] = system.mu[0, i]
        if lay.accel_bias:
            D[6 + 3 * n_f :, lay.ba] = np.eye(3)
        return D @ cov_x @ D.T


#: A refinement still moving at its iteration limit with ranges this many times (10x that when it
#: converged) larger or smaller than at its start has left the closed form's basin (typically
#: sliding down the valley towards features at infinity when the motion barely excites the scale).
_MAX_SCALE_CHANGE = 3.0


def _best_scale(terms: ImuTerms, mu: Array, T_BS: Array, G: Array, V: Array, F: Array) -> tuple[Array, Array]:
    """``(s V, s F)`` with the scale ``s`` in [0.05, 500] that minimises the bearing cost.

    With weak excitation the metric least squares of FnT eq. 3.9 shrinks the ranges (its noise
    grows with them); on the bearings the scale is not so biased, so a 1-D search over a log grid
    puts the refinement's start in the right basin.
    """
    p = T_BS[:3, 3]
    best, best_cost = 1.0, np.inf
    for s in np.geomspace(0.05, 500.0, 49):
        cost = float(np.sum(bearing_residual(terms, mu, T_BS, G, s * V, s * (F - p) + p)[0] ** 2))
        if cost < best_cost:
            best, best_cost = s, cost
    return best * V, best * (F - p) + p


def _range_ratio(terms: ImuTerms, mu: Array, T_BS: Array, start: tuple, end: tuple) -> float:
    """Median ratio of the refined to the starting ranges (both ``(G, V, F)`` on ``terms``)."""
    r0 = bearing_residual(terms, mu, T_BS, *start)[1]
    r1 = bearing_residual(terms, mu, T_BS, *end)[1]
    return float(np.median(r1 / np.maximum(r0, 1e-12)))


def _expand(result: ClosedFormResult, keep: Array) -> ClosedFormResult:
    """Result on all ``N_f`` features: NaN positions/ranges for the rejected ones, ``inliers`` set."""
    from dataclasses import replace

    def grow(sol: Solution) -> Solution:
        F = np.full((keep.size, 3), np.nan)
        F[keep] = sol.features
        lam = np.full((sol.lambdas.shape[0], keep.size), np.nan)
        lam[:, keep] = sol.lambdas
        rms = np.full(keep.size, np.nan)
        rms[keep] = sol.feature_rms
        return replace(sol, features=F, lambdas=lam, feature_rms=rms)

    solutions = [grow(s) for s in result.solutions]
    return replace(result, features=solutions[0].features, lambdas=solutions[0].lambdas,
                   solutions=solutions, inliers=keep.copy())


def _safe_inverse(H: Array) -> Array:
    try:
        if np.linalg.cond(H) > 1e15:
            return np.full(H.shape, np.nan)
        return np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return np.full(H.shape, np.nan)


def _rotation_from_roll_pitch(roll: float, pitch: float) -> Array:
    """``R_WB = Ry(pitch) Rx(roll)`` (yaw 0), the inverse of :func:`roll_pitch_from_rotation`."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("ZYX", [0.0, pitch, roll]).as_matrix()


__all__ = [
    "ChiSquare",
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
