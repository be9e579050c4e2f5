"""GTSAM factors of the sliding-window VIO: inverse-depth reprojection, our IMU factor, priors.

Variables (one set per image time ``k``; ``gtsam.symbol_shorthand`` letters):

* ``R(k)`` ``gtsam.Rot3`` orientation ``R_WB`` (GTSAM's ``Rot3.retract`` is ``R Exp(d)``, i.e. the
  right perturbation of ``../shared/CONVENTIONS.md``),
* ``P(k)`` position ``p_WB`` [m], ``V(k)`` velocity in W [m/s] (3-vectors, additive error),
* ``B(k)`` biases ``[b_g, b_a]`` [rad/s, m/s^2] (6-vector),
* ``L(j)`` a feature in inverse depth ``[alpha, beta, rho]`` anchored in camera 0 at its first
  in-window image time (CPI eq. 108).

The visual factor is one ``gtsam.CustomFactor`` per feature *track* (all its in-window
observations), vectorized with numpy: one Python call per track instead of one per observation.
The Cauchy loss is applied per observation inside the factor by the robust-residual transform
``r' = sqrt(2 rho(|r|^2)) r / |r|`` with its exact Jacobian, so that ``0.5 |r'|^2`` equals
GTSAM's ``mEstimator.Cauchy`` loss of that observation (the same cost as wrapping each observation
in ``noiseModel.Robust.Create(Cauchy, base)``; :func:`observation_factors` builds that variant for
comparison and tests).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, L, P, R, V
from numba import njit

from vinkit.estimation.vio.window import PixelNoise
from vinkit.geometry.so3 import Array

__all__ = [
    "B",
    "L",
    "P",
    "R",
    "V",
    "CameraExtrinsics",
    "TrackObservations",
    "cauchy_transform",
    "imu_factor",
    "observation_factors",
    "track_factor",
]


@dataclass(frozen=True)
class CameraExtrinsics:
    """Camera-in-body poses of a rig: ``R_BC[j]`` (3x3) and ``p_BC[j]`` [m] of camera ``j``."""

    R_BC: Array  # (n_cams, 3, 3)
    p_BC: Array  # (n_cams, 3)

    @classmethod
    def from_T_BS(cls, T_BS: Sequence[Array]) -> CameraExtrinsics:
        """From the 4x4 ``T_BS`` of each camera (EuRoC ``sensor.yaml``)."""
        T = np.asarray(T_BS, dtype=float).reshape(-1, 4, 4)
        return cls(T[:, :3, :3].copy(), T[:, :3, 3].copy())

    @property
    def n_cams(self) -> int:
        return len(self.R_BC)


@dataclass
class TrackObservations:
    """The in-window observations of one feature, anchored in camera 0 at frame ``anchor``.

    Attributes:
        anchor: frame index (variable index ``k``) of the anchor image time.
        frames: (N,) frame index of each observation (may equal ``anchor``: cases (i)/(ii) of App. C).
        cams: (N,) camera index of each observation.
        xy: (N, 2) measured normalized coordinates (undistorted ``x/z, y/z``).
    """

    anchor: int
    frames: np.ndarray
    cams: np.ndarray
    xy: Array


@njit(cache=True)
def _track_kernel(lm, Rs, ps, slot, cams, xy, R_BC, p_BC, sigma, k, jac, td, vel, ext_col, td_col, n_calib, intr,
                  models, intr_col, pix_noise=False):
    """Residuals and Jacobians of N observations of one inverse-depth feature (CPI eq. 106–111).

    ``Rs``/``ps`` (F, 3, 3)/(F, 3) are the body poses of the track's frames, slot 0 the anchor;
    observation ``n`` is in slot ``slot[n]`` by camera ``cams[n]``. With ``m = [alpha, beta, 1]``::

        u = R_BC0 m + rho p_BC0                                   (anchor body frame, times rho)
        q = R_k^T (R_a u + rho (p_a - p_k)),   h = R_CjB (q - rho p_BCj)   (eq. 111 / 172)
        e = Pi(h) - z                                             (eq. 106, 110)

    and, for right perturbations ``R Exp(dth)`` (App. C eq. 173–179 in our frames, H_proj eq. 166)::

        de/dth_a = -Hp R_CjB R_k^T R_a [u]x     de/dp_a = rho Hp R_CjB R_k^T
        de/dth_k =  Hp R_CjB [q]x               de/dp_k = -rho Hp R_CjB R_k^T
        de/d(alpha, beta) = Hp R_CjB R_k^T R_a R_BC0[:, :2]
        de/drho = Hp R_CjB (R_k^T (R_a p_BC0 + p_a - p_k) - p_BCj)

    At the anchor time (slot 0: cases (i)/(ii) of App. C) the pose terms cancel and are left out.
    The residual is whitened by ``sigma`` and, for ``k > 0``, Cauchy-robustified per observation
    (see :func:`cauchy_transform`). Returns ``r`` (2N,) and the compact Jacobian ``H`` (2N, 15)
    with columns ``[lm, th_a, p_a, th_k, p_k]``: every observation touches only the anchor's pose
    and its own frame's (``slot[n]``; both pose blocks are zero at the anchor time);
    :func:`dense_track_jacobian` spreads it over all the track's frames. Empty when ``jac`` is
    false.

    Calibration (issue 16): with the time offset ``td`` [s] and each observation's image velocity
    ``vel`` (N, 2) [1/s] the residual is ``Pi(h) - z + td z_dot`` (see
    :class:`~.window.Calibration`). ``Jc`` (2N, ``n_calib``), the third output, holds the
    Jacobian w.r.t. the calibration rows: camera ``j``'s extrinsics at ``ext_col[j]`` (``-1``: not
    estimated), for right perturbations ``R_BC Exp(phi)``::

        de/dphi_j  = A [h]x                 de/dp_BCj  = -rho A R_CjB           (observing camera)
        de/dphi_0 -= W_u R_BC0 [m]x         de/dp_BC0 +=  rho W_u              (anchor camera 0)
        de/dtd     = D z_dot                                                    (at ``td_col``)

    with ``A`` the whitened, robust projection Jacobian w.r.t. ``h``, ``W_u = A R_CjB R_k^T R_a``
    and ``D`` the whitening/robust 2x2 factor.

    Intrinsics (``intr_col[j] >= 0`` for camera ``j``): the residual is in raw pixels, ``pi(K_j,
    d_j; Pi(h) + td z_dot) - z`` (CPI eq. 104) with ``xy`` holding the pixels ``z`` and ``sigma``
    in pixels; ``D`` then includes ``d pi / d xy`` and the intrinsics' columns are ``D_robust d pi /
    d [fu, fv, cu, cv, d0..d3]`` (:func:`_distort_project`).

    Pixel noise (``pix_noise``): the pixel noise is white in the raw image, so a normalized
    coordinate ``z`` carries the covariance ``sigma^2 P^-1 P^-T`` with ``P = d pi / d xy`` the
    Jacobian of camera ``j``'s projection (``intr[j]``, ``models[j]``) at ``z``, up to 2x larger
    than ``sigma / f`` at the edge of a distorted lens. The residual of a camera whose intrinsics
    are not states is then whitened by ``P(z) / sigma`` (``sigma`` in pixels), the first-order
    pixel error, instead of the isotropic ``1 / sigma``.

    Written with scalar loops over 3-vectors: numba's small-matrix ``@`` allocates and calls BLAS,
    which made the kernel ~5x slower (``benchmarks/vio_bench.py``).
    """
    N = slot.shape[0]
    alpha, beta, rho = lm[0], lm[1], lm[2]
    R0 = R_BC[0]
    Ra, pa = Rs[0], ps[0]
    u = np.empty(3)
    Rau = np.empty(3)
    Rapb = np.empty(3)  # R_a p_BC0 + p_a
    for i in range(3):
        u[i] = R0[i, 0] * alpha + R0[i, 1] * beta + R0[i, 2] + rho * p_BC[0, i]
    for i in range(3):
        Rau[i] = Ra[i, 0] * u[0] + Ra[i, 1] * u[1] + Ra[i, 2] * u[2]
        Rapb[i] = Ra[i, 0] * p_BC[0, 0] + Ra[i, 1] * p_BC[0, 1] + Ra[i, 2] * p_BC[0, 2] + pa[i]
    r = np.zeros(2 * N)
    H = np.zeros((2 * N, 15)) if jac else np.zeros((0, 0))
    Jc = np.zeros((2 * N, n_calib)) if jac else np.zeros((0, 0))
    Jt = np.zeros((2, 8))
    w = np.empty(3)
    q = np.empty(3)
    h = np.empty(3)
    dr = np.empty(3)
    W = np.empty((2, 3))
    WM = np.empty((2, 3))
    WMRa = np.empty((2, 3))
    for n in range(N):
        s = slot[n]
        c = cams[n]
        Rk, pk = Rs[s], ps[s]
        Rc, pc = R_BC[c], p_BC[c]
        for i in range(3):
            w[i] = Rau[i] + rho * (pa[i] - pk[i])
        for i in range(3):  # q = R_k^T w
            q[i] = Rk[0, i] * w[0] + Rk[1, i] * w[1] + Rk[2, i] * w[2]
        for i in range(3):  # h = R_BC^T (q - rho p_BC)
            h[i] = (Rc[0, i] * (q[0] - rho * pc[0]) + Rc[1, i] * (q[1] - rho * pc[1])
                    + Rc[2, i] * (q[2] - rho * pc[2]))
        hz = h[2] if abs(h[2]) > 1e-9 else 1e-9
        v0, v1 = (vel[n, 0], vel[n, 1]) if td != 0.0 or td_col >= 0 else (0.0, 0.0)
        m0, m1 = h[0] / hz + td * v0, h[1] / hz + td * v1
        P00, P01, P10, P11 = 1.0, 0.0, 0.0, 1.0  # d (measurement space) / d (normalized xy)
        s00, s01, s10, s11 = 1.0 / sigma, 0.0, 0.0, 1.0 / sigma  # whitening of the measurement error
        if intr_col[c] >= 0:
            m0, m1, P00, P01, P10, P11 = _distort_project(m0, m1, intr[c], models[c], Jt)
        elif pix_noise:
            _, _, s00, s01, s10, s11 = _distort_project(xy[n, 0], xy[n, 1], intr[c], models[c], Jt)
            s00, s01, s10, s11 = s00 / sigma, s01 / sigma, s10 / sigma, s11 / sigma
        dz0, dz1 = m0 - xy[n, 0], m1 - xy[n, 1]
        e0 = s00 * dz0 + s01 * dz1
        e1 = s10 * dz0 + s11 * dz1
        # Cauchy transform r' = g r, dr'/dr = g I + dg r r^T (x = |r|^2 / k^2).
        g, dg = 1.0, 0.0
        if k > 0.0:
            x = (e0 * e0 + e1 * e1) / (k * k)
            if x < 1e-8:
                g, dg = 1.0 - 0.25 * x, -0.5 / (k * k)
            else:
                lg = math.log1p(x)
                g = math.sqrt(lg / x)
                dg = (1.0 / (1.0 + x) - lg / x) / (x * g * k * k)
        r[2 * n] = g * e0
        r[2 * n + 1] = g * e1
        if not jac:
            continue
        # A = D Hp (2x3): robust weight times whitening (D = G S), times the projection Jacobian.
        G00, G01, G11 = g + dg * e0 * e0, dg * e0 * e1, g + dg * e1 * e1
        d00, d01 = G00 * s00 + G01 * s10, G00 * s01 + G01 * s11
        d10, d11 = G01 * s00 + G11 * s10, G01 * s01 + G11 * s11
        iz = 1.0 / hz
        q00, q01 = d00 * P00 + d01 * P10, d00 * P01 + d01 * P11  # D P: robust, whitened, projected
        q10, q11 = d10 * P00 + d11 * P10, d10 * P01 + d11 * P11
        a00, a01, a02 = q00 * iz, q01 * iz, -(q00 * h[0] + q01 * h[1]) * iz * iz
        a10, a11, a12 = q10 * iz, q11 * iz, -(q10 * h[0] + q11 * h[1]) * iz * iz
        for j in range(3):  # W = A R_CB = A R_BC^T
            W[0, j] = a00 * Rc[j, 0] + a01 * Rc[j, 1] + a02 * Rc[j, 2]
            W[1, j] = a10 * Rc[j, 0] + a11 * Rc[j, 1] + a12 * Rc[j, 2]
        for i in range(2):
            for j in range(3):  # WM = W R_k^T
                WM[i, j] = W[i, 0] * Rk[j, 0] + W[i, 1] * Rk[j, 1] + W[i, 2] * Rk[j, 2]
            for j in range(3):  # WMRa = WM R_a
                WMRa[i, j] = WM[i, 0] * Ra[0, j] + WM[i, 1] * Ra[1, j] + WM[i, 2] * Ra[2, j]
        for i in range(3):  # d_rho = R_k^T (R_a p_BC0 + p_a - p_k) - p_BCj
            dr[i] = (Rk[0, i] * (Rapb[0] - pk[0]) + Rk[1, i] * (Rapb[1] - pk[1])
                     + Rk[2, i] * (Rapb[2] - pk[2]) - pc[i])
        for i in range(2):
            row = 2 * n + i
            H[row, 0] = WMRa[i, 0] * R0[0, 0] + WMRa[i, 1] * R0[1, 0] + WMRa[i, 2] * R0[2, 0]
            H[row, 1] = WMRa[i, 0] * R0[0, 1] + WMRa[i, 1] * R0[1, 1] + WMRa[i, 2] * R0[2, 1]
            H[row, 2] = W[i, 0] * dr[0] + W[i, 1] * dr[1] + W[i, 2] * dr[2]
            if s > 0:
                col = 9
                # Row vector times [v]x is the cross product (row x v).
                H[row, col] = W[i, 1] * q[2] - W[i, 2] * q[1]
                H[row, col + 1] = W[i, 2] * q[0] - W[i, 0] * q[2]
                H[row, col + 2] = W[i, 0] * q[1] - W[i, 1] * q[0]
                H[row, 3] = -(WMRa[i, 1] * u[2] - WMRa[i, 2] * u[1])
                H[row, 4] = -(WMRa[i, 2] * u[0] - WMRa[i, 0] * u[2])
                H[row, 5] = -(WMRa[i, 0] * u[1] - WMRa[i, 1] * u[0])
                for j in range(3):
                    H[row, col + 3 + j] = -rho * WM[i, j]
                    H[row, 6 + j] = rho * WM[i, j]
        if n_calib > 0:
            _calib_jacobian(Jc, n, a00, a01, a02, a10, a11, a12, q00, q01, q10, q11, W, WMRa, h, R0, alpha, beta,
                            rho, v0, v1, ext_col[c], ext_col[0], td_col)
            ic = intr_col[c]
            if ic >= 0:
                for m in range(8):
                    Jc[2 * n, ic + m] = d00 * Jt[0, m] + d01 * Jt[1, m]
                    Jc[2 * n + 1, ic + m] = d10 * Jt[0, m] + d11 * Jt[1, m]
    return r, H, Jc


@njit(cache=True)
def _distort_project(x, y, th, model, Jt):
    """Pixels ``(u, v) = K d(x, y)`` of normalized ``(x, y)`` for intrinsics ``th = [fu, fv, cu, cv,
    d0..d3]`` (model 1 radial-tangential ``k1 k2 p1 p2``, 2 equidistant ``k1..k4``, 0 none; the
    models of :mod:`vinkit.vision.camera`), their Jacobian ``d(u, v)/d(x, y)`` as four scalars
    and, in ``Jt`` (2, 8), ``d(u, v)/d th``."""
    fu, fv = th[0], th[1]
    for i in range(2):
        for q in range(8):
            Jt[i, q] = 0.0
    if model == 1:
        k1, k2, p1, p2 = th[4], th[5], th[6], th[7]
        r2 = x * x + y * y
        cr = 1.0 + k1 * r2 + k2 * r2 * r2
        dc = 2.0 * (k1 + 2.0 * k2 * r2)
        xd = cr * x + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = cr * y + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        off = dc * x * y + 2.0 * p1 * x + 2.0 * p2 * y
        j00 = cr + dc * x * x + 2.0 * p1 * y + 6.0 * p2 * x
        j11 = cr + dc * y * y + 6.0 * p1 * y + 2.0 * p2 * x
        j01, j10 = off, off
        Jt[0, 4], Jt[0, 5], Jt[0, 6], Jt[0, 7] = fu * x * r2, fu * x * r2 * r2, fu * 2.0 * x * y, fu * (r2 + 2.0 * x * x)
        Jt[1, 4], Jt[1, 5], Jt[1, 6], Jt[1, 7] = fv * y * r2, fv * y * r2 * r2, fv * (r2 + 2.0 * y * y), fv * 2.0 * x * y
    elif model == 2:
        r = math.sqrt(x * x + y * y)
        t = math.atan(r)
        t2 = t * t
        poly = 1.0 + t2 * (th[4] + t2 * (th[5] + t2 * (th[6] + t2 * th[7])))
        dpoly = 1.0 + t2 * (3.0 * th[4] + t2 * (5.0 * th[5] + t2 * (7.0 * th[6] + t2 * 9.0 * th[7])))
        if r < 1e-9:
            sc, ds, tr = 1.0, 0.0, 1.0
        else:
            sc = t * poly / r
            ds = (dpoly / (1.0 + r * r) - sc) / (r * r)
            tr = t / r
        xd, yd = sc * x, sc * y
        j00, j01, j10, j11 = sc + ds * x * x, ds * x * y, ds * x * y, sc + ds * y * y
        tp = tr  # theta^(2i+1) / r, i = 1..4
        for i in range(4):
            tp *= t2
            Jt[0, 4 + i] = fu * x * tp
            Jt[1, 4 + i] = fv * y * tp
    else:
        xd, yd = x, y
        j00, j01, j10, j11 = 1.0, 0.0, 0.0, 1.0
    Jt[0, 0], Jt[0, 2] = xd, 1.0
    Jt[1, 1], Jt[1, 3] = yd, 1.0
    return fu * xd + th[2], fv * yd + th[3], fu * j00, fu * j01, fv * j10, fv * j11


@njit(cache=True)
def _calib_jacobian(Jc, n, a00, a01, a02, a10, a11, a12, q00, q01, q10, q11, W, WMRa, h, R0, alpha, beta, rho, v0,
                    v1, col_c, col_0, td_col):
    """Observation ``n``'s rows of the calibration Jacobian (see :func:`_track_kernel`)."""
    A = ((a00, a01, a02), (a10, a11, a12))
    for i in range(2):
        row = 2 * n + i
        a = A[i]
        if col_c >= 0:  # observing camera: A [h]x and -rho A R_CB (= -rho W)
            Jc[row, col_c] += a[1] * h[2] - a[2] * h[1]
            Jc[row, col_c + 1] += a[2] * h[0] - a[0] * h[2]
            Jc[row, col_c + 2] += a[0] * h[1] - a[1] * h[0]
            for j in range(3):
                Jc[row, col_c + 3 + j] -= rho * W[i, j]
        if col_0 >= 0:  # anchor camera 0: u = R_BC0 m + rho p_BC0
            b0 = WMRa[i, 0] * R0[0, 0] + WMRa[i, 1] * R0[1, 0] + WMRa[i, 2] * R0[2, 0]
            b1 = WMRa[i, 0] * R0[0, 1] + WMRa[i, 1] * R0[1, 1] + WMRa[i, 2] * R0[2, 1]
            b2 = WMRa[i, 0] * R0[0, 2] + WMRa[i, 1] * R0[1, 2] + WMRa[i, 2] * R0[2, 2]
            Jc[row, col_0] -= b1 - b2 * beta
            Jc[row, col_0 + 1] -= b2 * alpha - b0
            Jc[row, col_0 + 2] -= b0 * beta - b1 * alpha
            for j in range(3):
                Jc[row, col_0 + 3 + j] += rho * WMRa[i, j]
    if td_col >= 0:
        Jc[2 * n, td_col] = q00 * v0 + q01 * v1
        Jc[2 * n + 1, td_col] = q10 * v0 + q11 * v1


