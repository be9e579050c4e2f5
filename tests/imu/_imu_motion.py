"""A smooth analytic test motion with exact body rate and specific force (independent of vinkit.sim).

``R_WB(t) = R0 Exp(s t) Exp(phi(t))``: a constant spin ``s`` and a sinusoidal wobble ``phi``;
the body rate is exactly ``w = Exp(phi)^T s + Jr(phi) phi_dot``. ``p_W(t)`` is a sum of sinusoids, so ``v`` and ``a_W`` are exact and the
specific force is ``f = R_WB^T (a_W - g_W)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vinkit.geometry import Exp, Jr, gravity_vector

G_W = gravity_vector(9.81)


@dataclass(frozen=True)
class Motion:
    rot_amp: np.ndarray  # rad
    rot_freq: np.ndarray  # rad/s
    pos_amp: np.ndarray  # m
    pos_freq: np.ndarray  # rad/s
    R0: np.ndarray
    spin: np.ndarray  # rad/s
    circle_radius: float = 0.0  # m, circle in the xy plane traversed at the spin rate s_z

    def phi(self, t: float):
        return self.rot_amp * np.sin(self.rot_freq * t + 0.3), self.rot_amp * self.rot_freq * np.cos(
            self.rot_freq * t + 0.3
        )

    def pose(self, t: float):
        phi, _ = self.phi(t)
        R = self.R0 @ Exp(self.spin * t) @ Exp(phi)
        wt = self.pos_freq * t + 0.7
        p = self.pos_amp * np.sin(wt)
        v = self.pos_amp * self.pos_freq * np.cos(wt)
        a = -self.pos_amp * self.pos_freq**2 * np.sin(wt)
        if self.circle_radius:
            om = self.spin[2]
            c, s = np.cos(om * t), np.sin(om * t)
            r = self.circle_radius
            p = p + r * np.array([c, s, 0.0])
            v = v + r * om * np.array([-s, c, 0.0])
            a = a - r * om * om * np.array([c, s, 0.0])
        return R, p, v, a

    def imu(self, t: float):
        """Exact ``(w_B [rad/s], f_B [m/s^2])`` at time ``t``."""
        phi, phi_dot = self.phi(t)
        R, _, _, a = self.pose(t)
        return Exp(phi).T @ self.spin + Jr(phi) @ phi_dot, R.T @ (a - G_W)

    def samples(self, rate_hz: float, t_end: float):
        t = np.arange(0.0, t_end + 0.5 / rate_hz, 1.0 / rate_hz)
        w, f = zip(*(self.imu(ti) for ti in t), strict=True)
        return t, np.array(w), np.array(f)

    def preintegrals(self, t0: float, t1: float):
        """Exact ``(dR, alpha, beta)`` of CPI eq. 53-54 (gravity outside) from the poses."""
        R0, p0, v0, _ = self.pose(t0)
        R1, p1, v1, _ = self.pose(t1)
        T = t1 - t0
        return (
            R0.T @ R1,
            R0.T @ (p1 - p0 - v0 * T - 0.5 * G_W * T * T),
            R0.T @ (v1 - v0 - G_W * T),
        )


def carousel() -> Motion:
    """A carousel: 6 rad/s yaw spin on a 0.5 m arm, with a 0.1 rad tilt wobble (CPI Fig. 3).

    The true local (centripetal) acceleration is nearly constant in the body frame while the
    body spins fast; the wobble tilts gravity in the body frame.
    """
    return Motion(
        rot_amp=np.array([0.1, 0.08, 0.02]),
        rot_freq=np.array([3.0, 4.0, 2.5]),
        pos_amp=np.array([0.02, 0.03, 0.01]),
        pos_freq=np.array([2.0, 1.5, 3.0]),
        R0=np.eye(3),
        spin=np.array([0.0, 0.0, 6.0]),
        circle_radius=0.5,
    )


def tumbling() -> Motion:
    """6 rad/s spin about a tilted axis, centimetre translation: gravity rotates in the body."""
    return Motion(
        rot_amp=np.array([0.05, 0.04, 0.03]),
        rot_freq=np.array([2.0, 3.0, 2.5]),
        pos_amp=np.array([0.02, 0.03, 0.01]),
        pos_freq=np.array([2.0, 1.5, 3.0]),
        R0=Exp([0.2, -0.1, 0.4]),
        spin=np.array([4.0, 3.0, 3.0]),
    )


def general_motion() -> Motion:
    """Moderate rotation with metre-scale accelerations."""
    return Motion(
        rot_amp=np.array([0.3, 0.4, 0.6]),
        rot_freq=np.array([2.0, 1.0, 1.5]),
        pos_amp=np.array([1.0, 0.7, 0.3]),
        pos_freq=np.array([2.0, 2.5, 3.0]),
        R0=np.eye(3),
        spin=np.array([0.0, 0.0, 0.5]),
    )


def rk4_preintegrals(motion: Motion, t0: float, t1: float, steps: int):
    """Integrate ``R' = R [w]``, ``beta' = R f``, ``alpha' = beta`` with RK4 (continuous truth)."""
    h = (t1 - t0) / steps

    def deriv(t, y):
        R = y[:9].reshape(3, 3)
        w, f = motion.imu(t)
        Wx = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
        return np.concatenate([(R @ Wx).ravel(), y[12:15], R @ f])

    y = np.concatenate([np.eye(3).ravel(), np.zeros(6)])  # [R, alpha, beta]
    t = t0
    for _ in range(steps):
        k1 = deriv(t, y)
        k2 = deriv(t + h / 2, y + h / 2 * k1)
        k3 = deriv(t + h / 2, y + h / 2 * k2)
        k4 = deriv(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
    return y[:9].reshape(3, 3), y[9:12], y[12:15]
