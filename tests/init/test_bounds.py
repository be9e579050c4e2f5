"""Cramer-Rao bounds of the closed-form problem vs the spread of the maximum-likelihood solver."""

import numpy as np
import pytest

from vinkit.init import ClosedFormSolver, bounds, imu_terms
from vinkit.sensors import ImuNoise
from vinkit.sim import simulate_imu
from vinkit.studies import closed_form_protocols as protocols
from vinkit.studies.closed_form_bounds import protocol_bound


def _world(n_features=5, n_images=11, seed=3):
    traj, f_W, *_, t_images, _ = protocols.trial_world("fnt", n_features, seed, n_images)
    P_C = protocols.bearings_from_trajectory(traj, t_images, f_W, np.eye(4))
    exact, _, _ = simulate_imu(traj, 1000.0, ImuNoise(0.0, 0.0, 0.0, 0.0), random_walk=False, seed=0)
    return exact, t_images, P_C, protocols.trial_truth(traj, t_images, f_W, P_C)


def test_bound_matches_maximum_likelihood_spread_at_low_noise():
    # With 0.02 deg of noise the problem is linear around the truth, so the ML solver (closed
    # form + bearing refinement) must be efficient: its empirical covariance equals the bound.
    imu, t_images, P_C, truth = _world()
    sigma = np.deg2rad(0.02)
    terms = imu_terms(imu.t, imu.gyro, imu.accel, t_images)
    bound = bounds.cramer_rao(terms, np.eye(4), truth["G"], truth["V"], truth["features"], sigma)
    solver = ClosedFormSolver(bearing_sigma=sigma)
    rng = np.random.default_rng(1)
    dV = []
    for _ in range(150):
        mu = protocols.noisy_bearings(P_C, sigma, rng)
        dV.append(solver.solve_terms(terms, mu).V - truth["V"])
    dV = np.array(dV)
    std_bound = np.sqrt(np.diag(bound.cov[2:5, 2:5]))
    assert np.all(np.abs(dV.mean(axis=0)) < 0.4 * std_bound)  # unbiased
    np.testing.assert_allclose(dV.std(axis=0), std_bound, rtol=0.25)


def test_bound_scales_linearly_with_bearing_noise_and_shrinks_with_more_images():
    imu, t_images, _, truth = _world(n_images=21)
    terms = imu_terms(imu.t, imu.gyro, imu.accel, t_images)
    args = (np.eye(4), truth["G"], truth["V"], truth["features"])
    b1 = bounds.cramer_rao(terms, *args, np.deg2rad(1.0))
    b2 = bounds.cramer_rao(terms, *args, np.deg2rad(2.0))
    assert b2.E_scale_pct == pytest.approx(2.0 * b1.E_scale_pct, rel=1e-4)
    assert b2.E_roll_deg == pytest.approx(2.0 * b1.E_roll_deg, rel=1e-4)
    short = protocol_bound("fnt", 5, 3, n_images=11)
    long = protocol_bound("fnt", 5, 3, n_images=31)
    assert long["E_scale_pct"] < short["E_scale_pct"] and long["E_v"] < short["E_v"]


def test_unobservable_problem_has_infinite_bound():
    # One feature in three images: FnT Table 3.1 says infinitely many solutions.
    b = protocol_bound("fnt", 1, 0, n_images=3)
    assert np.isinf(b["E_scale_pct"]) or b["E_scale_pct"] > 1e4
