"""Bearing-space refinement: analytic Jacobians vs finite differences; gyro bias through vinkit.imu."""

from __future__ import annotations

import numpy as np
import pytest
from _init_motion import T_BS_TEST, exact_problem, varying

from vinkit.init import ClosedFormSolver, ImuTerms
from vinkit.init.refine import bearing_jacobian, bearing_residual


def _random_bias_terms(terms: ImuTerms, rng) -> ImuTerms:
    n = terms.n_images
    J = rng.standard_normal((3, n, 3, 3)) * 0.3
    return ImuTerms(terms.t, terms.R, terms.alpha, J[0], J[1], J[2])


def test_jacobian_matches_central_differences():
    rng = np.random.default_rng(4)
    terms, bearings, truth = exact_problem(varying, 6, 3, T_BS=T_BS_TEST, seed=4)
    terms = _random_bias_terms(terms, rng)
    G = truth["G"] + 0.3 * rng.standard_normal(3)
    G *= 9.81 / np.linalg.norm(G)
    V = truth["V"] + 0.1 * rng.standard_normal(3)
    F = truth["features"] + 0.2 * rng.standard_normal((3, 3))
    r0, J, B_G = bearing_jacobian(terms, bearings, T_BS_TEST, G, V, F, True, True)

    def resid(p):
        Gp = G + B_G @ p[:2]
        Gp *= 9.81 / np.linalg.norm(Gp)
        t_k = terms.corrected(p[14:17]).accel_corrected(p[17:20])
        return bearing_residual(t_k, bearings, T_BS_TEST, Gp, V + p[2:5], F + p[5:14].reshape(3, 3))[0]

    h = 1e-6
    Jn = np.column_stack([(resid(h * e) - resid(-h * e)) / (2 * h) for e in np.eye(20)])
    assert np.allclose(resid(np.zeros(20)), r0)
    assert np.abs(J - Jn).max() < 1e-7 * max(1.0, np.abs(Jn).max())


def test_refinement_reduces_range_shrinkage_under_noise():
    # Weak excitation + 1 deg noise: the metric closed form shrinks the ranges; ML must not.
    terms, bearings, truth = exact_problem(varying, 15, 5, duration=1.5, seed=8)
    rng = np.random.default_rng(0)
    noisy = bearings + np.deg2rad(1.0) * rng.standard_normal(bearings.shape)
    plain = ClosedFormSolver(refine=False).solve_terms(terms, noisy)
    refined = ClosedFormSolver().solve_terms(terms, noisy)
    lam = truth["lambdas"]
    err = [abs(np.sum(r.lambdas * lam) / np.sum(lam * lam) - 1.0) for r in (plain, refined)]
    assert err[1] < err[0]
    assert refined.solutions[0].cost <= plain.solutions[0].cost


@pytest.fixture(scope="module")
def sim_window():
    from vinkit.sim import circle, simulate_imu

    traj = circle(duration=3.0, radius=1.5, period=4.0, z_amplitude=0.3)
    bg = np.array([0.01, -0.02, 0.015])
    imu, _, _ = simulate_imu(traj, 400.0, None, bg0=bg)
    t_images = np.linspace(0.2, 2.2, 11)
    rng = np.random.default_rng(3)
    st0 = traj.state(t_images[:1])
    f_W = st0.p_W[0] + rng.uniform(-3, 3, (8, 3))
    st = traj.state(t_images)
    P = np.einsum("jba,jib->jia", st.R_WB, f_W[None] - st.p_W[:, None])
    R0 = st.R_WB[0]
    truth = {"V": R0.T @ st.v_W[0], "G": R0.T @ np.array([0, 0, -9.81]), "bg": bg}
    return imu, t_images, P, truth


