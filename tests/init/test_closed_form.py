"""Closed-form VI-SfM on exact data from analytic motions (FnT Table 3.1 rows, ICRA eq. 12-14)."""

from __future__ import annotations

import numpy as np
import pytest
from _init_motion import T_BS_TEST, constant_acceleration, constant_velocity, exact_problem, varying
from scipy.integrate import quad_vec

from vinkit.errors import VinkitError
from vinkit.init import (
    ClosedFormSolver,
    ImuTerms,
    InfiniteSolutionsError,
    roll_pitch_from_gravity,
    roll_pitch_from_rotation,
)

TOL = 1e-9


def _err(sol, truth):
    return max(
        np.abs(sol.V - truth["V"]).max(),
        np.abs(sol.G - truth["G"]).max(),
        np.abs(sol.features - truth["features"]).max(),
        np.abs(sol.lambdas - truth["lambdas"]).max(),
    )


@pytest.mark.parametrize("n_i,n_f", [(4, 2), (4, 5), (5, 1), (7, 5), (12, 3)])
@pytest.mark.parametrize("T_BS", [None, T_BS_TEST], ids=["identity", "extrinsics"])
def test_unique_rows_recovered_exactly(n_i, n_f, T_BS):
    terms, bearings, truth = exact_problem(varying, n_i, n_f, T_BS=T_BS, seed=n_i * 10 + n_f)
    res = ClosedFormSolver(T_BS=T_BS).solve_terms(terms, bearings)
    assert res.solvability == "unique"
    assert len(res.solutions) == 1
    assert _err(res, truth) < TOL
    roll, pitch = roll_pitch_from_rotation(truth["R0"])
    assert abs(res.roll - roll) < TOL and abs(res.pitch - pitch) < TOL
    assert abs(np.linalg.norm(res.G) - 9.81) < 1e-12
    assert res.residual_rms < 1e-10


@pytest.mark.parametrize(
    "motion,n_i,n_f",
    [(varying, 3, 2), (varying, 3, 4), (varying, 4, 1), (constant_acceleration, 3, 2),
     (constant_acceleration, 6, 3), (constant_acceleration, 9, 1)],
)
def test_two_solution_rows_report_both(motion, n_i, n_f):
    terms, bearings, truth = exact_problem(motion, n_i, n_f, seed=n_i + n_f)
    res = ClosedFormSolver(refine=False).solve_terms(terms, bearings)
    assert res.solvability == "two", res.explanation
    assert len(res.solutions) == 2
    errors = sorted(_err(s, truth) for s in res.solutions)
    assert errors[0] < TOL  # the true solution is one of the two
    assert errors[1] > 1e-3  # and the other one is a genuinely different solution
    for s in res.solutions:
        assert abs(np.linalg.norm(s.G) - 9.81) < 1e-9
    if motion is constant_acceleration and n_i >= 5:
        assert "constant" in res.explanation


@pytest.mark.parametrize(
    "motion,n_i,n_f,reason",
    [(constant_velocity, 6, 3, "constant velocity"), (varying, 2, 4, "n_i <= 2"),
     (varying, 3, 1, "three images"), (constant_velocity, 4, 1, "constant velocity")],
)
def test_infinite_rows_refused_with_reason(motion, n_i, n_f, reason):
    terms, bearings, _ = exact_problem(motion, n_i, n_f, seed=3)
    solver = ClosedFormSolver()
    assert solver.classify(terms, bearings).kind == "infinite"
    with pytest.raises(InfiniteSolutionsError, match=reason) as info:
        solver.solve_terms(terms, bearings)
    assert info.value.solvability.kind == "infinite"


def test_static_rig_has_no_scale():
    terms, bearings, _ = exact_problem(lambda t: (np.zeros(3), np.zeros(3), np.eye(3)), 6, 3)
    with pytest.raises(InfiniteSolutionsError, match="dim N"):
        ClosedFormSolver().solve_terms(terms, bearings)


