"""The window as a GTSAM factor graph: the reference that the native solver is tested against.

``VioConfig(solver="gtsam")`` optimizes the window with ``gtsam.LevenbergMarquardtOptimizer`` on
the graph built here from the :class:`~.window.WindowStore`: our IMU factor and the inverse-depth
tracks as ``gtsam.CustomFactor`` s (:mod:`.factors`; per track, or per observation with GTSAM's
robust Cauchy noise model for ``visual_factor="observation"``), the landmark priors as
``PriorFactorVector`` and the dense marginal prior at its
linearization point (a ``CustomFactor`` with the prior's fixed Jacobian). Keys: ``R(k), P(k), V(k), B(k)`` of frame ``k``, ``L(i)`` of landmark row ``i``.
"""

from __future__ import annotations

import gtsam
import numpy as np

from vinkit.estimation.vio import imu_adapter
from vinkit.estimation.vio.factors import (
    B,
    L,
    P,
    R,
    TrackObservations,
    V,
    _Track,
    observation_factors,
)
from vinkit.estimation.vio.window import DensePrior, TrackPack, WindowStore

__all__ = ["build_graph", "optimize_gtsam", "prior_factor", "values_of"]

_KEY = {"r": R, "p": P, "v": V, "b": B}


def values_of(store: WindowStore, pack: TrackPack) -> gtsam.Values:
    """The store's states (and the landmarks of ``pack``) as ``gtsam.Values``."""
    values = gtsam.Values()
    for i, k in enumerate(store.fid.tolist()):
        values.insert(R(k), gtsam.Rot3(store.R[i]))
        values.insert(P(k), store.p[i].copy())
        if i >= store.first_inertial:
            values.insert(V(k), store.v[i].copy())
            values.insert(B(k), store.b[i].copy())
    for row in pack.rows.tolist():
        values.insert(L(row), store.lm_x[row].copy())
    return values


def prior_factor(prior: DensePrior) -> gtsam.CustomFactor:
    """``c + b^T d + 0.5 d^T H d`` as the residual ``A d - y`` (same minimizer and curvature;
    ``A = Lambda^1/2 U^T`` from the eigenvalues, so a semi-definite ``H`` works too), with the
    Jacobian of ``d`` kept at the identity as in GTSAM's ``LinearContainerFactor``."""
    lam, U = np.linalg.eigh(0.5 * (prior.H + prior.H.T))
    keep = lam > 1e-12 * max(lam.max(), 1e-300)
    A = np.sqrt(lam[keep])[:, None] * U[:, keep].T
    y = -(U[:, keep].T @ prior.b) / np.sqrt(lam[keep])
    offs = prior.offsets() + [prior.H.shape[0]]
    keys = [_KEY[kind](k) for k, kind in prior.blocks]
    blocks = [A[:, offs[q]:offs[q + 1]] for q in range(len(keys))]

    def err(this: gtsam.CustomFactor, values: gtsam.Values, H: list | None) -> np.ndarray:
        def value_of(blk):
            key = _KEY[blk[1]](blk[0])
            return values.atRot3(key).matrix() if blk[1] == "r" else values.atVector(key)

        if H is not None:
            for q, blk in enumerate(blocks):
                H[q] = blk
        return A @ prior.delta(value_of) - y

    return gtsam.CustomFactor(gtsam.noiseModel.Unit.Create(len(y)), gtsam.KeyVector(keys), err)


def build_graph(store: WindowStore, pack: TrackPack, ext, sigma: float, cauchy_k: float | None,
                g_W: np.ndarray, visual_factor: str = "track") -> gtsam.NonlinearFactorGraph:
    """Every factor of the window (module docstring) on the keys of :func:`values_of`."""
    graph = gtsam.NonlinearFactorGraph()
    for i in range(store.first_inertial, store.n_frames - 1):
        k = int(store.fid[i])
        graph.add(imu_adapter.factor(store.imu[k][0], k, k + 1, g_W))
    for t, row in enumerate(pack.rows.tolist()):
        o0, o1 = pack.obs_start[t], pack.obs_start[t + 1]
        fr = store.fid[pack.fr[pack.fr_start[t]:pack.fr_start[t + 1]]]
        obs = TrackObservations(int(fr[0]), fr[pack.slot[o0:o1]], pack.cams[o0:o1], pack.xy[o0:o1])
        if visual_factor == "track":
            graph.add(_Track(obs, L(row), ext, sigma, cauchy_k, store.pixel_noise).custom_factor())
        else:
            for f in observation_factors(obs, L(row), ext, sigma, cauchy_k, store.pixel_noise):
                graph.add(f)
        graph.add(gtsam.PriorFactorVector(L(row), store.lm_mean[row],
                                          gtsam.noiseModel.Diagonal.Precisions(store.lm_iv[row])))
    if store.prior is not None:
        graph.add(prior_factor(store.prior))
    return graph


def optimize_gtsam(store: WindowStore, pack: TrackPack, ext, sigma: float, cfg, g_W: np.ndarray) -> tuple:
    """``gtsam.LevenbergMarquardtOptimizer`` on :func:`build_graph` from the store's states;
    returns the optimum as the store's state tuple ``(R, p, v, b, lms)``."""
    params = gtsam.LevenbergMarquardtParams()
    params.setMaxIterations(cfg.max_iterations)
    params.setRelativeErrorTol(cfg.rel_error_tol)
    params.setAbsoluteErrorTol(1e-9)
    graph = build_graph(store, pack, ext, sigma, cfg.robust_k, g_W, cfg.visual_factor)
    out = gtsam.LevenbergMarquardtOptimizer(graph, values_of(store, pack), params).optimize()
    return states_of(store, pack, out)


def states_of(store: WindowStore, pack: TrackPack, values: gtsam.Values) -> tuple:
    """The store's state tuple with the blocks read from ``values``."""
    Rs, ps, vs, bs, lms, cal, slam = store.copy_states()
    for i, k in enumerate(store.fid.tolist()):
        Rs[i] = values.atRot3(R(k)).matrix()
        ps[i] = values.atVector(P(k))
        if i >= store.first_inertial:
            vs[i] = values.atVector(V(k))
            bs[i] = values.atVector(B(k))
    for row in pack.rows.tolist():
        lms[row] = values.atVector(L(row))
    return Rs, ps, vs, bs, lms, cal, slam
