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

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, L, P, R, V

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


def _hproj(h: Array) -> Array:
    """CPI eq. 166: Jacobian of ``Pi(h) = h[:2]/h[2]`` for each row of ``h`` (N, 3) -> (N, 2, 3)."""
    inv = 1.0 / h[:, 2]
    H = np.zeros((len(h), 2, 3))
    H[:, 0, 0] = inv
    H[:, 1, 1] = inv
    H[:, 0, 2] = -h[:, 0] * inv * inv
    H[:, 1, 2] = -h[:, 1] * inv * inv
    return H


def _skew_rows(v: Array) -> Array:
    """``[v_i]_x`` for each row of ``v`` (N, 3) -> (N, 3, 3)."""
    S = np.zeros((len(v), 3, 3))
    S[:, 0, 1], S[:, 0, 2] = -v[:, 2], v[:, 1]
    S[:, 1, 0], S[:, 1, 2] = v[:, 2], -v[:, 0]
    S[:, 2, 0], S[:, 2, 1] = -v[:, 1], v[:, 0]
    return S


def inverse_depth_residuals(
    lm: Array,
    R_a: Array,
    p_a: Array,
    R_k: Array,
    p_k: Array,
    cams: np.ndarray,
    xy: Array,
    ext: CameraExtrinsics,
    jacobians: bool = True,
) -> tuple[Array, dict[str, Array] | None]:
    """Residuals ``e = Pi(h) - z`` of N observations of one inverse-depth feature (CPI eq. 106–111).

    ``h = rho * p_Ckj`` (eq. 111) for the feature ``lm = [alpha, beta, rho]`` anchored in camera 0
    at the body pose ``(R_a, p_a)`` (``R_WB``, ``p_WB``), observed at body poses
    ``(R_k[n], p_k[n])`` by camera ``cams[n]``::

        u = R_BC0 [alpha, beta, 1] + rho p_BC0            (anchor body frame, times rho)
        h = R_CjB (R_k^T (R_a u + rho (p_a - p_k)) - rho p_BCj)   (= eq. 172 regrouped)

    Args:
        lm: (3,) ``[alpha, beta, rho]`` (rho [1/m]).
        R_a, p_a: anchor body pose. R_k, p_k: (N, 3, 3), (N, 3) observing body poses.
        cams: (N,) camera indices into ``ext``. xy: (N, 2) measurements.
        jacobians: also return the Jacobians.

    Returns:
        ``e`` (N, 2) and, if requested, a dict of (N, 2, 3) blocks ``lm``, ``th_a``, ``p_a``,
        ``th_k``, ``p_k`` w.r.t. ``[alpha, beta, rho]``, the right perturbations ``R Exp(dth)`` of
        ``R_a``/``R_k`` and the positions (App. C eq. 173–179, in our frames). For an observation at
        the anchor time (``R_k = R_a``, ``p_k = p_a``) the pose blocks cancel exactly (cases (i)/(ii)).
    """
    alpha, beta, rho = lm
    m = np.array([alpha, beta, 1.0])
    R_BC0, p_BC0 = ext.R_BC[0], ext.p_BC[0]
    u = R_BC0 @ m + rho * p_BC0
    w = R_a @ u + rho * (p_a - p_k)  # (N, 3)
    q = np.einsum("nji,nj->ni", R_k, w)  # R_k^T w
    R_CB = np.transpose(ext.R_BC[cams], (0, 2, 1))  # (N, 3, 3)
    p_BC = ext.p_BC[cams]
    h = np.einsum("nij,nj->ni", R_CB, q - rho * p_BC)
    hz = np.where(np.abs(h[:, 2]) < 1e-9, 1e-9, h[:, 2])
    e = h[:, :2] / hz[:, None] - xy
    if not jacobians:
        return e, None
    h = np.column_stack([h[:, :2], hz])
    Hp = _hproj(h)
    M = np.einsum("nij,nkj->nik", R_CB, R_k)  # R_CB R_k^T
    HM = Hp @ M
    HMRa = HM @ R_a
    d_rho = np.einsum("nji,nj->ni", R_k, R_a @ p_BC0 + p_a - p_k) - p_BC
    J_lm = np.empty((len(e), 2, 3))
    J_lm[:, :, :2] = HMRa @ R_BC0[:, :2]
    J_lm[:, :, 2] = np.einsum("nij,nj->ni", Hp @ R_CB, d_rho)
    J = {
        "lm": J_lm,
        "th_a": -HMRa @ _skew_rows(np.broadcast_to(u, (len(e), 3)).copy()),
        "p_a": rho * HM,
        "th_k": Hp @ R_CB @ _skew_rows(q),
        "p_k": -rho * HM,
    }
    return e, J


