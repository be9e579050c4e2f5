"""Continuous-time body trajectories with exact derivatives, and the C2 spline through real paths.

Every trajectory maps a time ``t`` [s] (relative to ``t_origin_ns``) to a :class:`TrajectoryState`:
orientation ``R_WB``, position ``p_W`` (= ``p_WB``), velocity ``v_W``, acceleration ``a_W`` (all in the
world frame W, z up), and the body angular velocity ``omega_B`` and its derivative ``omega_dot_B``
(``dR_WB/dt = R_WB [omega_B]_x``, ``../shared/CONVENTIONS.md``). Derivatives are analytic, so the
simulated IMU (``w = omega_B``, ``a_m = R_WB^T (a_W - g_W)``) is exact at any time and any rate.

Orientations are built as products of exponentials ``R(t) = R_0 prod_j Exp(lambda_j(t) d_j)`` with
constant vectors ``d_j`` (cumulative B-splines on SO(3), Euler-angle sequences). For such products
the body rates follow from the recursion (differentiate ``R_{j+1} = R_j A_j``, ``A_j = Exp(lambda_j d_j)``)::

    omega_{j+1}     = A_j^T omega_j + lambda_dot_j d_j
    omega_dot_{j+1} = A_j^T omega_dot_j + lambda_ddot_j d_j + lambda_dot_j omega_{j+1} x d_j

(Sommer et al., "Efficient derivative computation for cumulative B-splines on Lie groups", CVPR 2020).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation, Slerp

from vinkit.errors import VinkitError
from vinkit.geometry import GRAVITY, gravity_vector
from vinkit.geometry.so3 import Array


@dataclass
class TrajectoryState:
    """True body state at ``N`` times (all arrays have leading dimension ``N``).

    Attributes:
        t: (N,) times [s].
        R_WB: (N, 3, 3) body-to-world rotations.
        p_W: (N, 3) body (IMU) position in W [m].
        v_W: (N, 3) velocity in W [m/s].
        a_W: (N, 3) acceleration in W [m/s^2] (gravity not included).
        omega_B: (N, 3) body angular velocity [rad/s].
        omega_dot_B: (N, 3) body angular acceleration [rad/s^2].
    """

    t: Array
    R_WB: Array
    p_W: Array
    v_W: Array
    a_W: Array
    omega_B: Array
    omega_dot_B: Array

    def __len__(self) -> int:
        return len(self.t)

    def specific_force_B(self, gravity: float = GRAVITY) -> Array:
        """Specific force ``R_WB^T (a_W - g_W)`` [m/s^2] with ``g_W = [0, 0, -gravity]``."""
        f_W = self.a_W - gravity_vector(gravity)
        return np.einsum("nji,nj->ni", self.R_WB, f_W)


class Trajectory(ABC):
    """A body trajectory defined on ``[t_start, t_end]`` (seconds relative to ``t_origin_ns``)."""

    t_start: float
    t_end: float
    t_origin_ns: int = 0

    @property
    def duration(self) -> float:
        """``t_end - t_start`` [s]."""
        return self.t_end - self.t_start

    def state(self, t: float | ArrayLike) -> TrajectoryState:
        """True state at time(s) ``t`` [s]; raises :class:`VinkitError` outside ``[t_start, t_end]``."""
        tq = np.atleast_1d(np.asarray(t, dtype=float))
        if tq.ndim != 1:
            raise VinkitError(f"expected a scalar or (N,) array of times, got shape {tq.shape}", source="t")
        tol = 1e-9 * max(1.0, abs(self.t_end))
        if tq.size and (not np.all(np.isfinite(tq)) or tq.min() < self.t_start - tol
                        or tq.max() > self.t_end + tol):
            raise VinkitError(
                f"times must lie in [{self.t_start}, {self.t_end}] s, got [{tq.min()}, {tq.max()}]",
                source="t",
            )
        return self._state(np.clip(tq, self.t_start, self.t_end))

    def sample_times(self, rate_hz: float) -> Array:
        """Times ``t_start + k / rate_hz`` within ``[t_start, t_end]`` [s]."""
        rate = check_positive(rate_hz, "rate_hz")
        n = int(np.floor(self.duration * rate + 1e-9)) + 1
        return self.t_start + np.arange(n) / rate

    @abstractmethod
    def _state(self, t: Array) -> TrajectoryState:
        """State at valid times ``t`` (already checked)."""


def check_positive(value: float, name: str) -> float:
    """``value`` as float if finite and > 0, else :class:`VinkitError` naming the argument."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise VinkitError(f"expected a positive number, got {value!r}", source=name) from None
    if not np.isfinite(v) or v <= 0.0:
        raise VinkitError(f"expected a positive finite number, got {value!r}", source=name)
    return v


