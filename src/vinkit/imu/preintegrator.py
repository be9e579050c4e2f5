"""Preintegration front end: input checks, window segmentation, results with bias correction.

Sampling models (``sampling=``):

* ``"hold"`` (CPI Sec. 4.2.1, the default): every sample ``(t_i, w_i, a_i)`` is held constant
  until the next sample ``t_{i+1}``. For a window ``[t0, t1]`` that does not start on a sample
  (camera time between two IMU samples), the first, partial interval ``[t0, t_{i+1}]`` uses the
  measurement **linearly interpolated** at ``t0`` between samples ``i`` and ``i+1``; the last,
  partial interval ``[t_m, t1]`` holds sample ``m`` (the last one at or before ``t1``), as any
  other interval does.
* ``"linear"``: the measurements are the samples of a signal that is linear between them (point
  samples, as a simulator or an IMU that reports instantaneous values gives), and each interval
  holds that signal's value at its **midpoint** (for a full interval the mean of its two samples).
  Holding the start sample of an interval is then an error of order ``dt`` (the signal is read
  ``dt/2`` early); the midpoint makes it second order. OpenVINS integrates between the two
  samples of each interval in the same spirit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from vinkit.errors import VinkitError
from vinkit.geometry import Exp, Log, gravity_vector, is_rotation
from vinkit.imu.kernel import C_COLS, MODEL_IDS, integrate_segments, new_state, new_workspace, step
from vinkit.imu.layout import HAL, HBE, JAL, JBE, JQ, OAL, OBE, PB, RK
from vinkit.sensors import EUROC_IMU_NOISE, ImuNoise

#: Bias changes below which the first-order correction (eq. 55-57) is used; beyond them
#: :meth:`PreintegratedImu.needs_reintegration` asks for re-integration. At 0.01 rad/s the
#: neglected second-order rotation term over a 0.5 s window is ~|db_g|^2 dT^2 / 2 = 1e-5 rad;
#: ``alpha``/``beta`` are linear in ``b_a`` so its threshold only guards the covariance.
REINTEGRATE_BG = 0.01
REINTEGRATE_BA = 0.1
#: Model 2 also linearizes in the start orientation (eq. 87-88): change of ``R_lin`` [rad].
REINTEGRATE_THETA = 0.05

_ZERO3 = (0.0, 0.0, 0.0)
#: Workspace slots copied out by :meth:`Preintegrator.result`, in its unpacking order.
_RESULT_SLOTS = np.array([RK, JQ, JAL, JBE, HAL, HBE, OAL, OBE])


def _vector3(value: ArrayLike, name: str) -> np.ndarray:
    v = np.array(value, dtype=float)  # a copy: the caller's array may change later
    # One sum is the fast check; only a non-finite sum (or overflow) looks at the elements.
    if v.shape != (3,) or not (math.isfinite(v.sum()) or np.isfinite(v).all()):
        raise VinkitError(f"{name} must be 3 finite numbers, got {np.asarray(value).tolist()!r}")
    return v


def _rotation(value: ArrayLike | None, name: str) -> np.ndarray:
    if value is None:
        return np.eye(3)
    R = np.asarray(value, dtype=float)
    if not is_rotation(R):
        raise VinkitError(f"{name} must be a 3x3 rotation matrix (R_WB of body k), got {R.tolist()!r}")
    return R


def _first_nonfinite(*arrays: np.ndarray) -> int | None:
    """Row of the first NaN/inf value in any of the equally long ``arrays``, or None.

    One sum per array is the fast path (a per-row ``isfinite(...).all(1)`` costs ~25 ns per row);
    only a non-finite sum (a bad value, or an overflow of finite ones) takes the row scan.
    """
    if all(math.isfinite(a.sum()) for a in arrays):
        return None
    ok = np.ones(arrays[0].shape[0], dtype=bool)
    for a in arrays:
        ok &= np.isfinite(a).reshape(a.shape[0], -1).all(1)
    return None if ok.all() else int(np.flatnonzero(~ok)[0])


def _check_model(model: str) -> int:
    if model not in MODEL_IDS:
        raise VinkitError(f"model must be one of {sorted(MODEL_IDS)}, got {model!r}")
    return MODEL_IDS[model]


@dataclass(frozen=True)
class PreintegratedImu:
    """Preintegrated IMU measurement over ``[t_k, t_k+1]`` (CPI eq. 53-54, 79-80).

    Attributes:
        model: ``"cpi1"``, ``"cpi2"`` or ``"discrete"``.
        dt: window length ``Delta T`` [s].
        dR: ``R_{k,k+1}`` (maps frame k+1 to frame k) at the linearization biases.
        alpha, beta: position-/velocity-like preintegrals in frame k [m, m/s]. For ``cpi1`` and
            ``discrete`` they exclude gravity (eq. 53-54); for ``cpi2`` they are ``Delta p`` and
            ``Delta v`` with gravity inside (eq. 79-80).
        cov: 15x15 covariance of ``[dtheta, db_g, dbeta, db_a, dalpha]`` (eq. 64, 68-70, 95-97);
            ``dtheta`` is the right perturbation ``dR_true = dR Exp(dtheta)``.
        J_q: gyro-bias Jacobian of eq. 75 with the paper's sign:
            ``dR(b_g) ~= dR Exp(-J_q (b_g - bg_lin))``.
        J_alpha, J_beta, H_alpha, H_beta: ``d alpha/d b_g``, ``d beta/d b_g``, ``d alpha/d b_a``,
            ``d beta/d b_a`` (eq. 73-74, 100-101).
        O_alpha, O_beta: (``cpi2`` only, else None) ``d Delta p / d dtheta_k``,
            ``d Delta v / d dtheta_k`` for ``R_WB_k = R_lin Exp(dtheta_k)`` (eq. 102).
        bg_lin, ba_lin: linearization biases [rad/s, m/s^2].
        R_lin: linearization orientation ``R_WB`` at ``t_k`` (used by ``cpi2`` only).
        gravity: gravity magnitude [m/s^2], ``g_W = [0, 0, -gravity]``.
        noise: the IMU noise densities used for ``cov``.
    """

    model: str
    dt: float
    dR: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    cov: np.ndarray
    J_q: np.ndarray
    J_alpha: np.ndarray
    J_beta: np.ndarray
    H_alpha: np.ndarray
    H_beta: np.ndarray
    O_alpha: np.ndarray | None
    O_beta: np.ndarray | None
    bg_lin: np.ndarray
    ba_lin: np.ndarray
    R_lin: np.ndarray
    gravity: float
    noise: ImuNoise
    segments: tuple[np.ndarray, np.ndarray, np.ndarray] = field(repr=False, compare=False)
    """Held samples ``(dts (M,), gyro (M,3), accel (M,3))`` kept for re-integration."""

    def corrected(
        self, bg: ArrayLike, ba: ArrayLike, R_WB: ArrayLike | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(dR, alpha, beta)`` corrected to first order for new biases (eq. 55-57, 87-88).

        For ``cpi2`` pass ``R_WB`` (body k to world) to include the orientation correction
        ``O Log(R_lin^T R_WB)``; it is ignored by the other models.
        """
        dbg = _vector3(bg, "bg") - self.bg_lin
        dba = _vector3(ba, "ba") - self.ba_lin
        dR = self.dR @ Exp(-self.J_q @ dbg)
        alpha = self.alpha + self.J_alpha @ dbg + self.H_alpha @ dba
        beta = self.beta + self.J_beta @ dbg + self.H_beta @ dba
        if self.O_alpha is not None and R_WB is not None:
            dth = Log(self.R_lin.T @ _rotation(R_WB, "R_WB"))
            alpha = alpha + self.O_alpha @ dth
            beta = beta + self.O_beta @ dth
        return dR, alpha, beta

    def needs_reintegration(
        self, bg: ArrayLike, ba: ArrayLike, R_WB: ArrayLike | None = None
    ) -> bool:
        """True when the first-order correction is no longer trusted.

        Thresholds (module constants): ``|b_g - bg_lin| > REINTEGRATE_BG`` (0.01 rad/s),
        ``|b_a - ba_lin| > REINTEGRATE_BA`` (0.1 m/s^2), and for ``cpi2`` with ``R_WB`` given,
        ``|Log(R_lin^T R_WB)| > REINTEGRATE_THETA`` (0.05 rad).
        """
        R = None if self.model != "cpi2" or R_WB is None else _rotation(R_WB, "R_WB")
        return self.exceeds_linearization(_vector3(bg, "bg"), _vector3(ba, "ba"), R)

    def exceeds_linearization(self, bg: np.ndarray, ba: np.ndarray, R_WB: np.ndarray | None) -> bool:
        """:meth:`needs_reintegration` without the input checks (for an estimator's inner loop that
        passes float 3-vectors and a rotation it maintains itself)."""
        if math.dist(bg, self.bg_lin) > REINTEGRATE_BG or math.dist(ba, self.ba_lin) > REINTEGRATE_BA:
            return True
        if self.model == "cpi2" and R_WB is not None:
            return bool(np.linalg.norm(Log(self.R_lin.T @ R_WB)) > REINTEGRATE_THETA)
        return False

    def reintegrated(
        self, bg: ArrayLike, ba: ArrayLike, R_lin: ArrayLike | None = None
    ) -> PreintegratedImu:
        """The same samples integrated again about new biases (and, for ``cpi2``, orientation)."""
        integ = Preintegrator(
            self.model, bg, ba, self.noise, self.R_lin if R_lin is None else R_lin, self.gravity
        )
        integ.integrate_batch(*self.segments)
        return integ.result()


