"""Initialization of the VIO from a rest interval found automatically in the IMU data.

At rest (CONVENTIONS: ``a_m = R_WB^T (a_W - g_W) + b_a + n_a`` with ``a_W = 0``) the mean specific
force is ``R_WB^T [0, 0, g]`` (plus the accelerometer bias, which is not separable from tilt here
and is taken as zero with a loose prior), and the mean angular rate is the gyroscope bias. Roll and
pitch follow from the gravity direction; yaw and position are unobservable and set to zero
(the window's gauge prior holds them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vinkit.datasets.inspect import detect_static_intervals
from vinkit.datasets.types import ImuData
from vinkit.errors import DegenerateProblemError
from vinkit.estimation.vio.estimator import NavState
from vinkit.geometry import Exp
from vinkit.geometry.so3 import Array

#: Margin [s] dropped at the edges of a detected rest interval (the detector works on 0.5 s windows).
_EDGE_S = 0.25

__all__ = ["StaticInit", "gravity_aligned_rotation", "static_initialization"]


@dataclass
class StaticInit:
    """Result of :func:`static_initialization`: the state and the rest interval used [s]."""

    state: NavState
    interval: tuple[float, float]
    accel_norm: float


def gravity_aligned_rotation(f_B: Array) -> Array:
    """``R_WB`` with zero yaw mapping the mean specific force ``f_B`` [m/s^2] onto ``+z_W``.

    The smallest rotation taking ``f_B/|f_B|`` to ``z`` gives ``R_BW``'s tilt; its yaw about
    ``z_W`` is then removed so that the body x axis projects onto the world x axis.
    """
    f = np.asarray(f_B, float) / np.linalg.norm(f_B)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(f, z)
    s, c = np.linalg.norm(axis), float(f @ z)
    R = Exp(axis / s * np.arctan2(s, c)) if s > 1e-12 else (np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0]))
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return Exp([0.0, 0.0, -yaw]) @ R


def static_initialization(imu: ImuData, t_start: float, max_lead_s: float = 0.5) -> StaticInit:
    """State at ``t_start`` [s] from the rest interval that contains it.

    The rest interval is found by :func:`vinkit.datasets.inspect.detect_static_intervals`
    (vibration-robust block statistics). It must contain ``t_start`` (or begin at most
    ``max_lead_s`` after it, for a rig that is still while the first images arrive).

    Raises:
        DegenerateProblemError: when the rig is not at rest around ``t_start``.
    """
    for t0, t1 in detect_static_intervals(imu):
        if t0 - max_lead_s <= t_start <= t1:
            # The detector's interval edges are only block-accurate: keep clear of the motion.
            m = (imu.t >= t0 + _EDGE_S * (t0 > imu.t[0])) & (imu.t <= t1 - _EDGE_S)
            f = imu.accel[m].mean(axis=0)
            bg = imu.gyro[m].mean(axis=0)
            R = gravity_aligned_rotation(f)
            state = NavState(R, np.zeros(3), np.zeros(3), bg, np.zeros(3))
            return StaticInit(state, (float(t0), float(t1)), float(np.linalg.norm(f)))
    raise DegenerateProblemError(
        f"the IMU is not at rest around the first frame (t = {t_start:.3f} s): no static interval "
        "of >= 1 s found there, so the static initialization cannot be used"
    )
