"""Long-lived (SLAM) landmarks of the sliding window (``VioConfig.slam_landmarks``, issue 19)."""

from __future__ import annotations

import numpy as np
import pytest
from test_vio_window import errors, run
from vio_simdata import circle_sequence

from vinkit.errors import VinkitError
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.estimator import NavState, SlidingWindowVio
from vinkit.estimation.vio.solver import WindowProblem, _retract
from vinkit.estimation.vio.window import DensePrior


def _run_slam(seq, cfg):
    """Run ``seq`` and record, per frame, the SLAM landmarks' ids after the marginalization."""
    vio = SlidingWindowVio(seq.ext, seq.imu_t, seq.gyro, seq.accel, _noise(), 450.0, cfg)
    vio.initialize(seq.frame_t[0], 0, *seq.obs[0], NavState(seq.R[0], seq.p[0], seq.v[0], np.zeros(3), np.zeros(3)))
    out, ids = [], []
    for i in range(1, len(seq.frame_t)):
        out.append(vio.add_frame(seq.frame_t[i], i, *seq.obs[i]))
        ids.append(vio.store.sl_feat.copy())
    return vio, out, ids


def _noise():
    from vinkit.sensors import EUROC_IMU_NOISE

    return EUROC_IMU_NOISE


def test_noise_free_slam_landmarks_outlive_the_window_and_stay_exact():
    """Noise-free data: the estimate with SLAM landmarks is the truth after many marginalizations,
    the landmarks it keeps are the true points, and they live far longer than the 6-frame window
    (re-anchoring is a change of variables, not an approximation)."""
    seq = circle_sequence(duration=3.0, n_landmarks=250, stereo=True)
    cfg = VioConfig(inertial_window=3, pose_window=3, slam_landmarks=15, record_landmarks=True)
    vio, out, ids = _run_slam(seq, cfg)
    ep, er = errors(seq, out)
    assert ep.max() < 1e-6 and er.max() < 1e-6
    assert 0 < len(vio.store.sl_feat) <= 15
    # Frames each SLAM id was a state: longer than the window's 6 frames.
    life = {}
    for frame_ids in ids:
        for f in frame_ids.tolist():
            life[f] = life.get(f, 0) + 1
    assert max(life.values()) > 12
    feats, p_W = vio.landmarks_world()
    slam = np.isin(feats, vio.store.sl_feat)
    assert slam.sum() == len(vio.store.sl_feat)
    np.testing.assert_allclose(p_W[slam], seq.landmarks[feats[slam]], atol=1e-5)
    # Every SLAM landmark is a block of the prior (its past observations live there).
    assert {(int(f), "l") for f in vio.store.sl_feat} <= set(vio.store.prior.blocks)


def _moved(prob, x, dx):
    """States ``x`` of ``prob`` after the step ``dx`` over the frame states and SLAM landmarks."""
    out = _retract(*x[:4], x[4], dx, prob.frame_off, prob.first_inertial, np.zeros_like(x[4]))
    return (*out, x[5], x[6] + dx[prob.slam_off:].reshape(-1, 3))


def test_slam_gauss_newton_blocks_are_the_curvature_of_their_cost():
    """At a zero-residual point (noise-free window at its converged estimate, Jacobians at the
    current landmarks) the SLAM tracks' ``H`` is their cost's Hessian: ``u^T H u`` against the
    central second difference of the cost along random directions of every frame state and SLAM
    landmark (stereo: two observations per frame block)."""
    seq = circle_sequence(duration=3.0, n_landmarks=250, stereo=True)
    vio, _, _ = _run_slam(seq, VioConfig(inertial_window=3, pose_window=3, slam_landmarks=15))
    st = vio.store
    st.sl_fej = st.sl_x.copy()
    prob = WindowProblem(st, vio.ext, vio.sigma, vio.cfg.cauchy_k)
    assert len(prob.slam.pack.rows) > 3
    x = prob.states()
    H, g = np.zeros((prob.n, prob.n)), np.zeros(prob.n)
    c0 = prob.slam.system(x, H, g)
    np.testing.assert_array_equal(H, H.T)

    rng = np.random.default_rng(3)
    for _ in range(4):
        u = rng.normal(size=prob.n)
        u /= np.linalg.norm(u)
        eps = 1e-4
        c_plus, c_minus = (prob.slam.system(_moved(prob, x, e * u), None, None) for e in (eps, -eps))
        curv = (c_plus + c_minus - 2 * c0) / eps**2
        assert u @ H @ u == pytest.approx(curv, rel=1e-3)


def _noisy_slam_window():
    seq = circle_sequence(duration=2.5, n_landmarks=250, stereo=True, pixel_sigma=1.0, seed=5)
    cfg = VioConfig(inertial_window=3, pose_window=3, slam_landmarks=10)
    vio, _, _ = _run_slam(seq, cfg)
    assert len(vio.store.sl_feat) > 3
    return vio


