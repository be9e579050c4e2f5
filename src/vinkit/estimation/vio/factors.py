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
    "inverse_depth_residuals",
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
def _track_kernel(lm, Rs, ps, slot, cams, xy, R_BC, p_BC, sigma, k, jac):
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
    (see :func:`cauchy_transform`). Returns ``r`` (2N,) and ``H`` (2N, 3 + 6F) with columns
    ``[lm, th_0, p_0, th_1, p_1, ...]`` (empty when ``jac`` is false).
    """
    N = slot.shape[0]
    F = Rs.shape[0]
    alpha, beta, rho = lm[0], lm[1], lm[2]
    R0 = R_BC[0]
    m = np.array([alpha, beta, 1.0])
    u = R0 @ m + rho * p_BC[0]
    Ra, pa = Rs[0], ps[0]
    Rau = Ra @ u
    r = np.zeros(2 * N)
    H = np.zeros((2 * N, 3 + 6 * F)) if jac else np.zeros((0, 0))
    for n in range(N):
        s = slot[n]
        Rk, pk = Rs[s], ps[s]
        RCB = R_BC[cams[n]].T
        q = Rk.T @ (Rau + rho * (pa - pk))
        h = RCB @ (q - rho * p_BC[cams[n]])
        hz = h[2] if abs(h[2]) > 1e-9 else 1e-9
        e0 = (h[0] / hz - xy[n, 0]) / sigma
        e1 = (h[1] / hz - xy[n, 1]) / sigma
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
        D = np.array([[g + dg * e0 * e0, dg * e0 * e1], [dg * e0 * e1, g + dg * e1 * e1]]) / sigma
        Hp = np.array([[1.0 / hz, 0.0, -h[0] / (hz * hz)], [0.0, 1.0 / hz, -h[1] / (hz * hz)]])
        W = D @ Hp @ RCB  # (2, 3): robust weight, whitening, projection, camera rotation
        WM = W @ Rk.T
        WMRa = WM @ Ra
        d_rho = Rk.T @ (Ra @ p_BC[0] + pa - pk) - p_BC[cams[n]]
        rows = slice(2 * n, 2 * n + 2)
        H[rows, 0:2] = WMRa @ R0[:, :2]
        H[rows, 2] = W @ d_rho
        if s > 0:
            c = 3 + 6 * s
            H[rows, c:c + 3] = W @ _skew(q)
            H[rows, c + 3:c + 6] = -rho * WM
            H[rows, 3:6] = -WMRa @ _skew(u)
            H[rows, 6:9] = rho * WM
    return r, H


@njit(cache=True)
def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def inverse_depth_residuals(
    lm: Array, R_a: Array, p_a: Array, R_k: Array, p_k: Array, cams: np.ndarray, xy: Array,
    ext: CameraExtrinsics,
) -> Array:
    """Residuals ``e = Pi(h) - z`` (N, 2) in normalized coordinates of N observations at body poses
    ``(R_k[n], p_k[n])`` by cameras ``cams[n]`` of the feature ``lm = [alpha, beta, rho]`` anchored
    in camera 0 at ``(R_a, p_a)`` (CPI eq. 106–111; see :func:`_track_kernel`)."""
    N = len(cams)
    Rs = np.concatenate([R_a[None], np.asarray(R_k, float)])
    ps = np.concatenate([p_a[None], np.asarray(p_k, float)])
    slot = np.arange(1, N + 1)
    r, _ = _track_kernel(np.asarray(lm, float), Rs, ps, slot, np.asarray(cams, np.int64),
                         np.asarray(xy, float), ext.R_BC, ext.p_BC, 1.0, 0.0, False)
    return r.reshape(N, 2)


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
                 cauchy_k: float | None):
        self.obs = obs
        self.ext = ext
        self.sigma = sigma
        self.k = 0.0 if cauchy_k is None else float(cauchy_k)
        others = np.unique(obs.frames[obs.frames != obs.anchor])
        self.frames = [int(obs.anchor)] + [int(f) for f in others]
        # Slot of each observation's frame (0 = anchor time).
        self.slot = np.searchsorted(others, obs.frames) + 1
        self.slot[obs.frames == obs.anchor] = 0
        self.cams = np.asarray(obs.cams, np.int64)
        self.xy = np.ascontiguousarray(obs.xy, float)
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
            Rs, ps = np.eye(3)[None], np.zeros((1, 3))
        x = np.concatenate([lm, Rs.ravel(), ps.ravel()])
        # LM evaluates the error at a trial point and, if accepted, linearizes there next: reuse.
        if self._last is None or not np.array_equal(self._last[0], x):
            self._last = (x, _track_kernel(lm, Rs, ps, self.slot, self.cams, self.xy, self.ext.R_BC,
                                           self.ext.p_BC, self.sigma, self.k, True))
        r, J = self._last[1]
        if H is not None:
            H[0] = J[:, :3]
            for i in range(len(self.keys) - 1):
                H[1 + i] = J[:, 3 + 3 * i:6 + 3 * i]
        return r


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
    track = _Track(obs, lm_key, ext, sigma, cauchy_k)

    def err(this: gtsam.CustomFactor, values: gtsam.Values, H: list | None) -> Array:
        return track.evaluate(values, H)

    return gtsam.CustomFactor(_unit(2 * len(obs.frames)), gtsam.KeyVector(track.keys), err)


def observation_factors(
    obs: TrackObservations,
    lm_key: int,
    ext: CameraExtrinsics,
    sigma: float,
    cauchy_k: float | None = 1.0,
) -> list[gtsam.CustomFactor]:
    """The same measurements as :func:`track_factor`, one ``CustomFactor`` per observation, each with
    ``noiseModel.Robust.Create(mEstimator.Cauchy.Create(k), Isotropic(sigma))`` (reference variant)."""
    base = gtsam.noiseModel.Isotropic.Sigma(2, sigma)
    model = base if cauchy_k is None else gtsam.noiseModel.Robust.Create(
        gtsam.noiseModel.mEstimator.Cauchy.Create(cauchy_k), base)
    out = []
    for n in range(len(obs.frames)):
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
