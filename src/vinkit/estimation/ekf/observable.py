"""EKF on the observable modes ``S = [F, V, m_1, m_2]`` (ICRA 2011 Sec. V, eq. 6, 17-19, App. A).

Continuous model (ICRA eq. 6 with eq. 18, body = camera frame):
``dF/dt = -w x F - V``, ``dV/dt = -w x V + A + A_g``, ``A_g = -g z(m_1, m_2)``, where ``z`` is
the world up axis in the body frame recovered from ``m_1, m_2`` with zero yaw (eq. 19, App. A;
:mod:`vinkit.estimation.ekf.modes`). Observation: ``(F_x/F_z, F_y/F_z)`` (eq. 7).

Discretization (the same scheme as :class:`~vinkit.estimation.ekf.full.FullStateEkf`, so the two
filters differ only by their state): over ``[t_k, t_k + dt]`` with the reading held,
``E = Exp(w dt)`` and ``b = A - g z_k``:

* ``V' = E^T (V + b dt)``, ``F_i' = E^T (F_i - V dt - b dt^2 / 2)``,
* ``z' = E^T z`` (the exact flow of eq. 18 for a constant rate), ``s' = chart(z')``.

Singularities of ``m_1, m_2`` (``m_1`` at zero pitch, ``m_2`` at zero roll, both at level attitude
where ``q_x^2 + q_y^2 -> 0``): with ``chart="auto"`` (default) the filter keeps ``[m_1, m_2]``
while ``min(|z_1|, |z_2|) >= m_enter`` and, once it drops below ``m_leave``, carries the same
gravity direction in stereographic coordinates (from the pole farther from ``z``), moving mean and
covariance exactly with the chart Jacobian; it returns to ``[m_1, m_2]`` when the margin is back
above ``m_enter``. Every chart change is counted in ``chart_switches``. ``modes()`` always reports
``m_1, m_2`` from eq. 17 (``+-inf`` exactly on the singular set). With ``chart="m"`` the filter is
the paper's literal one and raises :class:`~vinkit.errors.DegenerateProblemError` when the margin
falls below ``m_leave``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.estimation.ekf._common import (
    ImuStep,
    Screening,
    check_covariance,
    check_imu_sample,
    fuse_bearings,
    imu_step,
    nees,
)
from vinkit.estimation.ekf.modes import (
    M_CHART,
    NORTH_CHART,
    SOUTH_CHART,
    Chart,
    ObservableModes,
)
from vinkit.geometry import GRAVITY, skew
from vinkit.geometry.so3 import Array
from vinkit.sensors import ImuNoise


class ObservableModeEkf:
    """EKF on ``S = [F_1 .. F_N, V, m_1, m_2]`` (ICRA Sec. V) with bearing updates (eq. 7).

    Args:
        modes0: initial estimate (``F`` (N, 3) features in the body frame [m], ``V`` [m/s] body
            velocity, ``z`` unit up axis in the body frame).
        P0: initial covariance of ``[F_1..F_N, V, m_1, m_2]`` ((3N + 5) square). If the initial
            chart is not ``"m"`` (``chart="auto"`` near a singularity), ``P0`` is still given in
            ``[m_1, m_2]`` when finite; pass ``P0_chart`` to give it in another chart.
        noise: continuous IMU noise densities.
        gravity: gravity magnitude [m/s^2].
        chart: ``"auto"`` or ``"m"`` (see the module docstring).
        m_leave, m_enter: hysteresis margins on ``min(|z_1|, |z_2|)``.
        P0_chart: chart name (``"m"``, ``"south"``, ``"north"``) the last two rows/columns of
            ``P0`` refer to (default ``"m"``); a start on that chart's singular set raises
            :class:`~vinkit.errors.DegenerateProblemError` (e.g. level attitude needs ``"south"``).
    """

    def __init__(
        self,
        modes0: ObservableModes,
        P0: ArrayLike,
        noise: ImuNoise,
        *,
        gravity: float = GRAVITY,
        chart: str = "auto",
        m_leave: float = 0.02,
        m_enter: float = 0.05,
        P0_chart: str = "m",
    ):
        if chart not in ("auto", "m"):
            raise VinkitError(f"chart must be 'auto' or 'm', got {chart!r}", source="chart")
        self.F = np.atleast_2d(np.asarray(modes0.F, dtype=float)).copy()
        self.V = np.asarray(modes0.V, dtype=float).copy()
        z = np.asarray(modes0.z, dtype=float)
        z = z / np.linalg.norm(z)
        self.n_features = self.F.shape[0]
        self.dim = 3 * self.n_features + 5
        self._v = slice(3 * self.n_features, 3 * self.n_features + 3)
        self._s = slice(self.dim - 2, self.dim)
        self.noise = noise
        self.g = float(gravity)
        self.policy = chart
        self.m_leave, self.m_enter = m_leave, m_enter
        P0 = np.asarray(P0, dtype=float)
        if P0.shape != (self.dim, self.dim):
            raise VinkitError(f"expected a {self.dim}x{self.dim} covariance, got {P0.shape}", source="P0")
        if P0_chart not in ("m", "south", "north"):
            raise VinkitError(f"P0_chart must be 'm', 'south' or 'north', got {P0_chart!r}", source="P0_chart")
        self.chart = Chart(P0_chart)
        self.s, _ = self.chart.from_z(z)
        self.P = check_covariance(P0, "at initialization (P0)")
        self.t = 0.0
        self.chart_switches = 0
        self._screen = Screening("ObservableModeEkf")
        self.rejected = self._screen.counts
        self._select_chart()
        self.chart_switches = 0

    # -- charts ----------------------------------------------------------------------------
    @property
    def z(self) -> Array:
        """Current up axis in the body frame (unit)."""
        return self.chart.to_z(self.s)[0]

    def _change_chart(self, new: Chart) -> None:
        """Re-express the attitude coordinates (mean exactly, covariance to first order)."""
        z, dz_ds = self.chart.to_z(self.s)
        s_new, ds_dz = new.from_z(z)
        T = np.eye(self.dim)
        T[self._s, self._s] = ds_dz @ dz_ds
        self.P = T @ self.P @ T.T
        self.s, self.chart = s_new, new
        self.chart_switches += 1

    def _select_chart(self) -> None:
        z = self.z
        margin = M_CHART.conditioning(z)
        if self.chart.name == "m":
            if margin >= self.m_leave:
                return
            if self.policy == "m":
                raise DegenerateProblemError(
                    f"m_1, m_2 (ICRA eq. 17) are ill conditioned at t={self.t:.3f}s "
                    f"(min(|z_1|, |z_2|) = {margin:.2e}, roll/pitch near zero); use chart='auto'"
                )
            self._change_chart(SOUTH_CHART if z[2] >= 0.0 else NORTH_CHART)
        elif margin >= self.m_enter:
            self._change_chart(M_CHART)
        elif self.chart.conditioning(z) < 0.5:
            self._change_chart(NORTH_CHART if self.chart == SOUTH_CHART else SOUTH_CHART)

    # -- manifold operations ---------------------------------------------------------------
    def inject(self, dx: ArrayLike) -> None:
        """Add the error state ``dx`` (order ``[dF_1..dF_N, dV, ds]``) to the estimate."""
        dx = np.asarray(dx, dtype=float)
        self.F = self.F + dx[: 3 * self.n_features].reshape(-1, 3)
        self.V = self.V + dx[self._v]
        self.s = self.s + dx[self._s]

    def error(self, truth: ObservableModes) -> Array:
        """``truth - estimate`` in the current chart (order ``[dF_1..dF_N, dV, ds]``)."""
        s_true, _ = self.chart.from_z(np.asarray(truth.z, dtype=float))
        return np.concatenate(
            [(np.atleast_2d(truth.F) - self.F).ravel(), np.asarray(truth.V) - self.V, s_true - self.s]
        )

    def nees(self, truth: ObservableModes) -> float:
        """NEES against ``truth`` (chi-square with ``3N + 5`` degrees of freedom)."""
        return nees(self.error(truth), self.P)

    def modes(self) -> Array:
        """``[m_1, m_2]`` of the estimate (ICRA eq. 17; ``+-inf`` on the singular set)."""
        if self.chart.name == "m":
            return self.s.copy()
        X = NORTH_CHART.from_z(self.z)[0]
        with np.errstate(divide="ignore"):
            return np.array([-1.0 / X[0], 1.0 / X[1]])

    def observable_modes(self) -> ObservableModes:
        """The estimate as :class:`ObservableModes` (same interface as the full-state EKF)."""
        return ObservableModes(F=self.F.copy(), V=self.V.copy(), z=self.z)

    # -- propagation -----------------------------------------------------------------------
    def _step(self, st: ImuStep) -> tuple[Array, Array, Array, Array, Array]:
        """Propagated ``(F', V', s')`` and the Jacobians ``(Phi, G)`` of one IMU interval.

        ``b = A - g z``, ``d b/d s = -g dz/ds``, ``d b/d n_a = -I``; the gyro noise ``n_g`` turns
        every ``E^T x`` into ``E^T x - [E^T x]x J n_g``.
        """
        dt, Et = st.dt, st.E.T
        z, dz_ds = self.chart.to_z(self.s)
        b = st.a - self.g * z
        V1 = Et @ (self.V + b * dt)
        F1 = (self.F - self.V * dt - 0.5 * b * dt**2) @ st.E  # rows E^T (...)
        z1 = Et @ z
        s1, ds1_dz1 = self.chart.from_z(z1)
        Et_db_ds = -self.g * (Et @ dz_ds)
        Phi = np.zeros((self.dim, self.dim))
        G = np.zeros((self.dim, 6))
        v, s = self._v, self._s
        Phi[v, v] = Et
        Phi[v, s] = dt * Et_db_ds
        G[v, 0:3] = -skew(V1) @ st.J
        G[v, 3:6] = -dt * Et
        for i in range(self.n_features):
            f = slice(3 * i, 3 * i + 3)
            Phi[f, f] = Et
            Phi[f, v] = -dt * Et
            Phi[f, s] = -0.5 * dt**2 * Et_db_ds
            G[f, 0:3] = -skew(F1[i]) @ st.J
            G[f, 3:6] = 0.5 * dt**2 * Et
        Phi[s, s] = ds1_dz1 @ Et @ dz_ds
        G[s, 0:3] = -ds1_dz1 @ skew(z1) @ st.J
        return F1, V1, s1, Phi, G

    def predict(self, st: ImuStep) -> tuple[Array, Array, Array]:
        """Propagated ``(F', V', s')`` over one IMU interval (in the current chart)."""
        return self._step(st)[:3]

    def linearize(self, st: ImuStep) -> tuple[Array, Array]:
        """Transition ``Phi`` (dim x dim) and noise Jacobian ``G`` (dim x 6, ``[n_g, n_a]``)."""
        return self._step(st)[3:]

    def propagate(self, dt: float, gyro: ArrayLike, accel: ArrayLike) -> bool:
        """Propagate over ``dt`` [s] holding one raw IMU reading (unbiased model, ICRA Sec. II).

        Non-finite readings or ``dt <= 0`` are skipped and counted in ``rejected['imu']``.
        """
        w, a = np.asarray(gyro, dtype=float), np.asarray(accel, dtype=float)
        if not check_imu_sample(dt, w, a):
            self._screen.skip("imu", f"IMU reading at t={self.t:.3f}s (dt={dt}, non-finite or dt<=0)")
            return False
        st = imu_step(dt, w, a)
        self.F, self.V, self.s, Phi, G = self._step(st)
        Q = (G * self._noise_diag(dt)) @ G.T
        self.P = check_covariance(Phi @ self.P @ Phi.T + Q, f"after propagation at t={self.t + dt:.3f}s", full=False)
        self.t += dt
        self._select_chart()
        return True

    def _noise_diag(self, dt: float) -> Array:
        """Per-step variances of ``[n_g, n_a]`` (``sigma^2 / dt``)."""
        return np.repeat([self.noise.sigma_g**2 / dt, self.noise.sigma_a**2 / dt], 3)

    # -- camera update ---------------------------------------------------------------------
    def measurement(self, i: int) -> tuple[Array, Array]:
        """Feature ``F_i`` in the body frame and ``dF_i/d dx`` (3 x dim)."""
        H = np.zeros((3, self.dim))
        H[:, 3 * i : 3 * i + 3] = np.eye(3)
        return self.F[i].copy(), H

    def update(self, ids: ArrayLike, obs: ArrayLike, sigma_rad: float) -> int:
        """Fuse one camera frame (see :meth:`FullStateEkf.update`); returns the bearings used."""
        return fuse_bearings(self, ids, obs, sigma_rad)

    def _correct(self, dx: Array) -> None:
        """Apply an update's correction, then re-check the chart (used by :func:`fuse_bearings`)."""
        self.inject(dx)
        self._select_chart()


__all__ = ["ObservableModeEkf"]