def _icra_quadratic(terms, bearings, g=9.81):
    """ICRA 2011 eq. 12-14 written independently: one feature, four observations, identity extrinsics.

    Unknowns [F0, V0, chi]; observation j gives (e_x - y1 e_z)^T R_0j^T (F0 - V t - chi t^2/2 - alpha_j) = 0
    and the same with y2 (eq. 12). Eight equations: w = c chi_gamma + d (eq. 13), then eq. 14.
    """
    rows, rhs = [], []
    for j in range(4):
        y = bearings[j, 0, :2] / bearings[j, 0, 2]
        t = terms.t[j]
        for k in range(2):
            a = np.eye(3)[k] - y[k] * np.eye(3)[2]
            ar = terms.R[j] @ a  # a^T R^T = (R a)^T
            rows.append(np.concatenate([ar, -t * ar, -0.5 * t * t * ar]))
            rhs.append(ar @ terms.alpha[j])
    A, b = np.array(rows), np.array(rhs)
    cols = [0, 1, 2, 3, 4, 5, 6, 7]  # w = [F0, V0, chi_alpha, chi_beta]; chi_gamma is column 8
    Aw = A[:, cols]
    c = np.linalg.solve(Aw, -A[:, 8])
    d = np.linalg.solve(Aw, b)
    qa = c[6] ** 2 + c[7] ** 2 + 1.0
    qb = 2.0 * (c[6] * d[6] + c[7] * d[7])
    qc = d[6] ** 2 + d[7] ** 2 - g * g
    out = []
    for chi_g in np.roots([qa, qb, qc]).real:
        w = c * chi_g + d
        out.append((w[3:6], np.array([w[6], w[7], chi_g]), w[:3]))
    return out


def test_single_feature_four_images_matches_icra_quadratic():
    terms, bearings, truth = exact_problem(varying, 4, 1, seed=11)
    res = ClosedFormSolver(refine=False).solve_terms(terms, bearings)
    icra = _icra_quadratic(terms, bearings)
    assert len(res.solutions) == 2
    for V, G, F in icra:
        best = min(res.solutions, key=lambda s: np.linalg.norm(s.G - G))
        assert np.allclose(best.G, G, atol=1e-8)
        assert np.allclose(best.V, V, atol=1e-8)
        assert np.allclose(best.features[0], F, atol=1e-8)


def test_unconstrained_pseudo_inverse_equals_eq12_on_exact_data():
    terms, bearings, truth = exact_problem(varying, 6, 2, seed=5)
    res = ClosedFormSolver(constrain_gravity=False).solve_terms(terms, bearings)
    assert _err(res, truth) < TOL


def _H_alpha(motion, t):
    """d alpha / d b_a = -int_0^t (t - s) R_0s ds by adaptive quadrature."""
    R0 = motion(0.0)[2]
    return -quad_vec(lambda s: (t - s) * (R0.T @ motion(s)[2]), 0.0, t, epsabs=1e-14, epsrel=1e-13)[0]


def test_accelerometer_bias_unknowns_recover_bias():
    terms, bearings, truth = exact_problem(varying, 7, 3, duration=1.5, T_BS=T_BS_TEST, seed=2)
    H = np.stack([_H_alpha(varying, tj) for tj in terms.t])
    ba = np.array([0.05, -0.08, 0.12])
    # alpha integrated without the bias picks up -H ba (a_m = specific force + b_a).
    biased = ImuTerms(terms.t, terms.R, terms.alpha - H @ ba, H_alpha=H)
    res = ClosedFormSolver(T_BS=T_BS_TEST, estimate_accel_bias=True).solve_terms(biased, bearings)
    assert res.solvability == "unique"
    assert np.allclose(res.bias_accel, ba, atol=1e-8)
    assert _err(res, truth) < 1e-8
    # Without the bias unknowns the same data give a wrong answer: the test can fail.
    wrong = ClosedFormSolver(T_BS=T_BS_TEST).solve_terms(biased, bearings)
    assert _err(wrong, truth) > 1e-3


def test_accelerometer_bias_needs_more_images():
    terms, bearings, _ = exact_problem(varying, 4, 1, seed=2)
    terms = ImuTerms(terms.t, terms.R, terms.alpha, H_alpha=np.zeros((4, 3, 3)))
    with pytest.raises(InfiniteSolutionsError, match="accelerometer bias"):
        ClosedFormSolver(estimate_accel_bias=True).solve_terms(terms, bearings)


def test_roll_pitch_inverts_icra_eq20():
    rng = np.random.default_rng(0)
    for _ in range(20):
        roll, pitch = rng.uniform(-3.0, 3.0), rng.uniform(-1.5, 1.5)
        g = 9.81
        G = g * np.array([np.sin(pitch), -np.sin(roll) * np.cos(pitch), -np.cos(roll) * np.cos(pitch)])
        assert np.allclose(roll_pitch_from_gravity(G), (roll, pitch), atol=1e-12)


