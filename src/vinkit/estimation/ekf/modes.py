"""Observable modes of the one-camera + IMU system (ICRA 2011 eq. 5, 17-20, App. A) and charts.

The attitude information the sensors carry is the gravity direction in the body frame,
``z = R_WB^T e_3`` (the unit vector "up" seen from the body; ``A_g = -g z`` is ICRA's gravity in the
local frame, App. A: ``chi = g [sin P, -sin R cos P, -cos R cos P]``, eq. 20). Two numbers fix it:

* ICRA eq. 17: ``m_1 = (q_x^2 + q_y^2) / (q_t q_y - q_x q_z)``, ``m_2 = (q_x^2 + q_y^2) / (q_t q_x + q_y q_z)``.
  In terms of ``z``: ``m_1 = -(1 - z_3) / z_1`` and ``m_2 = (1 - z_3) / z_2``, i.e. ``(-1/m_1, 1/m_2)``
  is the stereographic projection of ``z`` from the north pole ``e_3``.
* Hence ``m_1`` is singular at zero pitch (``z_1 = 0``), ``m_2`` at zero roll (``z_2 = 0``), and
  both are ``0/0`` at level attitude (``q_x^2 + q_y^2 -> 0``).

:class:`Chart` parametrizes ``z`` by two coordinates ``s``: ``"m"`` (the paper's ``[m_1, m_2]``),
``"south"`` (stereographic from ``-e_3``, regular everywhere except upside-down, best near level
flight) and ``"north"`` (from ``+e_3``, regular everywhere except level). The observable-mode EKF
(``vinkit.estimation.ekf.observable``) runs in the ``"m"`` chart where it is well conditioned and
moves to a stereographic chart of the same direction near the singular set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from vinkit.errors import DegenerateProblemError
from vinkit.geometry.so3 import Array

E3 = np.array([0.0, 0.0, 1.0])


@dataclass
class ObservableModes:
    """Observable modes (ICRA Sec. III) of an estimate or of the truth.

    Attributes:
        F: feature positions in the body frame [m] (N, 3).
        V: body velocity in the body frame [m/s] (3,).
        z: world "up" in the body frame (unit, (3,)); roll/pitch follow from it.
    """

    F: Array
    V: Array
    z: Array

    @property
    def roll(self) -> float:
        """Roll [rad] (App. A, zero yaw): ``atan2(z_2, z_3)``."""
        return roll_pitch(self.z)[0]

    @property
    def pitch(self) -> float:
        """Pitch [rad] (App. A): ``asin(-z_1)``."""
        return roll_pitch(self.z)[1]


def gravity_direction(R_WB: ArrayLike) -> Array:
    """``z = R_WB^T e_3``: the world's up axis in the body frame (``A_g = -g z``)."""
    return np.asarray(R_WB, dtype=float)[2, :].copy()


def roll_pitch(z: ArrayLike) -> tuple[float, float]:
    """Roll and pitch [rad] of a gravity direction (ICRA eq. 20: ``z = [-sP, sR cP, cR cP]``)."""
    z = np.asarray(z, dtype=float)
    return float(np.arctan2(z[1], z[2])), float(np.arcsin(np.clip(-z[0], -1.0, 1.0)))


def modes_from_quaternion(q_wxyz: ArrayLike) -> Array:
    """``[m_1, m_2]`` of a Hamilton quaternion ``[q_t, q_x, q_y, q_z]`` (ICRA eq. 17; inf/nan on the singular set)."""
    qt, qx, qy, qz = np.asarray(q_wxyz, dtype=float)
    num = qx * qx + qy * qy
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.array([num / (qt * qy - qx * qz), num / (qt * qx + qy * qz)])


def roll_pitch_from_modes(m: ArrayLike) -> tuple[float, float]:
    """Roll and pitch [rad] from ``[m_1, m_2]`` (ICRA eq. 19, with ``atan2`` for the full range)."""
    m1, m2 = np.asarray(m, dtype=float)
    a, b = m1 * m1, m2 * m2
    D = a + b + a * b
    return float(np.arctan2(2 * a * m2, a + b - a * b)), float(np.arcsin(2 * m1 * b / D))


def quaternion_from_modes(m: ArrayLike) -> Array:
    """Hamilton quaternion ``[q_t, q_x, q_y, q_z]`` with roll, pitch of ``m`` and zero yaw (App. A)."""
    roll, pitch = roll_pitch_from_modes(m)
    cr, sr, cp, sp = np.cos(roll / 2), np.sin(roll / 2), np.cos(pitch / 2), np.sin(pitch / 2)
    return np.array([cr * cp, sr * cp, cr * sp, -sr * sp])


