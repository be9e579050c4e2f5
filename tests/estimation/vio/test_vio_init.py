"""Static initialization: gravity direction and gyro bias from an automatically found rest interval."""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.datasets.types import ImuData
from vinkit.errors import DegenerateProblemError
from vinkit.estimation.vio.initialization import gravity_aligned_rotation, static_initialization
from vinkit.eval import nearest_index
from vinkit.geometry import Exp, Log


def rest_then_motion(R_WB: np.ndarray, bg: np.ndarray, rest_s: float = 3.0, seed: int = 0,
                     ba: np.ndarray | None = None) -> ImuData:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, rest_s + 2.0, 0.005)
    f = R_WB.T @ np.array([0.0, 0.0, 9.81]) + (0.0 if ba is None else ba)
    gyro = bg + rng.normal(0, 0.003, (len(t), 3))
    accel = f + rng.normal(0, 0.03, (len(t), 3))
    moving = t > rest_s
    gyro[moving] += np.column_stack([np.sin(5 * t[moving]), np.cos(3 * t[moving]), 0 * t[moving]])
    accel[moving] += 2.0 * np.column_stack([np.sin(7 * t[moving]), np.cos(4 * t[moving]), np.sin(t[moving])])
    return ImuData(t, gyro, accel)


def test_gravity_aligned_rotation_has_zero_yaw_and_maps_gravity():
    R_true = Exp([0.3, -0.2, 1.1])
    R = gravity_aligned_rotation(R_true.T @ np.array([0.0, 0.0, 9.81]))
    np.testing.assert_allclose(R @ (R_true.T @ [0, 0, 1.0]), [0, 0, 1.0], atol=1e-12)
    assert abs(np.arctan2(R[1, 0], R[0, 0])) < 1e-12
    # Same tilt as the truth: they differ by a rotation about world z only.
    d = Log(R @ R_true.T)
    assert np.linalg.norm(d[:2]) < 1e-12


def test_static_initialization_recovers_tilt_and_gyro_bias():
    R_true = Exp([0.1, 0.25, -0.4])
    bg = np.array([0.01, -0.02, 0.03])
    init = static_initialization(rest_then_motion(R_true, bg), t_start=0.0)
    assert init.interval[0] < 0.1 and 2.5 < init.interval[1] < 3.6
    tilt = Log(init.state.R @ R_true.T)[:2]
    assert np.degrees(np.linalg.norm(tilt)) < 0.05
    np.testing.assert_allclose(init.state.bg, bg, atol=6e-4)  # 5 sigma of the mean
    assert np.all(init.state.v == 0)


def test_static_initialization_refuses_a_moving_start():
    imu = rest_then_motion(np.eye(3), np.zeros(3))
    with pytest.raises(DegenerateProblemError, match="not at rest"):
        static_initialization(imu, t_start=4.0)


def test_known_accel_bias_removes_the_tilt_error_at_rest():
    """At rest b_a and tilt are one thing: an uncorrected bias tilts gravity by |b_a,h| / g; with
    the bias given (a calibration), the tilt is the truth's again."""
    R_true = Exp([0.1, 0.25, -0.4])
    ba = np.array([0.1, -0.08, 0.05])
    imu = rest_then_motion(R_true, np.zeros(3), ba=ba)
    up_B = R_true.T @ np.array([0.0, 0.0, 1.0])
    expected = np.degrees(np.linalg.norm(np.cross(up_B, ba)) / 9.81)  # horizontal part of b_a
    raw = static_initialization(imu, t_start=0.0)
    assert np.degrees(np.linalg.norm(Log(raw.state.R @ R_true.T)[:2])) == pytest.approx(expected, abs=0.05)
    cal = static_initialization(imu, t_start=0.0, accel_bias=ba)
    assert np.degrees(np.linalg.norm(Log(cal.state.R @ R_true.T)[:2])) < 0.05
    np.testing.assert_array_equal(cal.state.ba, ba)


@pytest.fixture(scope="module")
def v1_features(shared_dir):
    from vinkit.sim import SimConfig, simulate_dataset

    # 60 s of the V1_01 path at 20 Hz, 200 features, 1 px: its first closed-form window has a
    # wrong solution (|V| ~5 m/s against a true 0.5 m/s) with a residual only twice the noise.
    cfg = SimConfig(trajectory=str(shared_dir / "data" / "trajectories" / "euroc_V1_01_easy.txt"), t_offset=20.0,
                    duration=60.0, n_features=200, seed=0)
    return simulate_dataset(cfg)


@pytest.mark.slow
def test_chi_square_of_closed_form_solutions_matches_the_bearing_noise(v1_features):
    """Fits that pass have stat/dof ~ 1 at the true noise and a sane speed; the wrong solution of
    the first window (|V| ~10x the truth, residual only 2x the noise) fails."""
    from vinkit.init import ClosedFormSolver
    from vinkit.init.windows import track_window

    d = v1_features
    sigma = 1.0 / d.calibs[0].intrinsics[0]  # 1 px
    solver = ClosedFormSolver(T_BS=d.calibs[0].T_BS, model="cpi1", estimate_gyro_bias=True)
    gt = d.ground_truth
    ratios, tests = [], {}
    for t0 in (0.0, 4.0, 5.0, 6.0, 9.0, 10.0):
        win = track_window(d.tracks, d.trajectory.t_origin_ns, t0, 1.0, 8, 40)
        res = solver.solve(d.imu.t, d.imu.gyro, d.imu.accel, win.t_images, win.xy)
        v_true = np.linalg.norm(gt.v[nearest_index(gt.t, win.t_images[:1])[0]])
        tests[t0] = test = res.chi_square(sigma)
        assert test.dof == 2 * 8 * 40 - (5 + 3 * 40 + 3)
        if test.passes():
            ratios.append(test.stat / test.dof)
            assert abs(np.linalg.norm(res.V) - v_true) < 0.5 * v_true
            assert not res.chi_square(sigma / 2).passes()  # the same fit, noise claimed too small
    assert len(ratios) >= 3 and 0.7 < np.mean(ratios) < 1.1
    assert not tests[0.0].passes()


def test_dynamic_initialization_skips_a_window_that_fails_its_chi_square(v1_features):
    from vinkit.estimation.vio.initialization import dynamic_initialization

    d = v1_features
    sigma = 1.0 / d.calibs[0].intrinsics[0]
    args = (d.imu, d.tracks, d.trajectory.t_origin_ns, d.calibs[0].T_BS, 0.0)
    blind = dynamic_initialization(*args, max_attempts=10)
    gated = dynamic_initialization(*args, max_attempts=10, bearing_sigma=sigma)
    assert blind.t == pytest.approx(0.0, abs=0.06)
    assert np.linalg.norm(blind.state.v) > 3.0  # the wrong solution, taken without the test
    assert gated.t > 0.9 and "chi-square" in gated.attempts[0]
    v_true = d.ground_truth.v[nearest_index(d.ground_truth.t, np.array([gated.t]))[0]]
    assert abs(np.linalg.norm(gated.state.v) - np.linalg.norm(v_true)) < 0.2
