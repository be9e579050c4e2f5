"""Observable modes of ICRA 2011 (eq. 17-20, App. A) against independent computations."""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.errors import DegenerateProblemError
from vinkit.estimation.ekf import (
    gravity_direction,
    modes_from_quaternion,
    modes_rate,
    quaternion_from_modes,
    roll_pitch,
    roll_pitch_from_modes,
)
from vinkit.estimation.ekf.modes import M_CHART
from vinkit.geometry import Exp, quat_to_rot, rot_to_quat

RNG = np.random.default_rng(3)
ATTITUDES = [Exp(RNG.normal(scale=0.6, size=3)) for _ in range(20)]


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` built from elementary rotations (the App. A convention)."""
    return Exp([0, 0, yaw]) @ Exp([0, pitch, 0]) @ Exp([roll, 0, 0])


@pytest.mark.parametrize("R", ATTITUDES[:8])
def test_eq17_matches_chart_and_is_yaw_invariant(R):
    q = rot_to_quat(R)
    m = modes_from_quaternion(q)
    np.testing.assert_allclose(M_CHART.from_z(gravity_direction(R))[0], m, rtol=1e-12)
    # Rotating about the vertical (the symmetry of eq. 4) leaves the modes unchanged.
    m_yawed = modes_from_quaternion(rot_to_quat(Exp([0, 0, 1.3]) @ R))
    np.testing.assert_allclose(m_yawed, m, rtol=1e-10)


@pytest.mark.parametrize("R", ATTITUDES[:8])
def test_eq19_and_appendix_a_recover_roll_pitch(R):
    roll, pitch = roll_pitch(gravity_direction(R))
    yaw = np.arctan2(R[1, 0], R[0, 0])
    np.testing.assert_allclose(_rpy_matrix(roll, pitch, yaw), R, atol=1e-12)
    m = modes_from_quaternion(rot_to_quat(R))
    np.testing.assert_allclose(roll_pitch_from_modes(m), (roll, pitch), atol=1e-12)
    q0 = quaternion_from_modes(m)  # App. A with Y = 0
    np.testing.assert_allclose(quat_to_rot(q0), _rpy_matrix(roll, pitch, 0.0), atol=1e-12)
    # Eq. 20: gravity in the local frame, chi = g [sin P, -sin R cos P, -cos R cos P].
    chi = -9.81 * gravity_direction(R)
    np.testing.assert_allclose(chi, 9.81 * np.array([np.sin(pitch), -np.sin(roll) * np.cos(pitch),
                                                      -np.cos(roll) * np.cos(pitch)]), atol=1e-12)


@pytest.mark.parametrize("R", ATTITUDES[8:14])
def test_eq18_is_the_derivative_of_the_exact_flow(R):
    """ICRA eq. 18 against d/dt of m(z(t)) with dz/dt = -omega x z, by central differences."""
    z = gravity_direction(R)
    w = RNG.normal(size=3)
    h = 1e-6
    plus = M_CHART.from_z(Exp(w * h).T @ z)[0]
    minus = M_CHART.from_z(Exp(-w * h).T @ z)[0]
    m = M_CHART.from_z(z)[0]
    np.testing.assert_allclose(modes_rate(m, w), (plus - minus) / (2 * h), rtol=1e-6, atol=1e-8)


def test_modes_are_singular_exactly_where_documented():
    level = rot_to_quat(np.eye(3))
    assert np.all(np.isnan(modes_from_quaternion(level)))  # 0/0 at q_x^2 + q_y^2 = 0
    zero_pitch = rot_to_quat(_rpy_matrix(0.3, 0.0, 0.0))
    assert np.isinf(modes_from_quaternion(zero_pitch)[0])
    zero_roll = rot_to_quat(_rpy_matrix(0.0, 0.3, 0.0))
    assert np.isinf(modes_from_quaternion(zero_roll)[1])
    with pytest.raises(DegenerateProblemError):
        M_CHART.from_z(gravity_direction(_rpy_matrix(0.3, 0.0, 0.0)))