def exp_chain(
    R0: Array, lam: Array, dlam: Array, ddlam: Array, d: Array
) -> tuple[Array, Array, Array]:
    """``R = R0 prod_j Exp(lam_j d_j)`` and its body rates (module docstring recursion).

    Args:
        R0: (N, 3, 3) constant left factors.
        lam, dlam, ddlam: (N, J) scalar functions and their first/second time derivatives.
        d: (N, J, 3) constant vectors (rotation axes times angle scale).

    Returns:
        ``(R (N,3,3), omega_B (N,3), omega_dot_B (N,3))``.
    """
    n, n_factors = lam.shape
    R = R0
    w = np.zeros((n, 3))
    wd = np.zeros((n, 3))
    for j in range(n_factors):
        dj = d[:, j]
        A = Rotation.from_rotvec(lam[:, j, None] * dj).as_matrix()
        R = R @ A
        w = np.einsum("nji,nj->ni", A, w) + dlam[:, j, None] * dj
        wd = (np.einsum("nji,nj->ni", A, wd) + ddlam[:, j, None] * dj
              + dlam[:, j, None] * np.cross(w, dj))
    return R, w, wd


# Uniform cubic B-spline: basis row vector [B0..B3](u) = [1, u, u^2, u^3] @ _M.
_M = np.array([[1.0, 4.0, 1.0, 0.0], [-3.0, 0.0, 3.0, 0.0], [3.0, -6.0, 3.0, 0.0], [-1.0, 3.0, -3.0, 1.0]]) / 6.0


def _basis(u: Array) -> tuple[Array, Array, Array]:
    """Uniform cubic B-spline basis (N, 4) and its first and second derivatives in ``u``."""
    one, zero = np.ones_like(u), np.zeros_like(u)
    U = np.stack([one, u, u * u, u * u * u], axis=1)
    dU = np.stack([zero, one, 2.0 * u, 3.0 * u * u], axis=1)
    ddU = np.stack([zero, zero, 2.0 * one, 6.0 * u], axis=1)
    return U @ _M, dU @ _M, ddU @ _M