class Preintegrator:
    """Incremental preintegration: feed held samples one by one (or in batches), read the result.

    Args:
        model: ``"cpi1"`` (Model 1, eq. 58-76), ``"cpi2"`` (Model 2, eq. 77-103) or
            ``"discrete"`` (Forster et al., as GTSAM's ``PreintegratedImuMeasurementsManifold``).
        bg, ba: linearization biases ``b_g*`` [rad/s], ``b_a*`` [m/s^2].
        noise: continuous IMU noise densities.
        R_lin: ``cpi2`` only: linearization orientation ``R_WB`` of body k (default identity).
        gravity: gravity magnitude [m/s^2]: inside the integrals for ``cpi2``; for all models it
            is the default of :func:`vinkit.imu.imu_residual` (``pim.gravity``).
    """

    def __init__(
        self,
        model: str = "cpi1",
        bg: ArrayLike = _ZERO3,
        ba: ArrayLike = _ZERO3,
        noise: ImuNoise = EUROC_IMU_NOISE,
        R_lin: ArrayLike | None = None,
        gravity: float = 9.81,
    ):
        self._model_id = _check_model(model)
        self.model = model
        self.bg = _vector3(bg, "bg")
        self.ba = _vector3(ba, "ba")
        if not isinstance(noise, ImuNoise):
            raise VinkitError(f"noise must be a vinkit.sensors.ImuNoise, got {type(noise).__name__}")
        self.noise = noise
        self.R_lin = _rotation(R_lin, "R_lin")
        if not math.isfinite(gravity) or gravity < 0.0:
            raise VinkitError(f"gravity must be a finite magnitude >= 0 [m/s^2], got {gravity!r}")
        self.gravity = float(gravity)
        self._g_k = self.R_lin.T @ gravity_vector(self.gravity)
        self._sig2 = np.array([noise.sigma_g**2, noise.sigma_a**2, noise.sigma_bg**2, noise.sigma_ba**2])
        self._alpha, self._beta, self._M = new_state()
        self._work = new_workspace(self._M)
        self._cols = C_COLS[self._model_id]
        self._chunks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.dt = 0.0

    def integrate(self, dt: float, w_m: ArrayLike, a_m: ArrayLike) -> None:
        """Add one sample ``(w_m [rad/s], a_m [m/s^2])`` held for ``dt`` [s] (> 0)."""
        w = np.array(w_m, dtype=float, ndmin=2)
        a = np.array(a_m, dtype=float, ndmin=2)
        dt = float(dt)
        if w.shape != (1, 3) or a.shape != (1, 3):
            raise VinkitError(f"w_m and a_m must be 3-vectors, got shapes {np.shape(w_m)} and {np.shape(a_m)}")
        if not (dt > 0.0 and math.isfinite(dt) and math.isfinite(w.sum() + a.sum())):
            raise VinkitError(f"sample needs a finite dt > 0 and finite values, got {dt!r}, {w[0]}, {a[0]}")
        step(self._model_id, self._cols, dt, w, a, 0, self.bg, self.ba, self._g_k, self._sig2,
             self._alpha, self._beta, self._M, *self._work)  # fmt: skip
        self._chunks.append((np.array([dt]), w, a))
        self.dt += dt

    def integrate_batch(self, dts: ArrayLike, gyro: ArrayLike, accel: ArrayLike) -> None:
        """Add ``M`` held samples: durations ``dts`` (M,) [s], ``gyro``/``accel`` (M, 3)."""
        # Copies: the samples are kept for re-integration.
        dts = np.array(dts, dtype=float)
        W = np.array(gyro, dtype=float)
        A = np.array(accel, dtype=float)
        m = dts.shape[0] if dts.ndim == 1 else -1
        if m < 0 or W.shape != (m, 3) or A.shape != (m, 3):
            raise VinkitError(
                f"expected dts (M,), gyro (M, 3), accel (M, 3); got {dts.shape}, {W.shape}, {A.shape}"
            )
        if not (np.all(np.isfinite(dts)) and np.all(dts > 0.0)):
            raise VinkitError(f"sample durations must be finite and > 0, got {dts[~(dts > 0)][:3].tolist()}")
        bad = _first_nonfinite(W, A)
        if bad is not None:
            raise VinkitError(f"gyro/accel sample {bad} is not finite: {W[bad].tolist()}, {A[bad].tolist()}")
        self._integrate_checked(dts, W, A)

    def _integrate_checked(self, dts: np.ndarray, W: np.ndarray, A: np.ndarray) -> None:
        """:meth:`integrate_batch` on validated float arrays that the integrator may keep."""
        integrate_segments(
            self._model_id, dts, W, A, self.bg, self.ba, self._g_k, self._sig2,
            self._alpha, self._beta, self._M, *self._work,
        )  # fmt: skip
        self._chunks.append((dts, W, A))
        self.dt += float(dts.sum())

    def result(self) -> PreintegratedImu:
        """Snapshot of the preintegrated measurement so far (the integrator can continue)."""
        M = self._M
        cpi2 = self.model == "cpi2"
        if len(self._chunks) == 1:  # the integrator's own copy, never written again: no new copy
            segments = self._chunks[0]
        elif self._chunks:
            segments = tuple(np.concatenate(parts) for parts in zip(*self._chunks, strict=True))
        else:
            segments = (np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)))
        P = M[PB:PB + 36].reshape(6, 6, 3, 3)[:5, :5]
        dR, J_q, J_alpha, J_beta, H_alpha, H_beta, O_alpha, O_beta = M[_RESULT_SLOTS]  # one copy
        return PreintegratedImu(
            model=self.model,
            dt=self.dt,
            dR=dR,
            alpha=self._alpha.copy(),
            beta=self._beta.copy(),
            cov=P.transpose(0, 2, 1, 3).reshape(15, 15),  # reshape of a transpose: a copy
            J_q=J_q,
            J_alpha=J_alpha,
            J_beta=J_beta,
            H_alpha=H_alpha,
            H_beta=H_beta,
            O_alpha=O_alpha if cpi2 else None,
            O_beta=O_beta if cpi2 else None,
            bg_lin=self.bg.copy(),
            ba_lin=self.ba.copy(),
            R_lin=self.R_lin.copy(),
            gravity=self.gravity,
            noise=self.noise,
            segments=segments,
        )


