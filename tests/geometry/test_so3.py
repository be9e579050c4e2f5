"""SO(3)/quaternion/SE(3) tests against scipy, identities and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from vinkit.geometry import (
    Exp,
    Jl,
    Jl_inv,
    Jr,
    Jr_inv,
    Log,
    T_inv,
    compose,
    interpolate_poses,
    jpl_multiply,
    jpl_to_rot,
    make_T,
    orthonormalize,
    quat_multiply,
    quat_to_rot,
    rot_to_jpl,
    rot_to_quat,
    skew,
    slerp,
    transform_points,
    unskew,
)

rng = np.random.default_rng(0)
unit = st.floats(-1.0, 1.0, allow_nan=False)
axis = st.tuples(unit, unit, unit).filter(lambda v: np.linalg.norm(v) > 1e-3)
# Angles concentrated near the singular points 0 and pi.
near_zero = st.floats(0.0, 1e-4)
near_pi = st.floats(np.pi - 1e-4, np.pi)
angle = st.one_of(near_zero, near_pi, st.floats(0.0, np.pi))


def _vec(a, theta):
    a = np.asarray(a, float)
    return theta * a / np.linalg.norm(a)


def test_skew_unskew():
    v, u = rng.normal(size=3), rng.normal(size=3)
    assert np.allclose(skew(v) @ u, np.cross(v, u))
    assert np.allclose(unskew(skew(v)), v)


@settings(max_examples=300, deadline=None)
@given(axis, angle)
def test_exp_matches_scipy_and_log_inverts(a, theta):
    phi = _vec(a, theta)
    R = Exp(phi)
    assert np.allclose(R, Rotation.from_rotvec(phi).as_matrix(), atol=1e-12)
    assert np.allclose(Exp(Log(R)), R, atol=1e-12)
    back = Log(R)
    assert np.linalg.norm(back) <= np.pi + 1e-12
    if theta < np.pi - 1e-6:  # at exactly pi, phi and -phi are the same rotation
        assert np.allclose(back, phi, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(axis, st.one_of(near_zero, st.floats(0.0, 3.0)))
def test_jacobian_inverses(a, theta):
    phi = _vec(a, theta)
    assert np.allclose(Jr(phi) @ Jr_inv(phi), np.eye(3), atol=1e-10)
    assert np.allclose(Jl(phi) @ Jl_inv(phi), np.eye(3), atol=1e-10)
    assert np.allclose(Jl(phi), Jr(-phi), atol=1e-14)


@pytest.mark.parametrize("theta", [0.0, 1e-7, 1e-3, 0.5, 2.0, 3.0])
def test_right_jacobian_finite_difference(theta):
    phi = _vec(rng.normal(size=3), theta) if theta else np.zeros(3)
    eps = 1e-6
    J_num = np.zeros((3, 3))
    for i in range(3):
        d = np.zeros(3)
        d[i] = eps
        # Exp(phi + d) = Exp(phi) Exp(Jr d)  =>  Log(Exp(phi)^T Exp(phi + d)) / eps ~ Jr e_i
        J_num[:, i] = (Log(Exp(phi).T @ Exp(phi + d)) - Log(Exp(phi).T @ Exp(phi - d))) / (2 * eps)
    assert np.allclose(J_num, Jr(phi), atol=1e-8)
    J_num_l = np.zeros((3, 3))
    for i in range(3):
        d = np.zeros(3)
        d[i] = eps
        J_num_l[:, i] = (Log(Exp(phi + d) @ Exp(phi).T) - Log(Exp(phi - d) @ Exp(phi).T)) / (2 * eps)
    assert np.allclose(J_num_l, Jl(phi), atol=1e-8)


def test_log_exactly_pi_and_identity():
    for ax in np.eye(3):
        R = Exp(np.pi * ax)
        assert np.allclose(np.abs(Log(R)), np.pi * ax, atol=1e-12)
    assert np.allclose(Log(np.eye(3)), 0.0)


@settings(max_examples=200, deadline=None)
@given(axis, angle)
def test_hamilton_quaternion_matches_scipy(a, theta):
    R = Exp(_vec(a, theta))
    q = rot_to_quat(R)
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    q_sp = np.array([w, x, y, z])
    assert np.allclose(q, q_sp * np.sign(q_sp @ q), atol=1e-10)
    assert np.allclose(quat_to_rot(q), R, atol=1e-12)


def test_quaternion_products_compose_like_matrices():
    q1, q2 = rot_to_quat(Exp(rng.normal(size=3))), rot_to_quat(Exp(rng.normal(size=3)))
    assert np.allclose(quat_to_rot(quat_multiply(q1, q2)), quat_to_rot(q1) @ quat_to_rot(q2))
    R1, R2 = Exp(rng.normal(size=3)), Exp(rng.normal(size=3))
    j1, j2 = rot_to_jpl(R1), rot_to_jpl(R2)
    assert np.allclose(jpl_to_rot(j1), R1)
    assert np.allclose(jpl_to_rot(jpl_multiply(j1, j2)), R1 @ R2)


def test_jpl_left_error_is_right_perturbation():
    """CONVENTIONS.md: q = dq (x) q_hat on R_IG equals R_GI = R_GI_hat Exp(dtheta)."""
    R_GI_hat = Exp(rng.normal(size=3))
    dtheta = 1e-3 * rng.normal(size=3)
    dq = np.concatenate([dtheta / 2, [1.0]])
    dq /= np.linalg.norm(dq)
    q = jpl_multiply(dq, rot_to_jpl(R_GI_hat.T))  # q_GtoI encodes R_IG
    R_GI = jpl_to_rot(q).T
    assert np.allclose(R_GI, R_GI_hat @ Exp(dtheta), atol=1e-9)


def test_bad_quaternion_is_rejected():
    with pytest.raises(ValueError, match="zero or non-finite norm"):
        quat_to_rot([0, 0, 0, 0])


def test_se3_and_interpolation():
    T1 = make_T(Exp(rng.normal(size=3)), rng.normal(size=3))
    T2 = make_T(Exp(rng.normal(size=3)), rng.normal(size=3))
    assert np.allclose(compose(T1, T_inv(T1)), np.eye(4))
    p = rng.normal(size=(5, 3))
    assert np.allclose(transform_points(compose(T1, T2), p), transform_points(T1, transform_points(T2, p)))
    R0, R1 = T1[:3, :3], T2[:3, :3]
    assert np.allclose(slerp(R0, R1, 0.0), R0) and np.allclose(slerp(R0, R1, 1.0), R1)
    mid = slerp(R0, R1, 0.5)
    assert np.isclose(np.linalg.norm(Log(R0.T @ mid)), np.linalg.norm(Log(mid.T @ R1)))
    Rq, pq = interpolate_poses([0.5], [0.0, 1.0], np.stack([R0, R1]), np.stack([T1[:3, 3], T2[:3, 3]]))
    assert np.allclose(Rq[0], mid) and np.allclose(pq[0], 0.5 * (T1[:3, 3] + T2[:3, 3]))
    with pytest.raises(ValueError, match="outside"):
        interpolate_poses([2.0], [0.0, 1.0], np.stack([R0, R1]), np.zeros((2, 3)))


def test_orthonormalize():
    R = Exp(rng.normal(size=3))
    assert np.allclose(orthonormalize(R + 1e-4 * rng.normal(size=(3, 3))), R, atol=1e-3)
    assert np.isclose(np.linalg.det(orthonormalize(rng.normal(size=(3, 3)))), 1.0)