def test_slam_normal_equations_are_the_gradient_of_their_cost():
    """``-g`` of the IMU factors, the dense prior (with its SLAM blocks) and the SLAM tracks
    (Cauchy-robust) against central differences of their cost along random directions of every
    frame state and SLAM landmark, at a perturbed (non-zero residual) point."""
    vio = _noisy_slam_window()
    st = vio.store
    rng = np.random.default_rng(0)
    st.sl_x = st.sl_x + rng.normal(scale=[2e-3, 2e-3, 5e-3], size=st.sl_x.shape)
    st.p = st.p + rng.normal(scale=3e-3, size=st.p.shape)
    st.sl_fej = st.sl_x.copy()  # Jacobians at the current point (FEJ: see the next test)
    prob = WindowProblem(st, vio.ext, vio.sigma, vio.cfg.cauchy_k)
    assert len(prob.slam.pack.rows) == len(st.sl_feat)
    x = prob.states()
    H, g, c = prob.linearize_others(x)

    def cost(y):
        return prob.imu_cost(y) + prob._prior_terms(y)[0] + prob.slam.system(y, None, None)

    assert c == pytest.approx(cost(x), rel=1e-12)
    np.testing.assert_allclose(H, H.T, atol=1e-9 * np.abs(H).max())
    for _ in range(5):
        u = rng.normal(size=prob.n)
        u /= np.linalg.norm(u)
        eps = 1e-6
        num = (cost(_moved(prob, x, eps * u)) - cost(_moved(prob, x, -eps * u))) / (2 * eps)
        assert -g @ u == pytest.approx(num, rel=2e-5, abs=1e-6 * np.abs(g).max())
    # Only the SLAM rows of the landmarks: their block is the sum of their tracks' J^T J.
    u = np.zeros(prob.n)
    u[prob.slam_off:] = rng.normal(size=prob.n - prob.slam_off)
    num = (cost(_moved(prob, x, 1e-6 * u)) - cost(_moved(prob, x, -1e-6 * u))) / 2e-6
    assert -g @ u == pytest.approx(num, rel=2e-5)


def test_slam_jacobians_are_taken_at_the_first_estimate():
    """With the landmarks moved away from their first estimates, the SLAM part of the normal
    equations is the one at the first estimates (FEJ) while the cost is the one at the current
    values: ``H`` equals that of the window with the landmarks put back at their first
    estimates, the cost differs."""
    vio = _noisy_slam_window()
    st = vio.store
    assert np.abs(st.sl_x - st.sl_fej).max() > 0  # the window has moved them since
    rng = np.random.default_rng(2)
    st.sl_x = st.sl_x + rng.normal(scale=[2e-3, 2e-3, 5e-3], size=st.sl_x.shape)
    prob = WindowProblem(st, vio.ext, vio.sigma, vio.cfg.cauchy_k)
    x, x_fej = prob.states(), (*prob.states()[:6], st.sl_fej)
    H, H_fej = prob.linearize_others(x)[0], prob.linearize_others(x_fej)[0]
    np.testing.assert_allclose(H, H_fej, rtol=1e-12, atol=1e-9)
    c, c_fej = prob.slam.system(x, None, None), prob.slam.system(x_fej, None, None)
    assert abs(c - c_fej) > 0.05 * c


def test_prior_elimination_is_the_gaussian_marginal():
    """Marginalizing blocks out of a quadratic prior: the covariance of the rest is the
    sub-block of ``H^-1``, and the minimum over the rest equals the minimum of the whole."""
    rng = np.random.default_rng(1)
    A = rng.normal(size=(12, 12))
    H = A @ A.T + np.eye(12)
    b = rng.normal(size=12)
    blocks = [(0, "r"), (0, "p"), (7, "l"), (9, "l")]
    prior = DensePrior(blocks, [np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3)], H, b, 2.0)
    out = prior.eliminate({(7, "l")})
    assert out.blocks == [(0, "r"), (0, "p"), (9, "l")]
    keep = np.r_[0:6, 9:12]
    np.testing.assert_allclose(np.linalg.inv(out.H), np.linalg.inv(H)[np.ix_(keep, keep)], rtol=1e-9)
    def minimum(p):
        return p.c - 0.5 * p.b @ np.linalg.solve(p.H, p.b)
    assert minimum(out) == pytest.approx(minimum(prior), rel=1e-12)
    more = out.with_diagonal([(3, "l")], [np.array([1.0, 2.0, 3.0])], np.array([[1.0, 2.5, 3.0]]),
                             np.array([[4.0, 4.0, 100.0]]))
    assert more.blocks[-1] == (3, "l") and more.H.shape == (12, 12)
    # The added prior 0.5 * 4 * (2 - 2.5)^2 at its linearization point, gradient 4 * (-0.5).
    assert more.c == pytest.approx(out.c + 0.5)
    np.testing.assert_allclose(more.b[-3:], [0.0, -2.0, 0.0])


@pytest.mark.parametrize(("kwargs", "match"), [({"slam_landmarks": -1}, "slam_landmarks"),
                                               ({"slam_landmarks": 1.5}, "slam_landmarks"),
                                               ({"slam_landmarks": 10, "solver": "gtsam"}, "native solver")])
