"""IMU simulation from a true trajectory, with the measurement model of ``../shared/CONVENTIONS.md``.

``w_m = omega_B + b_g + n_g`` and ``a_m = R_WB^T (a_W - g_W) + b_a + n_a`` with ``g_W = [0, 0, -g]``.
White noise per sample ``sigma / sqrt(dt)`` and bias random-walk increments ``sigma_b sqrt(dt)``
from the continuous densities of :class:`vinkit.sensors.ImuNoise` (Kalibr convention; CPI eq. 64's
``n_g, n_wg, n_a, n_wa``). The papers' ICRA Sec. VI.A and FnT Sec. 3.3.2 draw the same model with
constant biases (``random_walk=False``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from vinkit.datasets import ImuData
from vinkit.errors import VinkitError
from vinkit.geometry import GRAVITY
from vinkit.geometry.so3 import Array
from vinkit.sensors import ImuNoise
from vinkit.sim.trajectory import Trajectory, check_positive


def _bias(value: ArrayLike, name: str) -> Array:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise VinkitError(f"expected 3 finite numbers, got {value!r}", source=name)
    return arr


def simulate_imu(
    traj: Trajectory,
    rate_hz: float,
    noise: ImuNoise | None = None,
    bg0: ArrayLike = (0.0, 0.0, 0.0),
    ba0: ArrayLike = (0.0, 0.0, 0.0),
    random_walk: bool = True,
    gravity: float = GRAVITY,
    seed: int | np.random.Generator | None = None,
) -> tuple[ImuData, Array, Array]:
    """Simulate IMU samples at ``rate_hz`` over ``[traj.t_start, traj.t_end]``.

    Args:
        traj: true motion.
        rate_hz: sample rate [Hz] (> 0).
        noise: continuous noise densities; None means noise-free (and constant biases).
        bg0, ba0: initial gyroscope [rad/s] and accelerometer [m/s^2] biases.
        random_walk: evolve the biases as random walks with ``noise.sigma_bg, sigma_ba``; False keeps
            them constant (the papers' protocol).
        gravity: magnitude ``g`` [m/s^2] of ``g_W = [0, 0, -g]``.
        seed: seed or generator; draws are, in order, gyro white, accel white, gyro bias steps,
            accel bias steps (each (N, 3)), so a seed reproduces the samples bit for bit.

    Returns:
        ``(imu, bg, ba)``: :class:`vinkit.datasets.ImuData` (times relative to
        ``traj.t_origin_ns``) and the true biases (N, 3) at every sample.
    """
    rate = check_positive(rate_hz, "rate_hz")
    g = check_positive(gravity, "gravity")
    bg0, ba0 = _bias(bg0, "bg0"), _bias(ba0, "ba0")
    t = traj.sample_times(rate)
    st = traj.state(t)
    gyro = st.omega_B.copy()
    accel = st.specific_force_B(g)
    n = len(t)
    bg = np.broadcast_to(bg0, (n, 3)).copy()
    ba = np.broadcast_to(ba0, (n, 3)).copy()
    if noise is not None:
        if not isinstance(noise, ImuNoise):
            raise VinkitError(f"expected an ImuNoise or None, got {type(noise).__name__}", source="noise")
        rng = np.random.default_rng(seed)
        dt = 1.0 / rate
        sg_d, sa_d = noise.discrete_white(dt)
        gyro += sg_d * rng.standard_normal((n, 3))
        accel += sa_d * rng.standard_normal((n, 3))
        if random_walk:
            sbg_d, sba_d = noise.discrete_bias_step(dt)
            bg[1:] += np.cumsum(sbg_d * rng.standard_normal((n - 1, 3)), axis=0)
            ba[1:] += np.cumsum(sba_d * rng.standard_normal((n - 1, 3)), axis=0)
    imu = ImuData(t, gyro + bg, accel + ba, traj.t_origin_ns)
    return imu, bg, ba


def allan_deviation(x: ArrayLike, rate_hz: float, taus: ArrayLike | None = None) -> tuple[Array, Array]:
    """Overlapping Allan deviation of a rate signal ``x`` (N,) or (N, d) sampled at ``rate_hz``.

    ``sigma^2(tau) = < (xbar_{k+m} - xbar_k)^2 > / 2`` over cluster averages of ``m = tau * rate``
    samples (IEEE Std 952). White noise of density ``s`` gives ``s / sqrt(tau)`` (slope -1/2), a random
    walk of density ``s_b`` gives ``s_b sqrt(tau / 3)`` (slope +1/2).

    Returns ``(taus [s], adev)`` with ``adev`` shaped like ``taus`` (+ the trailing dimension of x).
    """
    x = np.asarray(x, dtype=float)
    rate = check_positive(rate_hz, "rate_hz")
    n = len(x)
    if taus is None:
        m = np.unique(np.logspace(0, np.log10(max(1, n // 10)), 30).astype(int))
    else:
        m = np.unique(np.maximum(1, np.round(np.asarray(taus, dtype=float) * rate).astype(int)))
    if m.max() * 2 >= n:
        raise VinkitError(f"taus up to {m.max() / rate} s need more than {n} samples", source="taus")
    c = np.concatenate([np.zeros((1,) + x.shape[1:]), np.cumsum(x, axis=0)])
    adev = []
    for mi in m:
        avg = (c[mi:] - c[:-mi]) / mi  # cluster averages starting at every sample
        diff = avg[mi:] - avg[:-mi]
        adev.append(np.sqrt(0.5 * np.mean(diff**2, axis=0)))
    return m / rate, np.array(adev)
