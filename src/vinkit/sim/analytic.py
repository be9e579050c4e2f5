"""Closed-form trajectories for degenerate-case tests: circle, figure-eight, constant velocity/acceleration.

Position and the ZYX Euler angles ``(yaw, pitch, roll)`` are given with their first two time
derivatives; ``R_WB = R0 Rz(yaw) Ry(pitch) Rx(roll)`` and the body rates follow exactly from
:func:`vinkit.sim.trajectory.exp_chain`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from vinkit.errors import VinkitError
from vinkit.geometry.so3 import Array, is_rotation
from vinkit.sim.trajectory import Trajectory, TrajectoryState, check_positive, exp_chain

#: ``f(t (N,)) -> (value, first derivative, second derivative)``, each (N, 3).
Curve = Callable[[Array], tuple[Array, Array, Array]]

_ZYX_AXES = np.eye(3)[[2, 1, 0]]


class AnalyticTrajectory(Trajectory):
    """Trajectory from closed-form position and Euler-angle curves on ``[0, duration]``.

    Args:
        position: curve of ``p_W`` [m] (with velocity and acceleration).
        euler_zyx: curve of ``(yaw, pitch, roll)`` [rad] (with rates and accelerations).
        duration: length [s].
        R0: constant rotation applied on the left, ``R_WB = R0 Rz Ry Rx``.
    """

    def __init__(self, position: Curve, euler_zyx: Curve, duration: float, R0: ArrayLike | None = None):
        self.t_start = 0.0
        self.t_end = check_positive(duration, "duration")
        self.t_origin_ns = 0
        self.R0 = np.eye(3) if R0 is None else np.asarray(R0, dtype=float)
        if not is_rotation(self.R0):
            raise VinkitError("expected a 3x3 rotation matrix", source="R0")
        self._position = position
        self._euler = euler_zyx

    def _state(self, t: Array) -> TrajectoryState:
        p, v, a = self._position(t)
        ang, dang, ddang = self._euler(t)
        n = len(t)
        d = np.broadcast_to(_ZYX_AXES, (n, 3, 3))
        R, w, wd = exp_chain(np.broadcast_to(self.R0, (n, 3, 3)), ang, dang, ddang, d)
        return TrajectoryState(t, R, p, v, a, w, wd)


def _vec(x: ArrayLike, name: str) -> Array:
    arr = np.asarray(x, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise VinkitError(f"expected 3 finite numbers, got {x!r}", source=name)
    return arr


def _polynomial(c0: Array, c1: Array, c2: Array) -> Curve:
    """Curve ``c0 + c1 t + c2 t^2 / 2``."""

    def curve(t: Array) -> tuple[Array, Array, Array]:
        tt = t[:, None]
        return c0 + c1 * tt + 0.5 * c2 * tt**2, c1 + c2 * tt, np.broadcast_to(c2, (len(t), 3)).copy()

    return curve


def _sinusoids(offset: Array, amplitude: Array, omega: Array, phase: Array) -> Curve:
    """Curve ``offset + amplitude * sin(omega t + phase)`` per component."""

    def curve(t: Array) -> tuple[Array, Array, Array]:
        arg = omega * t[:, None] + phase
        s, c = np.sin(arg), np.cos(arg)
        return offset + amplitude * s, amplitude * omega * c, -amplitude * omega**2 * s

    return curve


def constant_velocity(duration: float = 10.0, velocity: ArrayLike = (1.0, 0.0, 0.0),
                      p0: ArrayLike = (0.0, 0.0, 1.0), R0: ArrayLike | None = None) -> AnalyticTrajectory:
    """Straight line at constant velocity [m/s], constant attitude (infinite VI-SfM solutions, FnT Table 3.1)."""
    zero = np.zeros(3)
    return AnalyticTrajectory(_polynomial(_vec(p0, "p0"), _vec(velocity, "velocity"), zero),
                              _polynomial(zero, zero, zero), duration, R0)


def constant_acceleration(duration: float = 10.0, acceleration: ArrayLike = (0.5, 0.0, 0.0),
                          v0: ArrayLike = (0.0, 0.0, 0.0), p0: ArrayLike = (0.0, 0.0, 1.0),
                          R0: ArrayLike | None = None) -> AnalyticTrajectory:
    """Constant acceleration [m/s^2] in W, constant attitude (two VI-SfM solutions, FnT Table 3.1)."""
    zero = np.zeros(3)
    return AnalyticTrajectory(
        _polynomial(_vec(p0, "p0"), _vec(v0, "v0"), _vec(acceleration, "acceleration")),
        _polynomial(zero, zero, zero), duration, R0)


def circle(duration: float = 10.0, radius: float = 2.0, period: float = 10.0, height: float = 1.0,
           z_amplitude: float = 0.0) -> AnalyticTrajectory:
    """Horizontal circle of ``radius`` [m] around the z axis, one lap per ``period`` [s].

    The body x axis points along the velocity (yaw = phase + pi/2), so ``omega_B = [0, 0, 2 pi/period]``
    is constant; ``z_amplitude`` [m] adds a vertical oscillation at twice the lap frequency.
    """
    r = check_positive(radius, "radius")
    w = 2.0 * np.pi / check_positive(period, "period")
    position = _sinusoids(np.array([0.0, 0.0, float(height)]), np.array([r, r, float(z_amplitude)]),
                          np.array([w, w, 2.0 * w]), np.array([np.pi / 2, 0.0, 0.0]))
    yaw = _polynomial(np.array([np.pi / 2, 0.0, 0.0]), np.array([w, 0.0, 0.0]), np.zeros(3))
    return AnalyticTrajectory(position, yaw, duration)


def figure_eight(duration: float = 10.0, size: float = 2.0, period: float = 10.0, height: float = 1.0,
                 yaw_amplitude: float = 0.5, tilt_amplitude: float = 0.1) -> AnalyticTrajectory:
    """Lissajous figure-eight ``x = size sin(w t)``, ``y = size/2 sin(2 w t)``, ``z`` oscillating.

    Attitude oscillates on all three axes (yaw ``yaw_amplitude``, pitch/roll ``tilt_amplitude`` [rad]),
    which excites every direction of rotation and acceleration.
    """
    a = check_positive(size, "size")
    w = 2.0 * np.pi / check_positive(period, "period")
    position = _sinusoids(np.array([0.0, 0.0, float(height)]), np.array([a, a / 2, 0.2 * a]),
                          np.array([w, 2 * w, w]), np.array([0.0, 0.0, np.pi / 2]))
    angles = _sinusoids(np.zeros(3), np.array([yaw_amplitude, tilt_amplitude, tilt_amplitude]),
                        np.array([w, 2 * w, 3 * w]), np.array([0.0, np.pi / 3, 0.0]))
    return AnalyticTrajectory(position, angles, duration)