def modes_rate(m: ArrayLike, omega: ArrayLike) -> Array:
    """ICRA eq. 18: ``[dm_1/dt, dm_2/dt]`` for body angular rate ``omega`` [rad/s].

    The filter does not integrate this ODE numerically: it maps ``m`` to ``z`` and rotates ``z``
    exactly over each IMU interval (same model, exact for a constant rate); this function documents
    the equation and lets the tests check that both agree.
    """
    m1, m2 = np.asarray(m, dtype=float)
    wx, wy, wz = np.asarray(omega, dtype=float)
    dm1 = wx * m1 / m2 + 0.5 * wy * (m1 * m1 + 1.0 - m1 * m1 / (m2 * m2)) + wz * m1 * m1 / m2
    dm2 = 0.5 * wx * (m2 * m2 - m2 * m2 / (m1 * m1) + 1.0) + wy * m2 / m1 - wz * m2 * m2 / m1
    return np.array([dm1, dm2])


def _stereo_inv(s: Array, pole: float) -> tuple[Array, Array]:
    """``z`` and ``dz/ds`` (3x2) of the stereographic coordinates ``s`` from the pole ``pole * e_3``."""
    n2 = float(s @ s)
    d = 1.0 + n2
    z = np.array([2 * s[0], 2 * s[1], pole * (n2 - 1.0)]) / d
    J = np.zeros((3, 2))
    J[0:2, :] = 2.0 * np.eye(2) / d - 4.0 * np.outer(s, s) / d**2
    J[2, :] = pole * 4.0 * s / d**2  # d/ds of pole (n2 - 1)/(1 + n2)
    return z, J


def _stereo(z: Array, pole: float) -> tuple[Array, Array]:
    """Stereographic coordinates ``s = z_12 / (1 - pole z_3)`` and ``ds/dz`` (2x3)."""
    den = 1.0 - pole * z[2]
    if den < 1e-12:
        raise DegenerateProblemError(
            f"the stereographic chart from {'+' if pole > 0 else '-'}e_3 is singular at z = {z.tolist()}"
        )
    s = z[:2] / den
    J = np.zeros((2, 3))
    J[:, 0:2] = np.eye(2) / den
    J[:, 2] = pole * s / den
    return s, J


@dataclass(frozen=True)
class Chart:
    """A two-coordinate chart ``s`` of the gravity direction ``z`` (unit 3-vector).

    ``name`` is ``"m"`` (ICRA eq. 17, ``s = [m_1, m_2]``), ``"south"`` or ``"north"``
    (stereographic projections from ``-e_3`` / ``+e_3``).
    """

    name: str

    def to_z(self, s: ArrayLike) -> tuple[Array, Array]:
        """``z(s)`` and ``dz/ds`` (3x2)."""
        s = np.asarray(s, dtype=float)
        if self.name == "south":
            return _stereo_inv(s, -1.0)
        if self.name == "north":
            return _stereo_inv(s, 1.0)
        m1, m2 = s
        z, J = _stereo_inv(np.array([-1.0 / m1, 1.0 / m2]), 1.0)
        return z, J * np.array([1.0 / (m1 * m1), -1.0 / (m2 * m2)])

    def from_z(self, z: ArrayLike) -> tuple[Array, Array]:
        """``s(z)`` and ``ds/dz`` (2x3); ``z`` must be a unit vector off the chart's singular set."""
        z = np.asarray(z, dtype=float)
        if self.name == "south":
            return _stereo(z, -1.0)
        if self.name == "north":
            return _stereo(z, 1.0)
        X, J = _stereo(z, 1.0)  # X = (-1/m_1, 1/m_2)
        if min(abs(X[0]), abs(X[1])) < 1e-12:
            raise DegenerateProblemError(f"m_1, m_2 (ICRA eq. 17) are singular at z = {z.tolist()}")
        m = np.array([-1.0 / X[0], 1.0 / X[1]])
        return m, np.array([[1.0 / (X[0] * X[0])], [-1.0 / (X[1] * X[1])]]) * J

    def conditioning(self, z: ArrayLike) -> float:
        """Distance-like margin of ``z`` from the chart's singular set (larger is safer)."""
        z = np.asarray(z, dtype=float)
        if self.name == "south":
            return 1.0 + z[2]
        if self.name == "north":
            return 1.0 - z[2]
        return float(min(abs(z[0]), abs(z[1])))


M_CHART = Chart("m")
SOUTH_CHART = Chart("south")
NORTH_CHART = Chart("north")
