"""A noise-free IMU motion with its exact (Euler-integrated, same zero-order hold) states."""

from __future__ import annotations

import numpy as np

from vinkit.geometry import Exp

G = 9.81
DT = 0.005


def constant_rate_motion(duration: float, w_B=(0.3, -0.2, 0.5), a_B=(0.4, 0.1, -0.2), v0=(0.5, 0.0, 0.1)):
    """Body rate and body-frame acceleration held constant: IMU samples ``(t, gyro, accel)`` and
    the true ``(R_WB, p_W, v_W)`` at every sample time (keys rounded to 1 us)."""
    t = np.arange(0.0, duration + DT / 2, DT)
    w_B, a_B = np.asarray(w_B, float), np.asarray(a_B, float)
    R = [Exp(w_B * ti) for ti in t]
    gyro = np.tile(w_B, (len(t), 1))
    accel = np.array([a_B - Rt.T @ np.array([0.0, 0.0, -G]) for Rt in R])
    p, v = np.zeros(3), np.asarray(v0, float)
    truth = {0.0: (R[0], p.copy(), v.copy())}
    for i in range(len(t) - 1):
        a_W = R[i] @ a_B
        p = p + v * DT + 0.5 * a_W * DT * DT
        v = v + a_W * DT
        truth[round(t[i + 1], 6)] = (R[i + 1], p.copy(), v.copy())
    return t, gyro, accel, truth