def cauchy_transform(r: Array, k: float | None) -> tuple[Array, Array]:
    """Robust-residual transform of whitened 2-D residuals ``r`` (N, 2) for the Cauchy loss.

    Returns ``r' = f(n) r / n`` with ``f(n) = k sqrt(log(1 + n^2/k^2))``, ``n = |r|``, so that
    ``0.5 |r'|^2 = (k^2/2) log(1 + n^2/k^2)`` (GTSAM's ``mEstimator.Cauchy`` loss), and the (N, 2, 2)
    Jacobians ``dr'/dr = g I + (g'/n) r r^T`` with ``g = f/n``. ``k=None`` is the identity.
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
    """Mutable holder of one track's observations and the frame layout of its CustomFactor keys."""

    def __init__(self, obs: TrackObservations, lm_key: int, ext: CameraExtrinsics, sigma: float,
                 cauchy_k: float | None):
        self.obs = obs
        self.ext = ext
        self.sigma = sigma
        self.cauchy_k = cauchy_k
        others = np.unique(obs.frames[obs.frames != obs.anchor])
        self.other_frames = others
        self.has_anchor_pose = len(others) > 0
        keys = [lm_key]
        if self.has_anchor_pose:
            keys += [R(obs.anchor), P(obs.anchor)]
            for f in others:
                keys += [R(int(f)), P(int(f))]
        self.keys = keys
        # Column of each observation's frame among ``others`` (-1 at the anchor time).
        self.col = np.full(len(obs.frames), -1)
        for i, f in enumerate(others):
            self.col[obs.frames == f] = i

    def evaluate(self, values: gtsam.Values, H: list | None) -> Array:
        obs = self.obs
        lm = values.atVector(self.keys[0])
        N = len(obs.frames)
        if self.has_anchor_pose:
            R_a = values.atRot3(self.keys[1]).matrix()
            p_a = values.atVector(self.keys[2])
            Rs = np.stack([R_a] + [values.atRot3(R(int(f))).matrix() for f in self.other_frames])
            ps = np.stack([p_a] + [values.atVector(P(int(f))) for f in self.other_frames])
            R_k, p_k = Rs[self.col + 1], ps[self.col + 1]
        else:
            R_a, p_a = np.eye(3), np.zeros(3)
            R_k, p_k = np.broadcast_to(R_a, (N, 3, 3)), np.zeros((N, 3))
        e, J = inverse_depth_residuals(lm, R_a, p_a, R_k, p_k, obs.cams, obs.xy, self.ext, H is not None)
        r, D = cauchy_transform(e / self.sigma, self.cauchy_k)
        if H is not None:
            W = D / self.sigma  # (N, 2, 2): robust transform times whitening
            H[0] = np.ascontiguousarray((W @ J["lm"]).reshape(2 * N, 3))
            if self.has_anchor_pose:
                at_anchor = (self.col < 0)[:, None, None]
                H[1] = (W @ np.where(at_anchor, 0.0, J["th_a"])).reshape(2 * N, 3)
                H[2] = (W @ np.where(at_anchor, 0.0, J["p_a"])).reshape(2 * N, 3)
                th_k, p_k_blk = W @ J["th_k"], W @ J["p_k"]
                for i in range(len(self.other_frames)):
                    sel = (self.col == i)[:, None, None]
                    H[3 + 2 * i] = np.where(sel, th_k, 0.0).reshape(2 * N, 3)
                    H[4 + 2 * i] = np.where(sel, p_k_blk, 0.0).reshape(2 * N, 3)
        return r.reshape(-1)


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

    def err(this: gtsam.CustomFactor, values: gtsam.Values, H: list | None) -> Array:
        r, J = residual(state(values, k0), state(values, k1))
        if H is not None:
            for i, blk in enumerate(J):
                H[i] = blk
        return r

    return gtsam.CustomFactor(gtsam.noiseModel.Gaussian.Covariance(cov), gtsam.KeyVector(keys), err)
