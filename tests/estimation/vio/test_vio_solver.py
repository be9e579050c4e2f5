"""The Schur-complement window solver reaches GTSAM Levenberg–Marquardt's optimum on the same graph."""

from __future__ import annotations

import gtsam
import numpy as np
from test_vio_window import run
from vio_simdata import circle_sequence

from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.estimator import NavState


def _perturbed(values: gtsam.Values, seed: int) -> gtsam.Values:
    """Every variable moved off the optimum (rotations by ~0.1 deg, positions by ~4 mm)."""
    rng = np.random.default_rng(seed)
    delta = gtsam.VectorValues()
    keys = values.keys()
    for k in keys:
        c = chr(gtsam.Symbol(k).chr())
        dim = 6 if c == "b" else 3
        scale = {"r": 2e-3, "p": 4e-3, "v": 4e-3, "b": 2e-5, "l": 2e-3}[c]
        delta.insert(k, rng.normal(scale=scale, size=dim))
    return values.retract(delta)


def test_schur_solver_matches_gtsam_levenberg_marquardt():
    """Noisy stereo window after several marginalizations (so a marginal prior, IMU factors,
    landmark priors and Cauchy-robust tracks are all in the cost): from the same perturbed start,
    both optimizers must land on the same minimum."""
    seq = circle_sequence(duration=2.0, n_landmarks=250, stereo=True, pixel_sigma=1.0, seed=3)
    cfg = VioConfig(inertial_window=3, pose_window=3, solver="gtsam")
    s0 = NavState(seq.R[0], seq.p[0], seq.v[0], np.zeros(3), np.zeros(3))
    vio, _ = run(seq, cfg, s0)
    start = _perturbed(vio.values, seed=4)
    graph = vio._graph()

    params = gtsam.LevenbergMarquardtParams()
    params.setMaxIterations(50)
    params.setRelativeErrorTol(1e-12)
    params.setAbsoluteErrorTol(1e-14)
    ref = gtsam.LevenbergMarquardtOptimizer(graph, start, params).optimize()

    vio.cfg.solver, vio.cfg.max_iterations, vio.cfg.rel_error_tol = "schur", 50, 1e-12
    vio.values = start
    vio._optimize()
    ours = vio.values
    assert graph.error(start) > 1.5 * graph.error(ref)  # the perturbation is real
    assert abs(graph.error(ours) - graph.error(ref)) < 1e-6 * graph.error(ref)
    keys = ref.keys()
    for k in keys:
        if chr(gtsam.Symbol(k).chr()) == "r":
            assert np.linalg.norm(ref.atRot3(k).localCoordinates(ours.atRot3(k))) < 1e-6
        else:
            np.testing.assert_allclose(ours.atVector(k), ref.atVector(k), atol=1e-6)