def test_gyro_bias_refinement_recovers_bias_through_preintegration(sim_window):
    imu, t_images, P, truth = sim_window
    plain = ClosedFormSolver().solve(imu.t, imu.gyro, imu.accel, t_images, P)
    est = ClosedFormSolver(estimate_gyro_bias=True).solve(imu.t, imu.gyro, imu.accel, t_images, P)
    # Noise-free but CPI Model 1 at 400 Hz: the floor is the discretisation (~3e-3 m/s with the
    # true bias given); a 0.027 rad/s bias must come down by more than an order of magnitude.
    assert np.abs(est.bias_gyro - truth["bg"]).max() < 1e-3
    e_plain = np.linalg.norm(plain.V - truth["V"])
    e_est = np.linalg.norm(est.V - truth["V"])
    assert e_est < 0.2 * e_plain and e_est < 1e-2
    assert np.linalg.norm(est.G - truth["G"]) < 5e-3


@pytest.mark.parametrize("model", ["cpi1", "cpi2", "discrete"])
def test_preintegration_models_agree_on_unbiased_window(sim_window, model):
    imu, t_images, P, truth = sim_window
    res = ClosedFormSolver(model=model, estimate_gyro_bias=True).solve(imu.t, imu.gyro, imu.accel, t_images, P)
    assert np.linalg.norm(res.V - truth["V"]) < 1e-2
    assert np.linalg.norm(res.G - truth["G"]) < 1e-2


def test_imu_terms_bias_jacobian_sign_matches_reintegration(sim_window):
    from vinkit.init import imu_terms

    imu, t_images, _, _ = sim_window
    base = imu_terms(imu.t, imu.gyro, imu.accel, t_images)
    d = np.array([2e-3, -1e-3, 1.5e-3])
    moved = imu_terms(imu.t, imu.gyro, imu.accel, t_images, bg=d)
    approx = base.corrected(d)
    for j in range(1, len(t_images)):
        # First-order model: its error is second order, far below the change itself (a sign
        # error in J_q would leave an error twice the change).
        change_R = np.linalg.norm(base.R[j].T @ moved.R[j] - np.eye(3))
        change_a = np.linalg.norm(base.alpha[j] - moved.alpha[j])
        assert np.linalg.norm(approx.R[j].T @ moved.R[j] - np.eye(3)) < 1e-2 * change_R
        assert np.linalg.norm(approx.alpha[j] - moved.alpha[j]) < 1e-2 * change_a


def test_bad_raw_inputs_raise_vinkit_errors(sim_window):
    from vinkit.errors import VinkitError

    imu, t_images, P, _ = sim_window
    solver = ClosedFormSolver(estimate_gyro_bias=True)
    gyro = imu.gyro.copy()
    gyro[100] = np.nan
    with pytest.raises(VinkitError, match="NaN"):
        solver.solve(imu.t, gyro, imu.accel, t_images, P)
    with pytest.raises(VinkitError, match="outside"):
        solver.solve(imu.t, imu.gyro, imu.accel, t_images + 10.0, P)
    with pytest.raises(VinkitError, match="increase"):
        solver.solve(imu.t, imu.gyro, imu.accel, np.full_like(t_images, 1.0), P)
    with pytest.raises(VinkitError, match="one feature"):
        solver.solve(imu.t, imu.gyro, imu.accel, t_images, P[:, :0])


def test_vision_rotations_give_the_gyro_bias():
    from vinkit.geometry import Exp
    from vinkit.init.gyro_init import gyro_bias_from_rotations, vision_rotations

    terms, bearings, _ = exact_problem(varying, 8, 20, duration=1.5, T_BS=T_BS_TEST, seed=6)
    R_vis = vision_rotations(bearings, T_BS_TEST)
    assert len(R_vis) >= 5
    for j, R in R_vis.items():
        assert np.linalg.norm(R - terms.R[j]) < 1e-6  # OpenCV's five-point on exact bearings
    # IMU rotations integrated with a wrong bias: R_0j(b) = R_true Exp(-J_R d).
    rng = np.random.default_rng(2)
    J = np.stack([t * np.eye(3) + 0.05 * rng.standard_normal((3, 3)) for t in terms.t])
    d = np.array([0.02, -0.05, 0.08])
    R_biased = np.stack([R @ Exp(-Jj @ d) for R, Jj in zip(terms.R, J, strict=True)])
    biased = ImuTerms(terms.t, R_biased, terms.alpha, J, np.zeros_like(J), np.zeros_like(J))
    assert np.allclose(gyro_bias_from_rotations(biased, R_vis), d, atol=1e-6)
