"""IMU simulation: RK4 dead-reckoning of noise-free samples against the true trajectory, noise statistics."""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.errors import VinkitError
from vinkit.geometry import Log, gravity_vector, orthonormalize, skew
from vinkit.sensors import ImuNoise
from vinkit.sim import (
    RandomMotionTrajectory,
    SplineTrajectory,
    allan_deviation,
    circle,
    figure_eight,
    simulate_imu,
)
from vinkit.sim.presets import EUROC_IMU_NOISE

REAL = ["euroc_V1_01_easy", "udel_gore", "tum_corridor1_512_16_okvis", "udel_arl_short"]


def rk4_dead_reckoning(h, ends, mids, R0, p0, v0, g=9.81):
    """Integrate dR = R [w], dv = R a + g, dp = v with classical RK4 of step ``h``.

    ``ends[k] = (w, a)`` at the start and end of step k (shape (K, 2, 2, 3): [start|end, w|a]),
    ``mids[k] = (w, a)`` at its midpoint; independent of how the samples were made.
    """
    gW = gravity_vector(g)

    def f(R, w, a):
        return R @ skew(w), R @ a + gW

    R, p, v = R0.copy(), p0.copy(), v0.copy()
    for (w0, a0), (w1, a1), (wm, am) in zip(ends[:, 0], ends[:, 1], mids, strict=True):
        k1R, k1v = f(R, w0, a0)
        k2R, k2v = f(R + 0.5 * h * k1R, wm, am)
        k3R, k3v = f(R + 0.5 * h * k2R, wm, am)
        k4R, k4v = f(R + h * k3R, w1, a1)
        k1p, k2p, k3p, k4p = v, v + 0.5 * h * k1v, v + 0.5 * h * k2v, v + h * k3v
        R = orthonormalize(R + h / 6 * (k1R + 2 * k2R + 2 * k3R + k4R))
        p = p + h / 6 * (k1p + 2 * k2p + 2 * k3p + k4p)
        v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return R, p, v


def _check_pose(traj, t_end, R, p, pos_tol=1e-3, rot_tol_deg=0.01):
    s1 = traj.state(t_end)
    assert np.linalg.norm(p - s1.p_W[0]) < pos_tol
    assert np.rad2deg(np.linalg.norm(Log(s1.R_WB[0].T @ R))) < rot_tol_deg


def _check_dead_reckoning(traj, rate_hz=1000.0):
    """RK4 over the simulated IMU samples: step 2 / rate, the middle sample as midpoint."""
    imu, _, _ = simulate_imu(traj, rate_hz, noise=None)
    wa = np.stack([imu.gyro, imu.accel], axis=1)  # (N, 2, 3)
    k = (len(imu.t) - 1) // 2
    ends = np.stack([wa[0:2 * k:2], wa[2:2 * k + 1:2]], axis=1)
    s0 = traj.state(imu.t[0])
    R, p, _ = rk4_dead_reckoning(imu.t[2] - imu.t[0], ends, wa[1:2 * k:2],
                                 s0.R_WB[0], s0.p_W[0], s0.v_W[0])
    _check_pose(traj, imu.t[2 * k], R, p)


@pytest.mark.parametrize("name", REAL)
def test_rk4_on_real_trajectory_spline_reproduces_pose_after_10s(shared_dir, name):
    traj = SplineTrajectory.from_file(shared_dir / "data" / "trajectories" / f"{name}.txt",
                                      duration=10.0, t_offset=30.0)
    assert traj.t_end == pytest.approx(10.0)
    # The path must actually move for the check to mean anything.
    st = traj.state(traj.sample_times(10))
    assert np.ptp(st.p_W, axis=0).max() > 0.3
    _check_dead_reckoning(traj)


def _imu_from_state(st):
    return np.stack([st.omega_B, st.specific_force_B(9.81)], axis=1)