def dense_track_jacobian(J: Array, slot: np.ndarray, n_frames: int) -> Array:
    """The compact Jacobian of :func:`_track_kernel` (2N, 15) as (2N, 3 + 6 F) with columns
    ``[lm, th_0, p_0, th_1, p_1, ...]`` over the track's ``n_frames`` frames (slot 0 the anchor)."""
    D = np.zeros((J.shape[0], 3 + 6 * n_frames))
    D[:, :3] = J[:, :3]
    rows = np.flatnonzero(np.repeat(slot, 2) > 0)
    s = np.repeat(slot, 2)[rows]
    D[rows, 3:9] = J[rows, 3:9]
    cols = 3 + 6 * s[:, None] + np.arange(6)
    D[rows[:, None], cols] = J[rows, 9:15]
    return D


def cauchy_transform(r: Array, k: float | None) -> tuple[Array, Array]:
    """Robust-residual transform of whitened 2-D residuals ``r`` (N, 2) for the Cauchy loss.

    Returns ``r' = f(n) r / n`` with ``f(n) = k sqrt(log(1 + n^2/k^2))``, ``n = |r|``, so that
    ``0.5 |r'|^2 = (k^2/2) log(1 + n^2/k^2)`` (GTSAM's ``mEstimator.Cauchy`` loss), and the (N, 2, 2)
    Jacobians ``dr'/dr = g I + (g'/n) r r^T`` with ``g = f/n``. ``k=None`` is the identity.
    (:func:`_track_kernel` applies the same transform inline.)
    """
    N = len(r)
    if k is None:
        return r, np.broadcast_to(np.eye(2), (N, 2, 2))
    n2 = np.einsum("ni,ni->n", r, r)
    x = n2 / (k * k)
    small = x < 1e-8
    xs = np.where(small, 1.0, x)
    log1p = np.log1p(xs)
    g = np.where(small, 1.0 - 0.25 * x, np.sqrt(log1p / xs))
    # g'(n)/n with x = n^2/k^2: (1/(1+x) - log(1+x)/x) / (x g k^2); its x->0 limit is -1/(2k^2).
    dg = np.where(small, -0.5 / (k * k), (1.0 / (1.0 + xs) - log1p / xs) / (xs * g * k * k))
    D = g[:, None, None] * np.eye(2) + dg[:, None, None] * np.einsum("ni,nj->nij", r, r)
    return g[:, None] * r, D


