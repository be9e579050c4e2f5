"""The linear system of closed-form VI-SfM (Martinelli, FnT 2013 eq. 3.5-3.9; ICRA 2011 eq. 8-12).

Frames (``../shared/CONVENTIONS.md``): ``B_j`` is the IMU (body) frame at the image time ``t_j``,
``C`` the camera, ``T_BS = (R_BC, p_BC)`` the camera pose in the body frame. Everything is
expressed in ``B_0``, the body frame of the first image (the papers' local frame at ``T_in``).

For feature ``i`` seen with unit bearing ``mu_j^i`` (camera frame) at range ``lambda_j^i`` in image
``j``, eq. 3.5 with the extrinsics made explicit reads::

    -G t_j^2/2 - V t_j + lambda_0^i R_BC mu_0^i - lambda_j^i R_0j R_BC mu_j^i
        = alpha_j + (R_0j - I) p_BC                                   (FnT eq. 3.6 / 3.7)

with ``R_0j`` the IMU rotation ``R_{B_0 B_j}``, ``alpha_j`` the preintegrated position-like term
``int int R_0s (a_m - b_a)`` (gravity not included; FnT's ``S_j``), ``V`` the velocity and ``G`` the
gravity, both in ``B_0``. The papers assume ``T_BS = I``; the lever arm ``p_BC`` moves into the
right-hand side and ``R_BC`` into the bearings.

Every ``lambda_j^i`` with ``j >= 1`` appears in one 3-row block only, so it is eliminated exactly
by projecting that block on the plane orthogonal to its bearing (a Schur complement of the
block-diagonal part of FnT's ``Xi``). The reduced matrix has the same null space dimension as
``Xi`` (each eliminated ``lambda`` is a function of the rest) and the same least-squares
minimiser, at ``2 (n_i - 1) N_f`` rows and ``6 + N_f`` (``+ 3`` with accelerometer bias) columns.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vinkit.errors import VinkitError
from vinkit.geometry import Exp
from vinkit.geometry.so3 import Array


@dataclass(frozen=True)
class ImuTerms:
    """IMU quantities of FnT eq. 3.5 at the ``n_i`` image times, relative to the first image.

    Attributes:
        t: (n_i,) image times [s] relative to the first one (``t[0] = 0``, increasing).
        R: (n_i, 3, 3) ``R_{B_0 B_j}`` (maps frame ``B_j`` into ``B_0``; ``R[0] = I``).
        alpha: (n_i, 3) ``int_0^{t_j} int R_{0s} (a_m - b_a) ds ds`` in ``B_0`` [m] (no gravity).
        J_R: (n_i, 3, 3) gyro-bias Jacobian of ``R``: ``R(b_g + d) = R Exp(J_R d)`` [rad/(rad/s)],
            or None.
        J_alpha: (n_i, 3, 3) ``d alpha / d b_g`` [m/(rad/s)], or None.
        H_alpha: (n_i, 3, 3) ``d alpha / d b_a`` [s^2] (exact: alpha is linear in ``b_a``), or None.
        bg: gyroscope bias [rad/s] the terms were integrated with.
        ba: accelerometer bias [m/s^2] the terms were integrated with.
    """

    t: Array
    R: Array
    alpha: Array
    J_R: Array | None = None
    J_alpha: Array | None = None
    H_alpha: Array | None = None
    bg: Array = field(default_factory=lambda: np.zeros(3))
    ba: Array = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        n = np.shape(self.t)[0] if np.ndim(self.t) == 1 else -1
        if n < 1 or np.shape(self.R) != (n, 3, 3) or np.shape(self.alpha) != (n, 3):
            raise VinkitError(
                f"ImuTerms expects t (n,), R (n,3,3), alpha (n,3); got {np.shape(self.t)}, "
                f"{np.shape(self.R)}, {np.shape(self.alpha)}"
            )
        for name in ("t", "R", "alpha"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise VinkitError(f"ImuTerms.{name} contains NaN or inf")
        if abs(self.t[0]) > 1e-12 or np.any(np.diff(self.t) <= 0.0):
            raise VinkitError(f"ImuTerms.t must start at 0 and increase strictly, got {self.t}")

    @property
    def n_images(self) -> int:
        return int(self.t.shape[0])

    def corrected(self, dbg: Array) -> ImuTerms:
        """First-order gyro-bias update (CPI eq. 71-73 style): ``R Exp(J_R d)``, ``alpha + J_alpha d``."""
        if self.J_R is None or self.J_alpha is None:
            raise VinkitError("gyro-bias refinement needs ImuTerms.J_R and J_alpha (bias Jacobians)")
        R = np.stack([Rj @ Exp(Jj @ dbg) for Rj, Jj in zip(self.R, self.J_R, strict=True)])
        alpha = self.alpha + self.J_alpha @ dbg
        return ImuTerms(self.t, R, alpha, self.J_R, self.J_alpha, self.H_alpha, self.bg + dbg, self.ba)

    def accel_corrected(self, dba: Array) -> ImuTerms:
        """Terms at ``b_a + dba``: ``alpha + H_alpha dba`` (exact, ``alpha`` is linear in ``b_a``)."""
        if self.H_alpha is None:
            raise VinkitError("accelerometer-bias unknowns need ImuTerms.H_alpha")
        alpha = self.alpha + self.H_alpha @ dba
        return ImuTerms(self.t, self.R, alpha, self.J_R, self.J_alpha, self.H_alpha, self.bg, self.ba + dba)


@dataclass(frozen=True)
class Layout:
    """Column layout of the reduced system: ``[G (3), V (3), b_a (3, optional), lambda_0 (N_f)]``."""

    n_features: int
    accel_bias: bool

    @property
    def G(self) -> slice:
        return slice(0, 3)

    @property
    def V(self) -> slice:
        return slice(3, 6)

    @property
    def ba(self) -> slice:
        return slice(6, 9) if self.accel_bias else slice(6, 6)

    @property
    def lam0(self) -> slice:
        start = 9 if self.accel_bias else 6
        return slice(start, start + self.n_features)

    @property
    def n_unknowns(self) -> int:
        return self.lam0.stop


@dataclass(frozen=True)
class ReducedSystem:
    """``A x = b`` after eliminating ``lambda_j^i, j >= 1`` (module docstring).

    Attributes:
        A: (2 (n_i-1) N_f, n) reduced matrix; rows grouped by image then feature, 2 per block.
        b: right-hand side.
        layout: column layout.
        mu: (n_i, N_f, 3) bearings rotated into ``B_0`` (``R_0j R_BC mu_j^i``).
        rows: (n_i-1, N_f, 3, n+1) the un-reduced 3-row blocks ``[Xi_x | S]`` (without the
            ``lambda_j`` column), to recover ``lambda_j`` and metric residuals.
    """

    A: Array
    b: Array
    layout: Layout
    mu: Array
    rows: Array

    def full_residual(self, x: Array) -> tuple[Array, Array]:
        """``(lambda_j, r)``: ranges [m] of images ``j >= 1`` (n_i-1, N_f) and 3-D residuals in ``B_0``.

        ``r`` (n_i-1, N_f, 3) is the residual of FnT eq. 3.9 at ``x`` with the optimal
        ``lambda_j`` (the part of each block orthogonal to its bearing).
        """
        w = self.rows[..., :-1] @ x - self.rows[..., -1]
        mu = self.mu[1:]
        lam = np.einsum("jik,jik->ji", mu, w)
        return lam, w - lam[..., None] * mu


def unit_bearings(bearings: np.ndarray, name: str = "bearings") -> Array:
    """(n_i, N_f, 3) unit vectors from unit/unnormalised 3-vectors or normalised coords ``(x/z, y/z)``."""
    b = np.asarray(bearings, dtype=float)
    if b.ndim != 3 or b.shape[-1] not in (2, 3):
        raise VinkitError(f"{name} must have shape (n_images, n_features, 3 or 2), got {b.shape}")
    if b.shape[0] < 1 or b.shape[1] < 1:
        raise VinkitError(f"{name} needs at least one image and one feature, got shape {b.shape}")
    if not np.all(np.isfinite(b)):
        bad = np.argwhere(~np.isfinite(b).all(axis=-1))[0]
        raise VinkitError(f"{name} has NaN/inf at image {bad[0]}, feature {bad[1]}")
    if b.shape[-1] == 2:
        b = np.concatenate([b, np.ones(b.shape[:-1] + (1,))], axis=-1)
    norm = np.linalg.norm(b, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise VinkitError(f"{name} contains zero-length bearing vectors")
    return b / norm


def tangent_basis(u: Array) -> Array:
    """(..., 3, 2) orthonormal bases of the planes orthogonal to the unit vectors ``u`` (..., 3)."""
    if u.ndim == 1:  # single vector: plain arithmetic, no broadcasting machinery (hot path)
        x, y, z = u
        ax, ay, az = abs(x), abs(y), abs(z)
        if ax <= ay and ax <= az:
            e1 = np.array([0.0, z, -y])
        elif ay <= az:
            e1 = np.array([-z, 0.0, x])
        else:
            e1 = np.array([y, -x, 0.0])
        e1 /= np.sqrt(e1 @ e1)
        e2 = np.array([y * e1[2] - z * e1[1], z * e1[0] - x * e1[2], x * e1[1] - y * e1[0]])
        return np.column_stack([e1, e2])
    # Pick the coordinate axis least aligned with u, so the cross product is well conditioned.
    axis = np.eye(3)[np.argmin(np.abs(u), axis=-1)]
    e1 = np.cross(u, axis)
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    e2 = np.cross(u, e1)
    return np.stack([e1, e2], axis=-1)


def build_system(
    terms: ImuTerms, bearings: Array, T_BS: Array | None = None, accel_bias: bool = False
) -> ReducedSystem:
    """Assemble FnT eq. 3.9 for ``terms`` and unit camera-frame ``bearings`` (n_i, N_f, 3), reduced.

    With ``accel_bias`` the unknown ``delta b_a`` (relative to ``terms.ba``) enters through
    ``alpha(b_a) = alpha + H_alpha delta b_a`` (FnT refs [36-38]).
    """
    n_i, n_f = bearings.shape[:2]
    if n_i != terms.n_images:
        raise VinkitError(f"bearings has {n_i} images but the IMU terms have {terms.n_images}")
    if accel_bias and terms.H_alpha is None:
        raise VinkitError("accelerometer-bias unknowns need ImuTerms.H_alpha")
    T = np.eye(4) if T_BS is None else np.asarray(T_BS, dtype=float)
    R_BC, p_BC = T[:3, :3], T[:3, 3]
    layout = Layout(n_f, accel_bias)
    n = layout.n_unknowns

    mu = np.einsum("jab,bc,jic->jia", terms.R, R_BC, bearings)  # R_0j R_BC mu_j^i
    t = terms.t[1:]
    rows = np.zeros((n_i - 1, n_f, 3, n + 1))
    eye = np.eye(3)
    rows[..., layout.G] = (-0.5 * t**2)[:, None, None, None] * eye
    rows[..., layout.V] = (-t)[:, None, None, None] * eye
    if accel_bias:
        rows[..., layout.ba] = -terms.H_alpha[1:, None]
    for i in range(n_f):
        rows[:, i, :, layout.lam0.start + i] = mu[0, i]
    rhs = terms.alpha[1:] + np.einsum("jab,b->ja", terms.R[1:] - eye, p_BC)
    rows[..., -1] = rhs[:, None, :]

    N = tangent_basis(mu[1:])  # (n_i-1, N_f, 3, 2)
    reduced = np.einsum("jiak,jian->jikn", N, rows).reshape(-1, n + 1)
    return ReducedSystem(reduced[:, :-1], reduced[:, -1], layout, mu, rows)