@pytest.mark.parametrize("make", [
    lambda: RandomMotionTrajectory.icra(10.0, seed=3, v0=(0.5, 0.2, 0.0), omega0=(0.3, -0.2, 0.5)),
    lambda: RandomMotionTrajectory.fnt(10.0, seed=4),
    lambda: circle(10.0),
    lambda: figure_eight(10.0),
], ids=["icra", "fnt", "circle", "figure-eight"])
def test_rk4_on_synthetic_trajectories(make):
    # The random protocols hold inputs constant over 10 ms steps, so the IMU values jump at step
    # boundaries: RK4 steps (4 per protocol step) take their end values just inside the step.
    traj = make()
    h = 1.0 / 400.0
    t = np.arange(int(round(traj.t_end / h))) * h
    eps = 1e-7  # [s]; above the 1e-6-step boundary snap of RandomMotionTrajectory
    ends = np.stack([_imu_from_state(traj.state(t + eps)),
                     _imu_from_state(traj.state(t + h - eps))], axis=1)
    mids = _imu_from_state(traj.state(t + h / 2))
    s0 = traj.state(0.0)
    R, p, _ = rk4_dead_reckoning(h, ends, mids, s0.R_WB[0], s0.p_W[0], s0.v_W[0])
    _check_pose(traj, t[-1] + h, R, p)


