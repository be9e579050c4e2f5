"""Error-state EKF on the full (non-observable) state of ICRA 2011 Sec. II and FnT Sec. 3.4.

State (ICRA eq. 1, FnT Sec. 3.4 ``x^e``), in the global frame ``W`` fixed by the features:

* ``r`` position of the body (= camera) in ``W`` [m], ``v`` velocity in ``W`` [m/s],
  ``R = R_WB`` orientation (the paper's quaternion ``q`` maps local to global,
  ``F^ = -q* r^ q``, so ``R_WB = quat_to_rot(q)``);
* feature 1 is the origin of ``W`` (ICRA Sec. II); with two or more features (FnT Sec. 3.4) the
  second one lies in the ``xz`` plane and contributes ``p_x, p_z``; the others ``f_3 .. f_N``;
* optional accelerometer and gyroscope biases ``A_bias, W_bias`` (FnT Sec. 3.3.2), with the
  vinkit sign ``a_m = R^T (a - g) + b_a``, ``w_m = w + b_g`` (``../shared/CONVENTIONS.md``).

Error state, in the order of FnT Sec. 3.4:
``[dr, dv, dtheta, dp_x, dp_z, db_a, db_g, df_3, ..., df_N]`` with the right perturbation
``R = R_hat Exp(dtheta)`` (a JPL left error on ``q_GtoI``, the CPI/ICRA convention).

Camera update: the bearing of feature ``i`` in the body frame ``F_i = R^T (f_i - r)`` observed as
``(F_x/F_z, F_y/F_z)`` (ICRA eq. 2 / eq. 7).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from vinkit.errors import VinkitError
from vinkit.estimation.ekf._common import (
    ImuStep,
    Screening,
    check_covariance,
    check_imu_sample,
    fuse_bearings,
    imu_step,
    nees,
)
from vinkit.estimation.ekf.modes import ObservableModes, gravity_direction
from vinkit.geometry import GRAVITY, Exp, Log, skew
from vinkit.geometry.so3 import Array
from vinkit.sensors import ImuNoise


@dataclass
class FullState:
    """A point of the full state (truth, initial guess or estimate).

    Attributes:
        r: body position in ``W`` [m] (3,).
        v: body velocity in ``W`` [m/s] (3,).
        R: ``R_WB`` (3, 3).
        features: feature positions in ``W`` [m] (N, 3); row 0 must be the origin and, when
            ``N >= 2``, row 1 must have ``y = 0`` (FnT Sec. 3.4 frame).
        ba: accelerometer bias [m/s^2] (3,).
        bg: gyroscope bias [rad/s] (3,).
    """

    r: Array
    v: Array
    R: Array
    features: Array = field(default_factory=lambda: np.zeros((1, 3)))
    ba: Array = field(default_factory=lambda: np.zeros(3))
    bg: Array = field(default_factory=lambda: np.zeros(3))

    def copy(self) -> FullState:
        """Deep copy."""
        return FullState(*(np.array(x, dtype=float) for x in (self.r, self.v, self.R, self.features, self.ba, self.bg)))


class FullStateEkf:
    """Error-state EKF on ``[r, v, q (, p_x, p_z, A_bias, W_bias, f_3..f_N)]`` with bearing updates.

    Args:
        x0: initial estimate; its number of features fixes the state layout.
        P0: initial error-state covariance (``dim x dim``, order of the module docstring).
        noise: continuous IMU noise densities (``vinkit.sensors.ImuNoise``).
        gravity: gravity magnitude ``g`` [m/s^2]; ``g_W = [0, 0, -g]``.
        estimate_bias: include ``A_bias, W_bias`` in the state (FnT Sec. 3.4).
    """

    def __init__(
        self,
        x0: FullState,
        P0: ArrayLike,
        noise: ImuNoise,
        *,
        gravity: float = GRAVITY,
        estimate_bias: bool = False,
    ):
        x = x0.copy()
        feats = np.atleast_2d(x.features)
        if feats.shape[1] != 3 or not np.allclose(feats[0], 0.0):
            raise VinkitError("features[0] must be the origin of the global frame", source="x0.features")
        if feats.shape[0] >= 2 and abs(feats[1, 1]) > 1e-12:
            raise VinkitError("features[1] must lie in the xz plane (y = 0)", source="x0.features")
        x.features = feats
        self.x = x
        self.noise = noise
        self.g_W = np.array([0.0, 0.0, -float(gravity)])
        self.estimate_bias = estimate_bias
        self.n_features = feats.shape[0]
        n = 9
        self._p = slice(n, n + 2) if self.n_features >= 2 else slice(n, n)
        n = self._p.stop
        self._ba = slice(n, n + 3) if estimate_bias else slice(n, n)
        self._bg = slice(self._ba.stop, self._ba.stop + 3) if estimate_bias else slice(n, n)
        n = self._bg.stop
        self._f = slice(n, n + 3 * max(self.n_features - 2, 0))
        self.dim = self._f.stop
        P0 = np.asarray(P0, dtype=float)
        if P0.shape != (self.dim, self.dim):
            raise VinkitError(f"expected a {self.dim}x{self.dim} covariance, got {P0.shape}", source="P0")
        self.P = check_covariance(P0, "at initialization (P0)")
        self.t = 0.0
        self._screen = Screening("FullStateEkf")
        self.rejected = self._screen.counts

    # -- manifold operations ---------------------------------------------------------------
    def inject(self, dx: ArrayLike, x: FullState | None = None) -> FullState:
        """``x (+) dx``: a copy of ``x`` (default: the estimate) moved by the error state ``dx``."""
        dx = np.asarray(dx, dtype=float)
        y = (self.x if x is None else x).copy()
        y.r += dx[0:3]
        y.v += dx[3:6]
        y.R = y.R @ Exp(dx[6:9])
        if self.n_features >= 2:
            y.features[1, [0, 2]] += dx[self._p]
        if self.estimate_bias:
            y.ba += dx[self._ba]
            y.bg += dx[self._bg]
        if self.n_features > 2:
            y.features[2:] += dx[self._f].reshape(-1, 3)
        return y

    def error(self, truth: FullState, x: FullState | None = None) -> Array:
        """``truth (-) x``: the error state ``dx`` with ``x (+) dx == truth`` (default ``x``: estimate)."""
        x = self.x if x is None else x
        dx = np.zeros(self.dim)
        dx[0:3] = truth.r - x.r
        dx[3:6] = truth.v - x.v
        dx[6:9] = Log(x.R.T @ truth.R)
        if self.n_features >= 2:
            dx[self._p] = (truth.features[1] - x.features[1])[[0, 2]]
        if self.estimate_bias:
            dx[self._ba] = truth.ba - x.ba
            dx[self._bg] = truth.bg - x.bg
        if self.n_features > 2:
            dx[self._f] = (truth.features[2:] - x.features[2:]).ravel()
        return dx

    def nees(self, truth: FullState) -> float:
        """NEES of the estimate against ``truth`` (chi-square with ``dim`` degrees of freedom)."""
        return nees(self.error(truth), self.P)

    # -- propagation -----------------------------------------------------------------------
    def predict_state(self, s: ImuStep, x: FullState | None = None) -> FullState:
        """Mean propagation of ``x`` (default: the estimate) over one IMU interval."""
        y = (self.x if x is None else x).copy()
        acc = y.R @ s.a + self.g_W
        y.r = y.r + y.v * s.dt + 0.5 * acc * s.dt**2
        y.v = y.v + acc * s.dt
        y.R = y.R @ s.E
        return y

    def linearize(self, s: ImuStep) -> tuple[Array, Array]:
        """Error-state transition ``Phi`` (dim x dim) and noise Jacobian ``G`` (dim x 6, ``[n_g, n_a]``).

        With ``acc = R A + g`` and right perturbations: ``d acc/d theta = -R [A]x``,
        ``d acc/d b_a = -R``, ``dtheta' = E^T dtheta - J db_g``; the gyro and accelerometer
        noises enter like ``b_g`` and ``b_a``.
        """
        R, dt = self.x.R, s.dt
        dacc_dth = -R @ skew(s.a)
        Phi = np.eye(self.dim)
        Phi[0:3, 3:6] = dt * np.eye(3)
        Phi[0:3, 6:9] = 0.5 * dt**2 * dacc_dth
        Phi[3:6, 6:9] = dt * dacc_dth
        Phi[6:9, 6:9] = s.E.T
        G = np.zeros((self.dim, 6))
        G[6:9, 0:3] = -s.J
        G[0:3, 3:6] = -0.5 * dt**2 * R
        G[3:6, 3:6] = -dt * R
        if self.estimate_bias:
            Phi[0:9, self._bg] = G[0:9, 0:3]
            Phi[0:9, self._ba] = G[0:9, 3:6]
        return Phi, G

    def _process_noise(self, G: Array, dt: float) -> Array:
        sg2, sa2 = self.noise.sigma_g**2 / dt, self.noise.sigma_a**2 / dt
        Q = (G * np.repeat([sg2, sa2], 3)) @ G.T
        if self.estimate_bias:
            Q[self._ba, self._ba] += self.noise.sigma_ba**2 * dt * np.eye(3)
            Q[self._bg, self._bg] += self.noise.sigma_bg**2 * dt * np.eye(3)
        return Q

    def propagate(self, dt: float, gyro: ArrayLike, accel: ArrayLike) -> bool:
        """Propagate mean and covariance over ``dt`` [s] holding one IMU reading.

        ``gyro`` [rad/s] and ``accel`` [m/s^2] are the raw body-frame readings at the start of the
        interval. A non-finite reading or ``dt <= 0`` is skipped and counted in
        ``rejected['imu']``; returns whether the reading was used.
        """
        w, a = np.asarray(gyro, dtype=float), np.asarray(accel, dtype=float)
        if not check_imu_sample(dt, w, a):
            self._screen.skip("imu", f"IMU reading at t={self.t:.3f}s (dt={dt}, non-finite or dt<=0)")
            return False
        s = imu_step(dt, w, a, self.x.bg, self.x.ba)
        Phi, G = self.linearize(s)
        self.P = Phi @ self.P @ Phi.T + self._process_noise(G, dt)
        self.x = self.predict_state(s)
        self.t += dt
        self.P = check_covariance(self.P, f"after propagation at t={self.t:.3f}s", full=False)
        return True

    # -- camera update ---------------------------------------------------------------------
    def _feature_jacobian(self, i: int) -> Array:
        """``d f_i / d dx`` (3 x dim): which error-state entries move feature ``i``."""
        J = np.zeros((3, self.dim))
        if i == 1:
            J[0, self._p.start] = 1.0
            J[2, self._p.start + 1] = 1.0
        elif i >= 2:
            c = self._f.start + 3 * (i - 2)
            J[:, c : c + 3] = np.eye(3)
        return J

    def measurement(self, i: int, x: FullState | None = None) -> tuple[Array, Array]:
        """Body-frame feature ``F_i = R^T (f_i - r)`` and ``dF_i / d dx`` (3 x dim)."""
        x = self.x if x is None else x
        F = x.R.T @ (x.features[i] - x.r)
        H = np.zeros((3, self.dim))
        H[:, 0:3] = -x.R.T
        H[:, 6:9] = skew(F)  # Exp(-dtheta) R^T (f - r) ~= F + [F]x dtheta
        H += x.R.T @ self._feature_jacobian(i)
        return F, H

    def update(self, ids: ArrayLike, obs: ArrayLike, sigma_rad: float) -> int:
        """Fuse one camera frame: feature ids (K,) and their normalized pinhole coordinates (K, 2)
        or bearing vectors (K, 3); ``sigma_rad`` is the bearing-angle noise std [rad].

        Non-finite rows, unknown ids and features predicted behind the camera are skipped and
        counted in ``rejected``; a frame with no usable bearing counts as ``'no_features'``
        (:func:`~vinkit.estimation.ekf._common.fuse_bearings`). Returns the bearings fused.
        """
        return fuse_bearings(self, ids, obs, sigma_rad)

    def observable_modes(self) -> ObservableModes:
        """The observable modes implied by the estimate (ICRA Sec. III): ``F_i``, ``V``, roll, pitch."""
        x = self.x
        F = (x.features - x.r) @ x.R  # rows R^T (f_i - r)
        return ObservableModes(F=F, V=x.R.T @ x.v, z=gravity_direction(x.R))

    def _correct(self, dx: Array) -> None:
        """Apply an update's error-state correction (used by :func:`fuse_bearings`)."""
        self.x = self.inject(dx)


__all__ = ["FullState", "FullStateEkf"]
