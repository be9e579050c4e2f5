"""Sensor descriptions shared by datasets, simulator and estimators: IMU noise, camera calibration.

IMU noise follows the Kalibr/EuRoC ``sensor.yaml`` convention (``../shared/CONVENTIONS.md``):
continuous-time densities; the discrete conversions live here and nowhere else.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vinkit.geometry.so3 import Array


@dataclass(frozen=True)
class ImuNoise:
    """Continuous-time IMU noise densities (Kalibr convention).

    Attributes:
        sigma_g: gyroscope white-noise density [rad/s/sqrt(Hz)] (``gyroscope_noise_density``).
        sigma_a: accelerometer white-noise density [m/s^2/sqrt(Hz)].
        sigma_bg: gyroscope bias random walk [rad/s^2/sqrt(Hz)] (``gyroscope_random_walk``).
        sigma_ba: accelerometer bias random walk [m/s^3/sqrt(Hz)].
    """

    sigma_g: float
    sigma_a: float
    sigma_bg: float
    sigma_ba: float

    def __post_init__(self) -> None:
        for name in ("sigma_g", "sigma_a", "sigma_bg", "sigma_ba"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0.0:
                raise ValueError(f"ImuNoise.{name} must be a finite value >= 0, got {value!r}")

    def discrete_white(self, dt: float) -> tuple[float, float]:
        """Per-sample white-noise std ``(sigma_g_d, sigma_a_d) = sigma / sqrt(dt)`` for period ``dt`` [s]."""
        return self.sigma_g / np.sqrt(dt), self.sigma_a / np.sqrt(dt)

    def discrete_bias_step(self, dt: float) -> tuple[float, float]:
        """Per-sample bias-increment std ``(sigma_bg_d, sigma_ba_d) = sigma_b * sqrt(dt)`` [rad/s, m/s^2]."""
        return self.sigma_bg * np.sqrt(dt), self.sigma_ba * np.sqrt(dt)

    def Qc(self) -> Array:
        """12x12 continuous noise PSD ``diag(sg^2 I, sbg^2 I, sa^2 I, sba^2 I)``.

        Order ``[n_g, n_wg, n_a, n_wa]`` as in CPI eq. 64 (gyro white, gyro bias walk, accel white,
        accel bias walk).
        """
        d = np.repeat([self.sigma_g, self.sigma_bg, self.sigma_a, self.sigma_ba], 3) ** 2
        return np.diag(d)

    def scaled(self, factor: float) -> ImuNoise:
        """All four densities multiplied by ``factor`` (e.g. inflation for unmodelled effects)."""
        return ImuNoise(*(factor * v for v in (self.sigma_g, self.sigma_a, self.sigma_bg, self.sigma_ba)))


#: ADIS16448 of the VI-Sensor, values of EuRoC's ``imu0/sensor.yaml``.
EUROC_IMU_NOISE = ImuNoise(sigma_g=1.6968e-04, sigma_a=2.0e-3, sigma_bg=1.9393e-05, sigma_ba=3.0e-3)
ZERO_IMU_NOISE = ImuNoise(0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class CameraCalibration:
    """Intrinsic and extrinsic calibration of one camera, as Kalibr/EuRoC ``sensor.yaml`` gives it.

    Attributes:
        intrinsics: ``[fu, fv, cu, cv]`` [px].
        distortion_model: ``"radial-tangential"`` (``k1 k2 p1 p2``), ``"equidistant"``
            (``k1 k2 k3 k4``) or ``"none"``.
        distortion: the coefficients of that model.
        resolution: ``(width, height)`` [px].
        T_BS: 4x4 pose of the sensor (camera) frame S in the body (IMU) frame B.
        rate_hz: nominal frame rate [Hz].
    """

    intrinsics: tuple[float, float, float, float]
    distortion_model: str
    distortion: tuple[float, ...]
    resolution: tuple[int, int]
    T_BS: Array = field(default_factory=lambda: np.eye(4))
    rate_hz: float = 20.0

    @property
    def K(self) -> Array:
        """3x3 camera matrix from ``intrinsics``."""
        fu, fv, cu, cv = self.intrinsics
        return np.array([[fu, 0.0, cu], [0.0, fv, cv], [0.0, 0.0, 1.0]])