class _Track:
    """One track's observations and the frame layout of its CustomFactor keys."""

    def __init__(self, obs: TrackObservations, lm_key: int, ext: CameraExtrinsics, sigma: float,
                 cauchy_k: float | None, pixel_noise: PixelNoise | None = None):
        self.obs = obs
        self.ext = ext
        # ``pixel_noise``: ``WindowStore.pixel_noise`` (white pixel noise in the raw image).
        self.pix = pixel_noise is not None
        self.intr = pixel_noise.intr if self.pix else np.zeros((ext.n_cams, 8))
        self.models = pixel_noise.models if self.pix else np.zeros(ext.n_cams, np.int64)
        self.sigma = sigma * pixel_noise.focal if self.pix else sigma
        self.k = 0.0 if cauchy_k is None else float(cauchy_k)
        others = np.unique(obs.frames[obs.frames != obs.anchor])
        self.frames = [int(obs.anchor)] + [int(f) for f in others]
        # Slot of each observation's frame (0 = anchor time).
        self.slot = np.searchsorted(others, obs.frames) + 1
        self.slot[obs.frames == obs.anchor] = 0
        self.cams = np.asarray(obs.cams, np.int64)
        self.xy = np.ascontiguousarray(obs.xy, float)
        self._vel = np.zeros_like(self.xy)  # the GTSAM reference has no calibration states
        self._none = np.full(ext.n_cams, -1, np.int64)
        self._last: tuple | None = None
        self.keys = [lm_key]
        if len(others):
            for f in self.frames:
                self.keys += [R(f), P(f)]

    def evaluate(self, values: gtsam.Values, H: list | None) -> Array:
        lm = values.atVector(self.keys[0])
        if len(self.keys) > 1:
            Rs = np.array([values.atRot3(k).matrix() for k in self.keys[1::2]])
            ps = np.array([values.atVector(k) for k in self.keys[2::2]])
        else:
            Rs, ps = _IDENTITY_POSE
        # LM evaluates the error at a trial point and, if accepted, linearizes there next: reuse.
        # (Comparing raw bytes is the cheapest exact test of "same point".)
        x = lm.tobytes() + Rs.tobytes() + ps.tobytes()
        if self._last is None or self._last[0] != x:
            self._last = (x, _track_kernel(lm, Rs, ps, self.slot, self.cams, self.xy, self.ext.R_BC,
                                           self.ext.p_BC, self.sigma, self.k, True, 0.0, self._vel, self._none, -1, 0,
                                           self.intr, self.models, self._none, self.pix))
        r, Jc, _ = self._last[1]
        if H is not None:
            J = dense_track_jacobian(Jc, self.slot, len(self.frames) if len(self.keys) > 1 else 1)
            H[0] = J[:, :3]
            for i in range(len(self.keys) - 1):
                H[1 + i] = J[:, 3 + 3 * i:6 + 3 * i]
        return r

    def custom_factor(self) -> gtsam.CustomFactor:
        """The track as a GTSAM factor (see :func:`track_factor`)."""

        def err(this: gtsam.CustomFactor, values: gtsam.Values, H: list | None) -> Array:
            return self.evaluate(values, H)

        return gtsam.CustomFactor(_unit(2 * len(self.obs.frames)), gtsam.KeyVector(self.keys), err)


