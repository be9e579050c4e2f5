"""Trajectories: analytic derivatives against finite differences, fits through poses, bad input."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vinkit.errors import VinkitError
from vinkit.geometry import Exp
from vinkit.sim import (
    RandomMotionTrajectory,
    SplineTrajectory,
    circle,
    constant_acceleration,
    constant_velocity,
    figure_eight,
)


@functools.lru_cache(maxsize=4)
def _read_tum(path):
    from vinkit.datasets import read_tum

    return read_tum(path)


def _finite_difference_check(traj, t, h=1e-5, tol=1e-5):
    s, sp, sm = traj.state(t), traj.state(t + h), traj.state(t - h)
    np.testing.assert_allclose((sp.p_W - sm.p_W) / (2 * h), s.v_W, atol=tol)
    np.testing.assert_allclose((sp.v_W - sm.v_W) / (2 * h), s.a_W, atol=tol * 10)
    dR = np.einsum("nji,njk->nik", sm.R_WB, sp.R_WB)
    np.testing.assert_allclose(Rotation.from_matrix(dR).as_rotvec() / (2 * h), s.omega_B, atol=tol)
    np.testing.assert_allclose((sp.omega_B - sm.omega_B) / (2 * h), s.omega_dot_B, atol=tol * 10)


def test_spline_derivatives_match_finite_differences(shared_dir):
    traj = SplineTrajectory.from_file(shared_dir / "data/trajectories/udel_gore.txt", duration=20.0)
    # Stay off the knots (every 0.1 s), where the third derivative jumps.
    t = np.arange(0.0123, 19.9, 0.0371)
    t = t[np.abs((t / 0.1) - np.round(t / 0.1)) > 1e-3]
    _finite_difference_check(traj, t)


@pytest.mark.parametrize("traj", [circle(), figure_eight(), constant_acceleration(),
                                  RandomMotionTrajectory.icra(2.0, seed=1, omega0=(0.2, 0.1, -0.3)),
                                  RandomMotionTrajectory.fnt(2.0, seed=2)],
                         ids=["circle", "figure-eight", "const-acc", "icra", "fnt"])
def test_synthetic_derivatives_match_finite_differences(traj):
    t = np.arange(0.0013, traj.t_end - 0.01, 0.0107)
    t = t[np.abs(t * 100 - np.round(t * 100)) > 1e-2]  # off the 100 Hz steps of the protocols
    _finite_difference_check(traj, t)


@pytest.mark.parametrize("name", ["euroc_V1_01_easy", "udel_gore", "tum_corridor1_512_16_okvis",
                                  "udel_arl_short"])
@pytest.mark.parametrize("duration, t_offset", [(None, 0.0), (10.0, 30.0)], ids=["whole", "10s"])
def test_spline_follows_the_recorded_poses(shared_dir, name, duration, t_offset):
    path = shared_dir / "data/trajectories" / f"{name}.txt"
    traj = SplineTrajectory.from_file(path, duration=duration, t_offset=t_offset)
    raw = _read_tum(path)
    t = raw.t - traj.t_origin_ns * 1e-9
    m = (t >= traj.t_start) & (t <= traj.t_end)
    st = traj.state(t[m])
    pos_err = np.linalg.norm(st.p_W - raw.p[m], axis=1)
    rot_err = Rotation.from_matrix(np.einsum("nji,njk->nik", st.R_WB, raw.R[m])).magnitude()
    # Hand-held paths turn faster than 0.1 s knots can follow exactly: mm and sub-degree level.
    assert np.median(pos_err) < 2e-3 and pos_err.max() < 0.01
    assert np.rad2deg(np.median(rot_err)) < 0.2 and np.rad2deg(np.max(rot_err)) < 2.0


def test_fit_follows_a_smooth_curve():
    # Poses sampled from a known smooth curve: the fitted spline stays close to it.
    t = np.linspace(0, 10, 401)
    R = np.stack([Exp([0.3 * np.sin(x), 0.2 * np.cos(0.5 * x), 0.1 * x]) for x in t])
    p = np.column_stack([np.sin(t), np.cos(0.3 * t), 0.1 * t])
    traj = SplineTrajectory.fit(t, R, p, knot_dt=0.05)
    tq = np.linspace(traj.t_start, traj.t_end, 97)
    st = traj.state(tq)
    data_t = tq + 0.05
    np.testing.assert_allclose(st.p_W, np.column_stack([np.sin(data_t), np.cos(0.3 * data_t),
                                                        0.1 * data_t]), atol=1e-4)
    np.testing.assert_allclose(st.v_W[:, 0], np.cos(data_t), atol=2e-3)


def test_analytic_cases():
    st = circle(radius=2.0, period=8.0).state(np.linspace(0, 8, 9))
    np.testing.assert_allclose(np.linalg.norm(st.p_W[:, :2], axis=1), 2.0)
    np.testing.assert_allclose(st.omega_B, np.tile([0, 0, 2 * np.pi / 8], (9, 1)), atol=1e-12)
    # Centripetal acceleration r w^2, pointing at the centre; body x along the velocity.
    np.testing.assert_allclose(np.linalg.norm(st.a_W, axis=1), 2.0 * (2 * np.pi / 8) ** 2)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", st.R_WB.transpose(0, 2, 1), st.v_W)[:, 1:],
                               0.0, atol=1e-12)
    st = constant_velocity(velocity=(1, 2, 0)).state([0.0, 5.0])
    np.testing.assert_allclose(st.p_W[1] - st.p_W[0], [5, 10, 0])
    assert np.all(st.a_W == 0) and np.all(st.omega_B == 0)
    st = constant_acceleration(acceleration=(0, 0, 1), v0=(1, 0, 0)).state(4.0)
    np.testing.assert_allclose(st.p_W[0], [4, 0, 1 + 8])


def test_random_protocol_statistics():
    traj = RandomMotionTrajectory.fnt(100.0, seed=5)
    np.testing.assert_allclose(traj.state(0.0).p_W[0], [0.5, 0.5, 0.5])
    np.testing.assert_allclose(traj.state(0.0).v_W[0], [0.1, 0.1, 0.1])
    assert traj.accel.std() == pytest.approx(1.0, rel=0.03)
    assert np.rad2deg(traj.omega.std()) == pytest.approx(10.0, rel=0.03)
    icra = RandomMotionTrajectory.icra(100.0, seed=5)
    assert np.rad2deg(icra.alpha.std()) == pytest.approx(1.0, rel=0.03)
    a = RandomMotionTrajectory.icra(5.0, seed=9).state([4.2]).p_W
    b = RandomMotionTrajectory.icra(5.0, seed=9).state([4.2]).p_W
    np.testing.assert_array_equal(a, b)


def test_trajectory_file_errors(tmp_path):
    short = tmp_path / "short.txt"
    short.write_text("0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 0 1\n0.2 0 0 0 0 0 0 1\n")
    with pytest.raises(VinkitError, match="short.txt.*at least 4"):
        SplineTrajectory.from_file(short)
    with pytest.raises(VinkitError, match="not found"):
        SplineTrajectory.from_file(tmp_path / "missing.txt")
    ok = tmp_path / "ok.txt"
    ok.write_text("".join(f"{0.1 * k} {k} 0 0 0 0 0 1\n" for k in range(10)))
    with pytest.raises(VinkitError, match="duration"):
        SplineTrajectory.from_file(ok, duration=5.0)
    with pytest.raises(VinkitError, match="knot_dt"):
        SplineTrajectory.from_file(ok, knot_dt=-1)
    traj = SplineTrajectory.from_file(ok)
    with pytest.raises(VinkitError, match="t: times must lie"):
        traj.state(traj.t_end + 1.0)


@pytest.mark.parametrize("call, name", [
    (lambda: circle(radius=-1), "radius"),
    (lambda: circle(duration=0), "duration"),
    (lambda: RandomMotionTrajectory.icra(-1.0), "duration"),
    (lambda: RandomMotionTrajectory.fnt(1.0, sigma_accel=-1), "sigma_accel"),
    (lambda: constant_velocity(velocity=(1, 2)), "velocity"),
])
def test_invalid_parameters_name_the_argument(call, name):
    with pytest.raises(VinkitError, match=name):
        call()
