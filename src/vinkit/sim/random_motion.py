"""The papers' random-motion protocols: inputs drawn at 100 Hz and held constant over each step.

* ICRA 2011 Sec. VI.A: world-frame linear acceleration and body angular acceleration drawn i.i.d.
  N(0, (1 m/s^2)^2) and N(0, (1 deg/s^2)^2) per component at every 0.01 s step.
* FnT 2013 Sec. 3.3.1: start at ``r = [0.5, 0.5, 0.5]`` m, ``v = [0.1, 0.1, 0.1]`` m/s, attitude
  identity; linear acceleration N(0, (1 m/s^2)^2) and angular *speed* N(0, (10 deg/s)^2) drawn at 100 Hz.

Within step ``k`` (``tau = t - t_k``) the motion is, exactly,
``a_W = a_k``, ``v_W = v_k + a_k tau``, ``p_W = p_k + v_k tau + a_k tau^2 / 2``,
``omega_B = omega_k + alpha_k tau``, ``omega_dot_B = alpha_k``, and ``R_WB = R_k Exp(phi(tau))`` with
the fourth-order Magnus expansion of ``dR/dt = R [omega_B]_x``::

    phi(tau) = omega_k tau + alpha_k tau^2 / 2 + tau^3 / 12 (omega_k x alpha_k)

which is exact when ``alpha_k = 0`` (FnT) and otherwise errs by ``O(tau^5 |omega|^2 |alpha|)``
(< 1e-13 rad per step for the ICRA values).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from vinkit.errors import VinkitError
from vinkit.geometry.so3 import Array, is_rotation
from vinkit.sim.trajectory import Trajectory, TrajectoryState, check_positive

#: Snap tolerance at step boundaries, in steps (10 ns at 100 Hz).
_BOUNDARY_TOL = 1e-6


def _magnus(omega: Array, alpha: Array, tau: Array) -> Array:
    tt = tau[:, None]
    return omega * tt + 0.5 * alpha * tt**2 + (tt**3 / 12.0) * np.cross(omega, alpha)


class RandomMotionTrajectory(Trajectory):
    """Piecewise-constant-input motion (module docstring) with knots every ``1 / rate_hz`` s.

    Args:
        accel: (K, 3) world-frame acceleration of each step [m/s^2].
        omega: (K, 3) body angular velocity at the start of each step [rad/s].
        alpha: (K, 3) body angular acceleration of each step [rad/s^2].
        rate_hz: step rate [Hz]; the trajectory spans ``[0, K / rate_hz]``.
        p0, v0, R0: initial position [m], velocity [m/s], orientation ``R_WB``.
    """

    def __init__(self, accel: ArrayLike, omega: ArrayLike, alpha: ArrayLike, rate_hz: float = 100.0,
                 p0: ArrayLike = (0.0, 0.0, 0.0), v0: ArrayLike = (0.0, 0.0, 0.0),
                 R0: ArrayLike | None = None):
        self.rate_hz = check_positive(rate_hz, "rate_hz")
        self.accel = np.asarray(accel, dtype=float)
        self.omega = np.asarray(omega, dtype=float)
        self.alpha = np.asarray(alpha, dtype=float)
        k = len(self.accel)
        for name, arr in (("accel", self.accel), ("omega", self.omega), ("alpha", self.alpha)):
            if arr.shape != (k, 3) or k == 0 or not np.all(np.isfinite(arr)):
                raise VinkitError(f"expected a finite ({k}, 3) array, got shape {arr.shape}", source=name)
        R0 = np.eye(3) if R0 is None else np.asarray(R0, dtype=float)
        if not is_rotation(R0):
            raise VinkitError("expected a 3x3 rotation matrix", source="R0")
        h = 1.0 / self.rate_hz
        self.t_start, self.t_end, self.t_origin_ns = 0.0, k * h, 0
        # Knot states by exact step-wise integration (prefix sums for p, v; rotation products).
        self.v_k = np.asarray(v0, dtype=float) + h * np.vstack([np.zeros(3), np.cumsum(self.accel, 0)])
        dp = self.v_k[:-1] * h + 0.5 * self.accel * h * h
        self.p_k = np.asarray(p0, dtype=float) + np.vstack([np.zeros(3), np.cumsum(dp, 0)])
        steps = Rotation.from_rotvec(_magnus(self.omega, self.alpha, np.full(k, h))).as_matrix()
        self.R_k = np.empty((k + 1, 3, 3))
        self.R_k[0] = R0
        for j in range(k):
            self.R_k[j + 1] = self.R_k[j] @ steps[j]

    def _state(self, t: Array) -> TrajectoryState:
        h = 1.0 / self.rate_hz
        # A time on a step boundary belongs to the step it starts (the protocol's sample i sees
        # input i). Times within 1e-6 steps of a boundary are snapped to it, because t = k / rate
        # in floating point may land just below (0.29 * 100 = 28.999...); p, v, R are continuous
        # there, so only the jumping inputs (a, omega, alpha) are affected, and correctly.
        k = np.clip(np.floor(t * self.rate_hz + _BOUNDARY_TOL).astype(int), 0, len(self.accel) - 1)
        tau = t - k * h
        a, w, al = self.accel[k], self.omega[k], self.alpha[k]
        tt = tau[:, None]
        p = self.p_k[k] + self.v_k[k] * tt + 0.5 * a * tt**2
        v = self.v_k[k] + a * tt
        R = self.R_k[k] @ Rotation.from_rotvec(_magnus(w, al, tau)).as_matrix()
        return TrajectoryState(t, R, p, v, a.copy(), w + al * tt, al.copy())

    @classmethod
    def icra(cls, duration: float = 10.0, seed: int | None = None, sigma_accel: float = 1.0,
             sigma_alpha_deg: float = 1.0, p0: ArrayLike = (0.0, 0.0, 0.0),
             v0: ArrayLike = (0.0, 0.0, 0.0), omega0: ArrayLike = (0.0, 0.0, 0.0),
             R0: ArrayLike | None = None, rate_hz: float = 100.0) -> RandomMotionTrajectory:
        """ICRA 2011 Sec. VI.A: random linear [m/s^2] and angular [deg/s^2] acceleration at 100 Hz.

        The paper varies the initial speed and position between runs: pass ``p0``, ``v0``, ``omega0``.
        """
        k = _steps(duration, rate_hz)
        rng = np.random.default_rng(seed)
        accel = _sigma(sigma_accel, "sigma_accel") * rng.standard_normal((k, 3))
        alpha = np.deg2rad(_sigma(sigma_alpha_deg, "sigma_alpha_deg")) * rng.standard_normal((k, 3))
        h = 1.0 / rate_hz
        omega = np.asarray(omega0, dtype=float) + h * np.vstack([np.zeros(3), np.cumsum(alpha[:-1], 0)])
        return cls(accel, omega, alpha, rate_hz, p0, v0, R0)

    @classmethod
    def fnt(cls, duration: float = 10.0, seed: int | None = None, sigma_accel: float = 1.0,
            sigma_omega_deg: float = 10.0, p0: ArrayLike = (0.5, 0.5, 0.5),
            v0: ArrayLike = (0.1, 0.1, 0.1), R0: ArrayLike | None = None,
            rate_hz: float = 100.0) -> RandomMotionTrajectory:
        """FnT 2013 Sec. 3.3.1: random linear acceleration [m/s^2] and angular speed [deg/s] at 100 Hz."""
        k = _steps(duration, rate_hz)
        rng = np.random.default_rng(seed)
        accel = _sigma(sigma_accel, "sigma_accel") * rng.standard_normal((k, 3))
        omega = np.deg2rad(_sigma(sigma_omega_deg, "sigma_omega_deg")) * rng.standard_normal((k, 3))
        return cls(accel, omega, np.zeros((k, 3)), rate_hz, p0, v0, R0)


def _steps(duration: float, rate_hz: float) -> int:
    d = check_positive(duration, "duration")
    return max(1, int(round(d * check_positive(rate_hz, "rate_hz"))))


def _sigma(value: float, name: str) -> float:
    v = float(value)
    if not np.isfinite(v) or v < 0.0:
        raise VinkitError(f"expected a finite standard deviation >= 0, got {value!r}", source=name)
    return v