_IDENTITY_POSE = (np.eye(3)[None], np.zeros((1, 3)))
_UNIT_CACHE: dict[int, gtsam.noiseModel.Base] = {}


def _unit(dim: int) -> gtsam.noiseModel.Base:
    if dim not in _UNIT_CACHE:
        _UNIT_CACHE[dim] = gtsam.noiseModel.Unit.Create(dim)
    return _UNIT_CACHE[dim]


def track_factor(
    obs: TrackObservations,
    lm_key: int,
    ext: CameraExtrinsics,
    sigma: float,
    cauchy_k: float | None = 1.0,
) -> gtsam.CustomFactor:
    """One ``CustomFactor`` holding all observations of a feature track (CPI eq. 106–111).

    Keys: ``[L, R(a), P(a), R(k1), P(k1), ...]`` (pose keys only if some observation is at another
    time than the anchor). Residual: ``2N`` whitened (``sigma`` in normalized-coordinate units,
    i.e. pixels / focal length) and Cauchy-robustified per observation (``cauchy_k`` in sigmas;
    ``None`` for the plain quadratic loss).
    """
    return _Track(obs, lm_key, ext, sigma, cauchy_k).custom_factor()


def observation_factors(
    obs: TrackObservations,
    lm_key: int,
    ext: CameraExtrinsics,
    sigma: float,
    cauchy_k: float | None = 1.0,
    pixel_noise: PixelNoise | None = None,
) -> list[gtsam.CustomFactor]:
    """The same measurements as :func:`track_factor`, one ``CustomFactor`` per observation, each with
    ``noiseModel.Robust.Create(mEstimator.Cauchy.Create(k), Isotropic(sigma))`` (reference variant);
    with ``pixel_noise`` (``WindowStore.pixel_noise``) the base model is ``Gaussian.SqrtInformation(P /
    (sigma f))``, ``P`` the projection's Jacobian at the measurement (as :func:`_track_kernel`)."""
    out = []
    Jt = np.zeros((2, 8))
    for n in range(len(obs.frames)):
        if pixel_noise is None:
            base = gtsam.noiseModel.Isotropic.Sigma(2, sigma)
        else:
            c = int(obs.cams[n])
            P = _distort_project(obs.xy[n, 0], obs.xy[n, 1], pixel_noise.intr[c], pixel_noise.models[c], Jt)[2:]
            base = gtsam.noiseModel.Gaussian.SqrtInformation(np.reshape(P, (2, 2)) / (sigma * pixel_noise.focal))
        model = base if cauchy_k is None else gtsam.noiseModel.Robust.Create(
            gtsam.noiseModel.mEstimator.Cauchy.Create(cauchy_k), base)
        single = TrackObservations(obs.anchor, obs.frames[n:n + 1], obs.cams[n:n + 1], obs.xy[n:n + 1])
        track = _Track(single, lm_key, ext, 1.0, None)

        def err(this, values, H, track=track):
            return track.evaluate(values, H)

        out.append(gtsam.CustomFactor(model, gtsam.KeyVector(track.keys), err))
    return out


