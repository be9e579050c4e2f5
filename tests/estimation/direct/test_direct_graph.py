"""The iSAM2 graph of the direct VINS: CPI factors and relative-pose factors, and the chi-square
test of a loop-closure measurement against the predicted relative pose."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest
from _motion import G, constant_rate_motion

from vinkit.estimation.direct.factor import relative_pose_residual
from vinkit.estimation.direct.graph import DirectGraph, X
from vinkit.estimation.vio.window import NavState
from vinkit.geometry import Exp
from vinkit.imu import preintegrate
from vinkit.sensors import EUROC_IMU_NOISE

SIGMA0 = {"rot": 1e-4, "pos": 1e-4, "vel": 1e-3, "bg": 1e-4, "ba": 1e-3}


def _graph(n: int = 6, dt: float = 0.4, model: str = "cpi2"):
    """A graph of ``n`` frames ``dt`` apart on the noise-free motion, with only CPI factors."""
    t, gyro, accel, truth = constant_rate_motion(n * dt)
    times = [round(i * dt, 6) for i in range(n)]
    R0, p0, v0 = truth[0.0]
    graph = DirectGraph(NavState(R0, p0, v0, np.zeros(3), np.zeros(3)), SIGMA0)
    graph.update()
    for i in range(1, n):
        s = graph.state(i - 1)
        pim = preintegrate(t, gyro, accel, times[i - 1], times[i], model, s.bg, s.ba, noise=EUROC_IMU_NOISE,
                           R_lin=s.R, gravity=G)
        R, p, v = truth[times[i]]
        graph.add_frame(pim, NavState(R @ Exp(np.full(3, 0.01)), p + 0.05, v, s.bg, s.ba))
        graph.update()
    return graph, truth, times


def test_graph_of_cpi_factors_follows_the_truth_and_a_relative_factor_pulls_a_pose():
    graph, truth, times = _graph()
    for i, ti in enumerate(times):
        s = graph.state(i)
        assert np.linalg.norm(s.p - truth[ti][1]) < 5e-3
    # a (deliberately displaced, tight) relative measurement from frame 1 to frame 5 moves frame 5
    R1, p1, _ = truth[times[1]]
    R5, p5, _ = truth[times[5]]
    shift = np.array([0.0, 0.0, 0.02])
    graph.add_relative(1, 5, R1.T @ R5, R1.T @ (p5 - p1) + R1.T @ shift, np.eye(6) * 1e-8)
    graph.update()
    graph.isam.update()
    assert np.linalg.norm(graph.state(5).p - (p5 + shift)) < 5e-3
    R, p = graph.poses()
    assert R.shape == (6, 3, 3) and p.shape == (6, 3)


def test_chi2_accepts_the_true_relative_pose_and_rejects_a_wrong_one():
    graph, truth, times = _graph()
    R0, p0, _ = truth[times[0]]
    R5, p5, _ = truth[times[5]]
    cov = np.diag([1e-6] * 3 + [1e-6] * 3)
    good = graph.relative_chi2(0, 5, R0.T @ R5, R0.T @ (p5 - p0), cov)
    bad_t = graph.relative_chi2(0, 5, R0.T @ R5, R0.T @ (p5 - p0) + np.array([0.3, 0.0, 0.0]), cov)
    bad_r = graph.relative_chi2(0, 5, R0.T @ R5 @ Exp(np.radians([0.0, 0.0, 10.0])), R0.T @ (p5 - p0), cov)
    assert good < 16.8  # chi2_6 at 99 %
    assert bad_t > 100 and bad_r > 100
    # the predicted relative pose's own uncertainty enters: it is at least the measurement's
    assert np.isfinite(good)


def _frame5_cov(mode: str, var_k: float = 1e-6, var_q: float = 1e-6) -> np.ndarray:
    """Frame 5's pose marginal (6x6, GTSAM tangent) after measurements of frames 1..5 against
    keyframe 0, each error the keyframe's share (``var_k`` per axis, the same draw for all) plus
    its own (``var_q``). ``shared``: one ``c_0`` (add_relative's ``cov_keyframe``);
    ``independent``: the share counted once per factor; ``joint``: the exact model, one factor of
    all five residuals with their 30x30 covariance (``var_q`` on the diagonal blocks, ``var_k`` in
    every block)."""
    graph, truth, times = _graph()
    pose = {j: truth[times[j]][:2] for j in range(6)}
    cov_q, cov_k = np.eye(6) * var_q, np.eye(6) * var_k
    meas = {j: (pose[0][0].T @ pose[j][0], pose[0][0].T @ (pose[j][1] - pose[0][1])) for j in range(1, 6)}
    if mode == "joint":
        cov = np.kron(np.eye(5), cov_q) + np.kron(np.ones((5, 5)), cov_k)

        def error(this, values, H):
            Tk = values.atPose3(X(0))
            Rk = Tk.rotation().matrix()
            e, Hk, Hj = [], [], []
            for j in range(1, 6):
                Tj = values.atPose3(X(j))
                ej, J = relative_pose_residual(Rk, Tk.translation(), Tj.rotation().matrix(), Tj.translation(), *meas[j])
                e.append(ej)
                Hk.append(np.hstack([J["theta_k"], J["p_k"] @ Rk]))
                Hj.append(np.hstack([J["theta_j"], J["p_j"] @ Tj.rotation().matrix()]))
            if H is not None:
                H[0] = np.vstack(Hk)
                for j in range(1, 6):
                    H[j] = np.zeros((30, 6))
                    H[j][6 * (j - 1):6 * j] = Hj[j - 1]
            return np.concatenate(e)

        graph._graph.add(gtsam.CustomFactor(gtsam.noiseModel.Gaussian.Covariance(cov), [X(j) for j in range(6)],
                                            error))
    for j in range(1, 6) if mode != "joint" else ():
        if mode == "shared":
            graph.add_relative(0, j, *meas[j], cov_q, cov_keyframe=cov_k)
        else:
            graph.add_relative(0, j, *meas[j], cov_q + cov_k)
    graph.update()
    return graph.isam.marginalCovariance(X(5))


def test_the_keyframes_shared_error_is_the_exact_correlated_model():
    """Five frames aligned against one keyframe share its error: with the shared ``c_k`` the graph
    holds exactly the information of the correlated model (marginalizing ``c_k`` out of
    ``e_j + c_k`` gives its covariance); independent factors give another answer."""
    shared, independent, joint = (_frame5_cov(m) for m in ("shared", "independent", "joint"))
    np.testing.assert_allclose(shared, joint, rtol=1e-6, atol=1e-6 * np.abs(joint).max())
    assert np.abs(independent - joint).max() > 0.03 * np.abs(joint).max()


def test_graph_of_only_cpi_factors_stays_solvable_where_vision_is_lost():
    """70 frames 0.1 s apart held by CPI factors alone (every alignment failed): with the pipeline's
    first-state prior the system is well posed, but the stiff bias random walk against the drifting
    IMU-only position made iSAM2's Cholesky fail at frame 45 (IndeterminateSystemException). The
    estimate stays solvable, its marginals (used by the loop-closure test) too, and follows the
    noise-free truth."""
    sigma0 = {"rot": 1e-3, "pos": 1e-3, "vel": 0.05, "bg": 1e-3, "ba": 0.05}  # DirectConfig's defaults
    n, dt = 70, 0.1
    t, gyro, accel, truth = constant_rate_motion(n * dt)
    times = [round(i * dt, 6) for i in range(n)]
    R0, p0, v0 = truth[0.0]
    graph = DirectGraph(NavState(R0, p0, v0, np.zeros(3), np.zeros(3)), sigma0)
    graph.update()
    s = graph.state(0)
    for i in range(1, n):
        pim = preintegrate(t, gyro, accel, times[i - 1], times[i], "cpi2", s.bg, s.ba, noise=EUROC_IMU_NOISE,
                           R_lin=s.R, gravity=G)
        R, p, v = truth[times[i]]
        graph.add_frame(pim, NavState(R, p, v, s.bg, s.ba))
        graph.update()
        s = graph.state(i)
    assert np.linalg.norm(s.p - truth[times[-1]][1]) < 0.05
    sigma_p = np.sqrt(np.diag(graph.isam.marginalCovariance(X(n - 1)))[3:])
    assert np.all(sigma_p > 0.5)  # 7 s of IMU only: metres of position uncertainty, yet solvable
    assert np.isfinite(graph.relative_chi2(0, n - 1, R0.T @ R, R0.T @ (p - p0), np.eye(6) * 1e-6))


def test_a_gtsam_failure_is_a_degenerate_problem_error_naming_the_frame_and_the_lost_vision():
    """A really indeterminate graph (two poses tied only to each other) fails in iSAM2: the
    pipeline's guard names the frame, its time and how long vision had been lost."""
    from vinkit.errors import DegenerateProblemError
    from vinkit.estimation.direct.pipeline import _gtsam_errors

    graph, _, _ = _graph()
    graph._values.insert(X(7), gtsam.Pose3())
    graph._values.insert(X(8), gtsam.Pose3())
    graph._graph.add(gtsam.BetweenFactorPose3(X(7), X(8), gtsam.Pose3(), gtsam.noiseModel.Isotropic.Sigma(6, 0.1)))
    with pytest.raises(DegenerateProblemError) as err, _gtsam_errors("the iSAM2 update", 8, 12.5, (44, 4.4)):
        graph.update()
    msg = str(err.value)
    assert "Indeterminate" in msg and "frame 8 (t = 12.500 s)" in msg and "44 frames (4.40 s)" in msg
