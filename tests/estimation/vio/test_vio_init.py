"""Static initialization: gravity direction and gyro bias from an automatically found rest interval."""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.datasets.types import ImuData
from vinkit.errors import DegenerateProblemError
from vinkit.estimation.vio.initialization import gravity_aligned_rotation, static_initialization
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