def test_bad_slam_settings_are_named(kwargs, match):
    with pytest.raises(VinkitError, match=match):
        VioConfig(**kwargs)


def test_noisy_run_with_slam_landmarks_is_more_accurate():
    """1 px noise, 5 s of circle from a known start: the window that keeps long-lived landmarks
    is clearly more accurate (the same data, the same window) than the one that forgets them
    (seeds 2-4, mono and stereo: 0.62-0.79 of its RMSE)."""
    seq = circle_sequence(duration=5.0, n_landmarks=300, stereo=False, pixel_sigma=1.0, seed=2)
    s0 = NavState(seq.R[0], seq.p[0], seq.v[0], np.zeros(3), np.zeros(3))
    res = {}
    for n in (0, 30):
        _, out = run(seq, VioConfig(inertial_window=4, pose_window=4, slam_landmarks=n), s0)
        res[n] = np.sqrt(np.mean(errors(seq, out)[0] ** 2))
    assert res[30] < 0.85 * res[0]


def test_damped_retry_gives_the_system_of_a_fresh_linearization():
    """A Levenberg–Marquardt retry at the same states reuses the linearization (only the 3x3
    landmark eliminations are redone with the new damping): its reduced system, cost, model
    decrease and step equal those of a problem linearized anew, and the undamped system asked for
    again afterwards is unchanged (the kept linearization is not modified by a retry)."""
    vio = _noisy_slam_window()
    st = vio.store
    rng = np.random.default_rng(4)
    st.p = st.p + rng.normal(scale=3e-3, size=st.p.shape)
    st.lm_x = st.lm_x + rng.normal(scale=2e-3, size=st.lm_x.shape)
    prob = WindowProblem(st, vio.ext, vio.sigma, vio.cfg.cauchy_k)
    assert len(prob.slam.pack.rows) > 3 and st.prior is not None
    x = prob.states()
    S0, s0, c0, gHg0 = prob.system(x)
    S1, s1, c1, gHg1 = prob.system(x, 0.1)
    fresh = WindowProblem(st, vio.ext, vio.sigma, vio.cfg.cauchy_k)
    F1, f1, d1, fHg1 = fresh.system(x, 0.1)
    assert np.abs(S1 - S0).max() > 1e-3 * np.abs(S0).max() and abs(gHg1 - gHg0) > 1e-3 * gHg0  # damped
    np.testing.assert_allclose(S1, F1, rtol=1e-12, atol=1e-12 * np.abs(F1).max())
    np.testing.assert_allclose(s1, f1, rtol=1e-12, atol=1e-12 * np.abs(f1).max())
    assert c1 == pytest.approx(d1, rel=1e-14) and gHg1 == pytest.approx(fHg1, rel=1e-12)
    dx = np.linalg.solve(S1, s1)
    for a, b in zip(prob.retract(x, dx)[:5], fresh.retract(x, dx)[:5], strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-13)
    S0b, s0b, c0b, gHg0b = prob.system(x)
    np.testing.assert_array_equal(S0b, S0)
    np.testing.assert_array_equal(s0b, s0)
    assert (c0b, gHg0b) == (c0, gHg0)


def test_one_marginalization_equals_the_inertial_then_the_pose_one():
    """Eliminating the oldest inertial frame's ``v, b`` (with its IMU factor) and the oldest pose
    (with its landmarks and SLAM observations) in one Schur complement gives the prior of doing
    it in two steps, the second linearized where the first prior was (what the estimator did
    before it took both at once)."""
    import copy

    from vinkit.estimation.vio.marginalization import marginal_prior

    vio = _noisy_slam_window()
    st = vio.store
    k_i, k0 = int(st.fid[st.first_inertial]), int(st.fid[0])
    assert k_i != k0 and st.prior is not None
    rows = st.landmark_rows(np.unique(st.o_feat[st.o_frame == k0]))
    rows = rows[rows >= 0]
    assert len(rows) > 5 and np.isin(st.sl_feat, st.o_feat[st.o_frame == k0]).any()
    args = (vio.ext, vio.sigma, vio.cfg.cauchy_k)
    joint = marginal_prior(st, *args, [(k_i, "v"), (k_i, "b"), (k0, "r"), (k0, "p")], [k_i], rows, slam_frame=k0)
    two = copy.deepcopy(st)
    two.prior = marginal_prior(two, *args, [(k_i, "v"), (k_i, "b")], [k_i], np.zeros(0, np.int64))
    two.n_inertial -= 1
    del two.imu[k_i]
    second = marginal_prior(two, *args, [(k0, "r"), (k0, "p")], [], rows, slam_frame=k0)
    assert joint.blocks == second.blocks
    assert (k_i, "r") in joint.blocks and (k_i, "v") not in joint.blocks
    np.testing.assert_allclose(joint.H, second.H, rtol=1e-9, atol=1e-9 * np.abs(joint.H).max())
    np.testing.assert_allclose(joint.b, second.b, rtol=1e-9, atol=1e-9 * np.abs(joint.b).max())
    assert joint.c == pytest.approx(second.c, rel=1e-9)