def test_covariance_lives_on_gravity_sphere_tangent():
    terms, bearings, truth = exact_problem(varying, 7, 4, seed=9)
    rng = np.random.default_rng(1)
    noisy = bearings + 1e-3 * rng.standard_normal(bearings.shape)
    res = ClosedFormSolver().solve_terms(terms, noisy)
    C = res.covariance
    assert np.allclose(C, C.T)
    assert np.all(np.linalg.eigvalsh(C) > -1e-12)
    assert np.linalg.norm(C[:3, :3] @ res.G) < 1e-9 * np.linalg.norm(C[:3, :3])
    # The predicted velocity spread matches the actual error in order of magnitude.
    sd = np.sqrt(np.diag(C)[3:6])
    err = np.abs(res.V - truth["V"])
    assert np.all(err < 10 * sd.max()) and sd.max() < 1.0


@pytest.mark.parametrize(
    "change,match",
    [
        (lambda b: b.__setitem__((2, 0, 1), np.nan), "NaN"),
        (lambda b: b.__setitem__((1, 1), 0.0), "zero-length"),
    ],
)
def test_bad_bearings_raise_clear_errors(change, match):
    terms, bearings, _ = exact_problem(varying, 5, 2)
    change(bearings)
    with pytest.raises(VinkitError, match=match):
        ClosedFormSolver().solve_terms(terms, bearings)


def test_bad_shapes_and_windows_raise_clear_errors():
    terms, bearings, _ = exact_problem(varying, 5, 2)
    with pytest.raises(VinkitError, match="shape"):
        ClosedFormSolver().solve_terms(terms, bearings[:, :, 0])
    with pytest.raises(VinkitError, match="images"):
        ClosedFormSolver().solve_terms(terms, bearings[:4])
    with pytest.raises(VinkitError, match="increase"):
        ImuTerms(np.zeros(3), np.tile(np.eye(3), (3, 1, 1)), np.zeros((3, 3)))
    with pytest.raises(VinkitError, match="T_BS"):
        ClosedFormSolver(T_BS=np.eye(3))
    with pytest.raises(VinkitError, match="gravity"):
        ClosedFormSolver(gravity=-1.0)
    one = ImuTerms(np.zeros(1), np.eye(3)[None], np.zeros((1, 3)))
    with pytest.raises(InfiniteSolutionsError, match="n_i <= 2"):
        ClosedFormSolver().solve_terms(one, bearings[:1])


def test_reject_outliers_drops_wrong_tracks():
    terms, bearings, truth = exact_problem(varying, 10, 12, duration=1.5, seed=12)
    rng = np.random.default_rng(5)
    noisy = bearings + np.deg2rad(0.05) * rng.standard_normal(bearings.shape)
    bad = [3, 8]
    for i in bad:  # the track jumps to unrelated points in the second half of the window
        noisy[5:, i] = rng.standard_normal((5, 3))
    res = ClosedFormSolver(reject_outliers=True, bearing_sigma=np.deg2rad(0.05)).solve_terms(terms, noisy)
    assert res.inliers is not None and not res.inliers[bad].any() and res.inliers.sum() >= 9
    assert np.all(np.isnan(res.features[bad]))
    assert np.linalg.norm(res.V - truth["V"]) < 0.02
    plain = ClosedFormSolver().solve_terms(terms, noisy)
    assert np.linalg.norm(plain.V - truth["V"]) > np.linalg.norm(res.V - truth["V"])


def test_accel_bias_prior_only_in_refinement():
    terms, bearings, truth = exact_problem(varying, 12, 6, duration=1.5, T_BS=T_BS_TEST, seed=2)
    H = np.stack([_H_alpha(varying, tj) for tj in terms.t])
    ba = np.array([0.05, -0.08, 0.12])
    biased = ImuTerms(terms.t, terms.R, terms.alpha - H @ ba, H_alpha=H)
    kw = {"T_BS": T_BS_TEST, "estimate_accel_bias": True, "bearing_sigma": 1e-3}
    # A vague prior leaves the exact data in charge; a tight one pulls b_a towards its mean (0):
    # 1.5 s of this motion determines b_a only weakly, so the MAP estimate is a compromise.
    vague = ClosedFormSolver(accel_bias_sigma=100.0, **kw).solve_terms(biased, bearings)
    assert np.abs(vague.bias_accel - ba).max() < 1e-4
    assert np.linalg.norm(vague.V - truth["V"]) < 1e-4
    tight = ClosedFormSolver(accel_bias_sigma=0.2, **kw).solve_terms(biased, bearings)
    assert 0.1 < np.linalg.norm(tight.bias_accel) / np.linalg.norm(ba) < 0.95
    with pytest.raises(VinkitError, match="accel_bias_sigma"):
        ClosedFormSolver(accel_bias_sigma=0.2)