def imu_factor(
    k0: int,
    k1: int,
    residual: Callable[[tuple, tuple], tuple[Array, list[Array]]],
    cov: Array,
) -> gtsam.CustomFactor:
    """``CustomFactor`` on ``R,P,V,B`` of frames ``k0`` and ``k1`` wrapping an IMU residual.

    ``residual(state_k0, state_k1)`` takes states ``(R_WB, p_W, v_W, b_g, b_a)`` and returns the
    15-vector (order ``[dtheta, db_g, dbeta, db_a, dalpha]``) and its eight Jacobian blocks w.r.t.
    ``[dth_k0, p_k0, v_k0, b_k0(6), dth_k1, p_k1, v_k1, b_k1(6)]``; ``cov`` is its 15x15 covariance.
    """
    keys = [R(k0), P(k0), V(k0), B(k0), R(k1), P(k1), V(k1), B(k1)]

    def state(values: gtsam.Values, k: int) -> tuple:
        b = values.atVector(B(k))
        return (values.atRot3(R(k)).matrix(), values.atVector(P(k)), values.atVector(V(k)), b[:3], b[3:])

    last: list = [None, None]  # (inputs, outputs) of the latest call

    def err(this: gtsam.CustomFactor, values: gtsam.Values, H: list | None) -> Array:
        s0, s1 = state(values, k0), state(values, k1)
        # LM evaluates the error at a trial point and, if accepted, linearizes there next: reuse.
        x = np.concatenate([np.ravel(a) for a in s0 + s1])
        if last[0] is None or not np.array_equal(last[0], x):
            last[0], last[1] = x, residual(s0, s1)
        r, J = last[1]
        if H is not None:
            for i, blk in enumerate(J):
                H[i] = blk
        return r

    return gtsam.CustomFactor(gtsam.noiseModel.Gaussian.Covariance(cov), gtsam.KeyVector(keys), err)