def window_slice(t: np.ndarray, t0: float, t1: float) -> slice:
    """Indices of the samples that bracket ``[t0, t1]`` in a sorted record ``t`` [s].

    The last sample at or before ``t0`` through the first at or after ``t1``: exactly what
    :func:`window_segments` needs, so callers holding a long record (a whole flight) can pass
    ``t[sl], gyro[sl], accel[sl]`` and the input checks run on the window, not the record.
    A window not inside ``[t[0], t[-1]]`` gives the whole record, so that the caller's
    preintegration reports it as outside the data.
    """
    if len(t) == 0 or not (t[0] <= t0 and t1 <= t[-1]):
        return slice(None)
    i0 = max(0, int(np.searchsorted(t, t0, "right")) - 1)
    i1 = min(len(t), int(np.searchsorted(t, t1, "left")) + 1)
    return slice(i0, i1)


SAMPLING = ("hold", "linear")


def window_segments(
    t: ArrayLike, gyro: ArrayLike, accel: ArrayLike, t0: float, t1: float, sampling: str = "hold"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Held intervals ``(dts, gyro, accel)`` covering ``[t0, t1]`` (sampling models: module docstring).

    Raises :class:`VinkitError` for fewer than two samples, unsorted or duplicate timestamps,
    non-finite values, wrong shapes, or a window outside ``[t[0], t[-1]]``.
    """
    t = np.asarray(t, dtype=float)
    W = np.asarray(gyro, dtype=float)
    A = np.asarray(accel, dtype=float)
    if t.ndim != 1 or t.shape[0] < 2:
        raise VinkitError(f"t must be a 1-D array of at least 2 timestamps, got shape {t.shape}")
    n = t.shape[0]
    if W.shape != (n, 3) or A.shape != (n, 3):
        raise VinkitError(f"gyro and accel must have shape ({n}, 3), got {W.shape} and {A.shape}")
    bad = _first_nonfinite(t, W, A)
    if bad is not None:
        raise VinkitError(f"IMU sample {bad} (t={t[bad]!r}) has a NaN or infinite value")
    increasing = t[1:] > t[:-1]  # no float diff array: this runs on the caller's whole record
    if not increasing.all():
        bad = int(np.flatnonzero(~increasing)[0])
        kind = "duplicate" if t[bad + 1] == t[bad] else "unsorted"
        raise VinkitError(
            f"timestamps must be strictly increasing: {kind} at samples {bad}, {bad + 1} "
            f"(t={t[bad]!r}, {t[bad + 1]!r})"
        )
    if sampling not in SAMPLING:
        raise VinkitError(f"sampling must be one of {', '.join(SAMPLING)}, got {sampling!r}")
    t0, t1 = float(t0), float(t1)
    if not (math.isfinite(t0) and math.isfinite(t1) and t0 < t1):
        raise VinkitError(f"window needs finite t0 < t1, got t0={t0!r}, t1={t1!r}")
    if t0 < t[0] or t1 > t[-1]:
        raise VinkitError(
            f"window [{t0!r}, {t1!r}] s lies outside the IMU data [{t[0]!r}, {t[-1]!r}] s"
        )
    i0 = int(np.searchsorted(t, t0, side="right")) - 1  # last sample at or before t0
    i1 = int(np.searchsorted(t, t1, side="left"))  # first sample at or after t1
    nodes = np.concatenate(([t0], t[i0 + 1:i1], [t1]))
    if sampling == "linear":
        mid = 0.5 * (nodes[:-1] + nodes[1:])
        # Interval j lies in [t[i0 + j], t[i0 + j + 1]]; interpolate there at its midpoint.
        lo = np.arange(i0, i1)
        hi = np.minimum(lo + 1, n - 1)
        span = np.where(hi > lo, t[hi] - t[lo], 1.0)
        s = ((mid - t[lo]) / span)[:, None]
        return np.diff(nodes), (1.0 - s) * W[lo] + s * W[hi], (1.0 - s) * A[lo] + s * A[hi]
    Wseg = W[i0:i1].copy()
    Aseg = A[i0:i1].copy()
    if t[i0] < t0:  # partial first interval: value interpolated at t0
        s = (t0 - t[i0]) / (t[i0 + 1] - t[i0])
        Wseg[0] = (1.0 - s) * W[i0] + s * W[i0 + 1]
        Aseg[0] = (1.0 - s) * A[i0] + s * A[i0 + 1]
    return np.diff(nodes), Wseg, Aseg


def preintegrate(
    t: ArrayLike,
    gyro: ArrayLike,
    accel: ArrayLike,
    t0: float,
    t1: float,
    model: str = "cpi1",
    bg: ArrayLike = _ZERO3,
    ba: ArrayLike = _ZERO3,
    noise: ImuNoise = EUROC_IMU_NOISE,
    R_lin: ArrayLike | None = None,
    gravity: float = 9.81,
    sampling: str = "hold",
) -> PreintegratedImu:
    """Preintegrate the IMU samples over ``[t0, t1]`` with one of the three models.

    Args:
        t: (N,) sample times [s], strictly increasing; ``t0``/``t1`` on the same clock.
        gyro, accel: (N, 3) body-frame ``w_m`` [rad/s] and specific force ``a_m`` [m/s^2].
        t0, t1: window, ``t[0] <= t0 < t1 <= t[-1]``; partial intervals as in the module doc.
        model, bg, ba, noise, R_lin, gravity: see :class:`Preintegrator`.
        sampling: ``hold`` or ``linear`` (module docstring).

    Returns:
        :class:`PreintegratedImu` with mean, 15x15 covariance and Jacobians.
    """
    integ = Preintegrator(model, bg, ba, noise, R_lin, gravity)
    integ._integrate_checked(*window_segments(t, gyro, accel, t0, t1, sampling))  # fresh, checked arrays
    return integ.result()

