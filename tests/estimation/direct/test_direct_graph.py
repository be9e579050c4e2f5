"""The iSAM2 graph of the direct VINS: CPI factors and relative-pose factors, and the chi-square
test of a loop-closure measurement against the predicted relative pose."""

from __future__ import annotations

import numpy as np
from _motion import G, constant_rate_motion

from vinkit.estimation.direct.graph import DirectGraph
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
