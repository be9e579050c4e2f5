"""The native window solver and marginalization against GTSAM on the same window (``.reference``)."""

from __future__ import annotations

import gtsam
import numpy as np
from test_vio_window import run
from vio_simdata import circle_sequence

from vinkit.estimation.vio import reference
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.factors import B, L, P, R, V
from vinkit.estimation.vio.marginalization import marginal_prior, marginalize
from vinkit.estimation.vio.solver import WindowProblem, optimize_window
from vinkit.estimation.vio.window import NavState
from vinkit.geometry import Exp


def _window():
    """Noisy stereo window after several marginalizations (so a marginal prior, IMU factors,
    landmark priors and Cauchy-robust tracks are all in the cost)."""
    seq = circle_sequence(duration=2.0, n_landmarks=250, stereo=True, pixel_sigma=1.0, seed=3)
    cfg = VioConfig(inertial_window=3, pose_window=3, slam_landmarks=0)  # the reference graph has none
    s0 = NavState(seq.R[0], seq.p[0], seq.v[0], np.zeros(3), np.zeros(3))
    vio, _ = run(seq, cfg, s0)
    return vio


def _perturb(store, seed: int) -> None:
    """Every state moved off the optimum (rotations by ~0.1 deg, positions by ~4 mm)."""
    rng = np.random.default_rng(seed)
    store.R = np.array([R_ @ Exp(rng.normal(scale=2e-3, size=3)) for R_ in store.R])
    store.p = store.p + rng.normal(scale=4e-3, size=store.p.shape)
    store.v = store.v + rng.normal(scale=4e-3, size=store.v.shape)
    store.b = store.b + rng.normal(scale=2e-5, size=store.b.shape)
    store.lm_x = store.lm_x + rng.normal(scale=2e-3, size=store.lm_x.shape)


def test_native_solver_matches_gtsam_levenberg_marquardt():
    vio = _window()
    st = vio.store
    _perturb(st, seed=4)
    prob = WindowProblem(st, vio.ext, vio.sigma, vio.cfg.cauchy_k)
    graph = reference.build_graph(st, prob.pack, vio.ext, vio.sigma, vio.cfg.cauchy_k, vio.g)
    start = reference.values_of(st, prob.pack)
    params = gtsam.LevenbergMarquardtParams()
    params.setMaxIterations(50)
    params.setRelativeErrorTol(1e-12)
    params.setAbsoluteErrorTol(1e-14)
    ref = gtsam.LevenbergMarquardtOptimizer(graph, start, params).optimize()
    ours_x, _ = optimize_window(prob, 50, 1e-12)
    st.set_states(ours_x)
    ours = reference.values_of(st, prob.pack)
    e0, e_ref, e_ours = graph.error(start), graph.error(ref), graph.error(ours)
    assert e0 > 1.5 * e_ref  # the perturbation is real
    assert abs(e_ours - e_ref) < 1e-6 * e_ref
    # The native cost is GTSAM's graph error up to the prior's constant.
    x_ref = reference.states_of(st, prob.pack, ref)
    assert abs((prob.cost(x_ref) - prob.cost(ours_x)) - (e_ref - e_ours)) < 1e-6 * e_ref
    for k in ref.keys():  # noqa: SIM118 - a gtsam.Values, not a dict
        if chr(gtsam.Symbol(k).chr()) == "r":
            assert np.linalg.norm(ref.atRot3(k).localCoordinates(ours.atRot3(k))) < 1e-6
        else:
            np.testing.assert_allclose(ours.atVector(k), ref.atVector(k), atol=1e-6)


def _information(factors, values, keys, dims):
    """Sum of the factors' information ``(H, A^T b)`` at ``values``, blocks in ``keys`` order."""
    off = np.cumsum([0] + dims)
    where = {k: (off[i], off[i + 1]) for i, k in enumerate(keys)}
    H = np.zeros((off[-1], off[-1]))
    g = np.zeros(off[-1])
    for f in factors:
        lin = f.linearize(values)
        aug = lin.augmentedInformation()
        idx = np.concatenate([np.arange(*where[k]) for k in lin.keys()])  # noqa: SIM118 - a KeyVector
        H[np.ix_(idx, idx)] += aug[:-1, :-1]
        g[idx] += aug[:-1, -1]
    return H, g


def test_dense_marginalization_matches_gtsam_elimination():
    """Velocity/bias of the oldest inertial frame, then the oldest pose with its landmarks: the
    dense Schur complement equals GTSAM's partial elimination of the same graph."""
    vio = _window()
    st = vio.store
    pack = st.tracks()
    graph = reference.build_graph(st, pack, vio.ext, vio.sigma, vio.cfg.cauchy_k, vio.g)
    values = reference.values_of(st, pack)
    k = int(st.fid[st.first_inertial])
    ours = marginal_prior(st, vio.ext, vio.sigma, vio.cfg.cauchy_k, [(k, "v"), (k, "b")], [k], np.zeros(0, int))
    touching = [graph.at(i) for i in range(graph.size()) if {V(k), B(k)} & set(graph.at(i).keys())]
    theirs = marginalize(touching, values, [V(k), B(k)])
    key = {"r": R, "p": P, "v": V, "b": B}
    keys = [key[kind](f) for f, kind in ours.blocks]
    dims = [6 if kind == "b" else 3 for _, kind in ours.blocks]
    H, g = _information(theirs, values, keys, dims)
    scale = np.abs(H).max()
    np.testing.assert_allclose(ours.H, H, atol=1e-7 * scale)
    np.testing.assert_allclose(-ours.b, g, atol=1e-7 * max(np.abs(g).max(), 1.0))


def test_dense_pose_and_landmark_marginalization_matches_gtsam_elimination():
    """The oldest pose with every landmark it has seen (their tracks and priors) and the prior."""
    vio = _window()
    st = vio.store
    pack = st.tracks()
    graph = reference.build_graph(st, pack, vio.ext, vio.sigma, vio.cfg.cauchy_k, vio.g)
    values = reference.values_of(st, pack)
    k = int(st.fid[0])
    rows = st.landmark_rows(np.unique(st.o_feat[st.o_frame == k]))
    rows = rows[rows >= 0]
    assert len(rows) > 10
    ours = marginal_prior(st, vio.ext, vio.sigma, vio.cfg.cauchy_k, [(k, "r"), (k, "p")], [], rows)
    marg = [R(k), P(k)] + [L(int(r)) for r in rows]
    touching = [graph.at(i) for i in range(graph.size()) if set(marg) & set(graph.at(i).keys())]
    theirs = marginalize(touching, values, marg)
    key = {"r": R, "p": P, "v": V, "b": B}
    keys = [key[kind](f) for f, kind in ours.blocks]
    H, g = _information(theirs, values, keys, [6 if kind == "b" else 3 for _, kind in ours.blocks])
    np.testing.assert_allclose(ours.H, H, atol=1e-7 * np.abs(H).max())
    np.testing.assert_allclose(-ours.b, g, atol=1e-7 * max(np.abs(g).max(), 1.0))