class SplineTrajectory(Trajectory):
    """C2 uniform cubic B-spline on SO(3) x R^3 (cumulative form on SO(3)).

    Control point ``j`` (rotation ``C_j``, position ``c_j``) sits at time ``(j - 1) * knot_dt``; the
    segment ``i`` covers ``[i, i + 1) * knot_dt`` and uses control points ``i..i+3``::

        p(t) = sum_k B_k(u) c_{i+k},
        R(t) = C_i prod_{j=1..3} Exp(Btilde_j(u) Log(C_{i+j-1}^T C_{i+j})),  Btilde_j = sum_{k>=j} B_k

    so position, velocity, acceleration and the body rates (:func:`exp_chain`) are analytic and
    continuous (C2) everywhere. Use :meth:`fit` / :meth:`from_file` to build one through real poses.
    """

    def __init__(self, knot_dt: float, ctrl_R: ArrayLike, ctrl_p: ArrayLike,
                 t_end: float | None = None, t_origin_ns: int = 0):
        self.knot_dt = check_positive(knot_dt, "knot_dt")
        self.ctrl_R = np.asarray(ctrl_R, dtype=float)
        self.ctrl_p = np.asarray(ctrl_p, dtype=float)
        m = len(self.ctrl_p)
        if m < 4 or self.ctrl_R.shape != (m, 3, 3) or self.ctrl_p.shape != (m, 3):
            raise VinkitError(
                f"need >= 4 control points with shapes (M,3,3) and (M,3), got {self.ctrl_R.shape} "
                f"and {self.ctrl_p.shape}", source="ctrl_R/ctrl_p")
        self._incr = Rotation.from_matrix(
            np.einsum("nji,njk->nik", self.ctrl_R[:-1], self.ctrl_R[1:])).as_rotvec()
        valid_end = (m - 3) * self.knot_dt
        if t_end is not None and not 0.0 < t_end <= valid_end + 1e-9:
            raise VinkitError(f"must lie in (0, {valid_end}] s for {m} control points", source="t_end")
        self.t_start = 0.0
        self.t_end = valid_end if t_end is None else float(t_end)
        self.t_origin_ns = int(t_origin_ns)

    def _segment(self, t: Array) -> tuple[Array, Array]:
        s = t / self.knot_dt
        i = np.clip(np.floor(s).astype(int), 0, len(self.ctrl_p) - 4)
        return i, s - i

    def _state(self, t: Array) -> TrajectoryState:
        i, u = self._segment(t)
        B, dB, ddB = _basis(u)
        idx = i[:, None] + np.arange(4)
        c = self.ctrl_p[idx]  # (N, 4, 3)
        h = self.knot_dt
        p = np.einsum("nk,nkd->nd", B, c)
        v = np.einsum("nk,nkd->nd", dB, c) / h
        a = np.einsum("nk,nkd->nd", ddB, c) / h**2
        # Cumulative basis Btilde_1..3 = reversed cumulative sums of B_1..B_3.
        lam = np.cumsum(B[:, :0:-1], axis=1)[:, ::-1]
        dlam = np.cumsum(dB[:, :0:-1], axis=1)[:, ::-1] / h
        ddlam = np.cumsum(ddB[:, :0:-1], axis=1)[:, ::-1] / h**2
        d = self._incr[idx[:, :3]]
        R, w, wd = exp_chain(self.ctrl_R[i], lam, dlam, ddlam, d)
        return TrajectoryState(t, R, p, v, a, w, wd)

    @classmethod
    def fit(cls, t: ArrayLike, R: ArrayLike, p: ArrayLike, knot_dt: float = 0.1,
            duration: float | None = None, t_origin_ns: int = 0,
            smoothing: float = 1e-6, rotation_iterations: int = 5) -> SplineTrajectory:
        """Fit a spline through timed poses ``(t [s], R_WB (N,3,3), p_WB (N,3))``.

        Rotation control points start as the poses interpolated (slerp) at the control times and
        are refined (``rotation_iterations`` fixed-point passes) until the spline passes through
        those poses at the knots; position control points solve the linear least-squares fit to all
        samples, with a small penalty ``smoothing * |second differences|^2`` that keeps control
        points over gaps determined.
        The spline's time 0 is the data time ``t[0] + knot_dt`` (the first control point needs a
        neighbour on each side); ``t_origin_ns`` is the absolute time of the data's ``t = 0``.

        Raises:
            VinkitError: fewer than 4 poses, unsorted times, or a span shorter than ``3 * knot_dt``
                (+ ``duration``).
        """
        h = check_positive(knot_dt, "knot_dt")
        t = np.asarray(t, dtype=float)
        R = np.asarray(R, dtype=float)
        p = np.asarray(p, dtype=float)
        if len(t) < 4:
            raise VinkitError(f"a trajectory needs at least 4 poses, got {len(t)}", source="poses")
        if np.any(np.diff(t) <= 0):
            raise VinkitError("pose times must be strictly increasing", source="poses")
        t0 = t[0]
        span = t[-1] - t0
        if duration is not None:
            duration = check_positive(duration, "duration")
            if duration + 3 * h > span + 1e-9:
                raise VinkitError(
                    f"{duration} s requested but the poses span {span:.3f} s (need duration + "
                    f"3 * knot_dt = {duration + 3 * h:.3f} s)", source="duration")
            span = duration + 3 * h
        m = int(np.floor(span / h + 1e-9)) + 1
        if m < 4:
            raise VinkitError(f"poses span {span:.3f} s, need at least 3 * knot_dt = {3 * h} s",
                              source="poses")
        s = t0 + h * np.arange(m)
        target = Slerp(t, Rotation.from_matrix(R))(s).as_matrix()
        inside = t <= s[-1] + 1e-9  # samples past the last control point would be extrapolated
        ctrl_p = _fit_positions(t[inside] - t0 - h, p[inside], m, h, smoothing)
        origin = int(t_origin_ns + round((t0 + h) * 1e9))
        spline = cls(h, target, ctrl_p, t_end=duration, t_origin_ns=origin)
        # Fixed-point interpolation: C_j <- C_j Exp(Log(R(s_j)^T R_data(s_j))). The curve at a knot
        # is a (1, 4, 1)/6-like blend of neighbouring control points, so the iteration contracts;
        # each pass divides the knot error by about 2.
        for _ in range(rotation_iterations):
            R_knot = spline._state(s - t0 - h).R_WB
            err = Rotation.from_matrix(np.einsum("nji,njk->nik", R_knot, target)).as_rotvec()
            ctrl_R = spline.ctrl_R @ Rotation.from_rotvec(err).as_matrix()
            spline = cls(h, ctrl_R, ctrl_p, t_end=duration, t_origin_ns=origin)
        return spline

    @classmethod
    def from_file(cls, path: str | Path, knot_dt: float = 0.1, duration: float | None = None,
                  t_offset: float = 0.0) -> SplineTrajectory:
        """Spline through a TUM-like file ``t tx ty tz qx qy qz qw [...]`` (body-to-world).

        ``t_offset`` [s] skips the beginning of the file; ``duration`` [s] limits the span.
        """
        from vinkit.datasets import read_tum

        path = Path(path)
        if not path.is_file():
            raise VinkitError("trajectory file not found (expected t tx ty tz qx qy qz qw lines)",
                              source=path)
        traj = read_tum(path, min_poses=4)
        keep = traj.t >= traj.t[0] + float(t_offset)
        t_abs = traj.t[keep]
        if len(t_abs) < 4:
            raise VinkitError(f"fewer than 4 poses after t_offset={t_offset} s", source=path)
        t_origin_ns = int(round(t_abs[0] * 1e6)) * 1000  # microsecond-exact absolute origin
        try:
            return cls.fit(t_abs - t_origin_ns * 1e-9, traj.R[keep], traj.p[keep], knot_dt, duration,
                           t_origin_ns=t_origin_ns)
        except VinkitError as exc:
            raise VinkitError(str(exc), source=path) from None


def _fit_positions(t: Array, p: Array, m: int, h: float, smoothing: float) -> Array:
    """Least-squares control points of a uniform cubic B-spline (control ``j`` at ``(j-1) h``)."""
    from scipy.sparse import csr_matrix, diags
    from scipy.sparse.linalg import spsolve

    s = t / h
    i = np.clip(np.floor(s).astype(int), 0, m - 4)
    B, _, _ = _basis(s - i)
    rows = np.repeat(np.arange(len(t)), 4)
    A = csr_matrix((B.ravel(), (rows, (i[:, None] + np.arange(4)).ravel())), shape=(len(t), m))
    D2 = diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(m - 2, m))
    N = (A.T @ A + smoothing * (D2.T @ D2)).tocsc()
    return np.column_stack([spsolve(N, A.T @ p[:, k]) for k in range(3)])