@pytest.mark.parametrize("rate", [100.0, 200.0, 400.0])
def test_samples_on_step_boundaries_see_their_own_step(rate):
    # FnT protocol: noise-free gyro sample at t_i = i / 100 s equals the angular speed drawn for step i.
    traj = RandomMotionTrajectory.fnt(3.0, seed=8)
    imu, _, _ = simulate_imu(traj, rate, None)
    per_step = int(rate // 100)
    np.testing.assert_array_equal(imu.gyro[:-1:per_step], traj.omega)


def test_noise_statistics_match_densities():
    traj = circle(duration=500.0)  # 1e5 samples at 200 Hz
    noise = ImuNoise(sigma_g=2e-3, sigma_a=3e-2, sigma_bg=4e-4, sigma_ba=5e-3)
    rate = 200.0
    clean, _, _ = simulate_imu(traj, rate, None)
    imu, bg, ba = simulate_imu(traj, rate, noise, bg0=(0.1, 0, 0), ba0=(0, 0.2, 0), seed=7)
    assert len(imu.t) >= 100_000
    dt = 1.0 / rate
    n_g = imu.gyro - clean.gyro - bg
    n_a = imu.accel - clean.accel - ba
    np.testing.assert_allclose(n_g.std(axis=0), noise.sigma_g / np.sqrt(dt), rtol=0.03)
    np.testing.assert_allclose(n_a.std(axis=0), noise.sigma_a / np.sqrt(dt), rtol=0.03)
    np.testing.assert_allclose(np.diff(bg, axis=0).std(axis=0), noise.sigma_bg * np.sqrt(dt), rtol=0.03)
    np.testing.assert_allclose(np.diff(ba, axis=0).std(axis=0), noise.sigma_ba * np.sqrt(dt), rtol=0.03)
    np.testing.assert_array_equal(bg[0], [0.1, 0, 0])
    # Allan deviation: white noise alone has slope -1/2 and value sigma at tau = 1 s; the bias
    # random walk has slope +1/2 and value sigma_b sqrt(tau/3) (IEEE Std 952).
    taus, adev = allan_deviation(n_g, rate, taus=[0.05, 0.5, 5.0])
    slope = np.polyfit(np.log(taus), np.log(adev).mean(axis=1), 1)[0]
    assert slope == pytest.approx(-0.5, abs=0.05)
    np.testing.assert_allclose(adev[1] * np.sqrt(taus[1]), noise.sigma_g, rtol=0.05)
    # Random walk: with 1e5 samples clusters up to 5 s still average >= 100 (fit over 3 axes).
    taus, adev = allan_deviation(bg, rate, taus=[0.1, 0.5, 1.0, 5.0])
    slope = np.polyfit(np.log(taus), np.log(adev).mean(axis=1), 1)[0]
    assert slope == pytest.approx(0.5, abs=0.05)
    np.testing.assert_allclose(adev[1], noise.sigma_bg * np.sqrt(taus[1] / 3), rtol=0.1)


def test_constant_biases_and_gravity_parameter():
    traj = circle(duration=2.0)
    imu, bg, ba = simulate_imu(traj, 100, EUROC_IMU_NOISE, bg0=(1e-3, 0, 0), ba0=(0, 0, 0.1),
                               random_walk=False, gravity=9.80665, seed=0)
    assert np.all(bg == [1e-3, 0, 0]) and np.all(ba == [0, 0, 0.1])
    clean, _, _ = simulate_imu(traj, 100, None, gravity=9.80665)
    # Level circle: the specific force's z component is +g (gravity reaction).
    np.testing.assert_allclose(clean.accel[:, 2], 9.80665, atol=1e-12)


def test_same_seed_same_samples():
    traj = figure_eight(duration=3.0)
    a, _, _ = simulate_imu(traj, 200, EUROC_IMU_NOISE, seed=11)
    b, _, _ = simulate_imu(traj, 200, EUROC_IMU_NOISE, seed=11)
    c, _, _ = simulate_imu(traj, 200, EUROC_IMU_NOISE, seed=12)
    np.testing.assert_array_equal(a.gyro, b.gyro)
    assert not np.array_equal(a.gyro, c.gyro)


@pytest.mark.parametrize("kwargs, name", [
    ({"rate_hz": -200.0}, "rate_hz"),
    ({"rate_hz": 0.0}, "rate_hz"),
    ({"rate_hz": 200.0, "gravity": -1.0}, "gravity"),
    ({"rate_hz": 200.0, "bg0": (1.0, 2.0)}, "bg0"),
    ({"rate_hz": 200.0, "noise": "euroc"}, "noise"),
])
def test_invalid_parameters_name_the_argument(kwargs, name):
    with pytest.raises(VinkitError, match=name):
        simulate_imu(circle(duration=1.0), **kwargs)


def test_simulated_imu_matches_the_real_euroc_imu(euroc_start):
    """Spline through EuRoC V1_01's ground truth -> simulated IMU vs the real ADIS16448 recording.

    Independent of any vinkit convention choice: a sign or frame error in the specific force or
    angular velocity would destroy the agreement. Compared after a 0.2 s moving average because
    the real IMU also sees rotor vibration that the 20 Hz ground truth cannot contain.
    """
    from vinkit.datasets import load_euroc

    ds = load_euroc(euroc_start, load_features=False)
    gt = ds.ground_truth
    traj = SplineTrajectory.fit(gt.t, gt.R, gt.p, knot_dt=0.1, t_origin_ns=ds.t_origin_ns)
    t_imu = ds.imu.t - (traj.t_origin_ns - ds.t_origin_ns) * 1e-9  # IMU times on the spline clock
    sel = (t_imu >= 10.0) & (t_imu <= traj.t_end)  # moving part
    st = traj.state(t_imu[sel])
    bias = {k: np.column_stack([np.interp(ds.imu.t[sel], gt.t, getattr(gt, k)[:, i]) for i in range(3)])
            for k in ("bg", "ba")}

    def smooth(x, n=40):
        return np.column_stack([np.convolve(x[:, i], np.ones(n) / n, "valid") for i in range(3)])

    for sim, real, rms_tol, corr_tol in [
        (st.omega_B + bias["bg"], ds.imu.gyro[sel], 0.01, 0.99),
        (st.specific_force_B(9.81) + bias["ba"], ds.imu.accel[sel], 0.1, 0.9),
    ]:
        s, r = smooth(sim), smooth(real)
        assert np.all(np.sqrt(np.mean((s - r) ** 2, axis=0)) < rms_tol)
        assert all(np.corrcoef(s[:, i], r[:, i])[0, 1] > corr_tol for i in range(3))
