"""Sensor presets of the papers: EuRoC/VI-Sensor IMU and cameras, Xsens MTx of FnT Sec. 3.3.2.

Numbers are copied here (not read at import time) from EuRoC V1_01_easy ``mav0/*/sensor.yaml`` and
from FnT 2013 Sec. 3.3.2.
"""

from __future__ import annotations

import numpy as np

from vinkit.errors import VinkitError
from vinkit.geometry import make_T, quat_to_rot
from vinkit.sensors import EUROC_IMU_NOISE, ZERO_IMU_NOISE, CameraCalibration, ImuNoise

#: FnT Sec. 3.3.2 per-sample white noise at its 100 Hz step: 1 deg/s (gyro) and 1 cm/s^2 (accel);
#: as densities ``sigma_d * sqrt(dt)``. Biases are constant (no random walk).
XSENS_MTX_NOISE = ImuNoise(
    sigma_g=float(np.deg2rad(1.0) * np.sqrt(0.01)), sigma_a=float(0.01 * np.sqrt(0.01)),
    sigma_bg=0.0, sigma_ba=0.0,
)
_MU = np.ones(3) / np.sqrt(3.0)
#: FnT Sec. 3.3.2 constant biases: ``Omega_bias = 0.01 deg/s mu``, ``A_bias = 0.001 m/s^2 mu``,
#: ``mu`` the unit vector along [1, 1, 1]. Sign: FnT writes ``Omega = Omega_true - Omega_bias``;
#: in vinkit's model ``w_m = w + b_g`` the same numbers are ``b_g = -Omega_bias``.
XSENS_MTX_BG = -float(np.deg2rad(0.01)) * _MU
XSENS_MTX_BA = -0.001 * _MU

#: FnT Sec. 3.3.2 camera-IMU extrinsic error ``T_error`` (true camera pose in the nominal one):
#: origin offset [0.002, -0.003, 0.004] m, ``q_cam = 1 - 2.3e-5 + (3.5 i - 5.2 j + 2.6 k) 1e-3``
#: (roll 0.4, pitch -0.6, yaw 0.3 deg).
FNT_EXTRINSIC_ERROR = make_T(
    quat_to_rot([1.0 - 2.3e-5, 3.5e-3, -5.2e-3, 2.6e-3]), [0.002, -0.003, 0.004]
)

#: EuRoC cam0 (VI-Sensor MT9M034, left), from ``mav0/cam0/sensor.yaml``.
EUROC_CAM0 = CameraCalibration(
    intrinsics=(458.654, 457.296, 367.215, 248.375),
    distortion_model="radial-tangential",
    distortion=(-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05),
    resolution=(752, 480),
    T_BS=np.array([
        [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975],
        [0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768],
        [-0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949],
        [0.0, 0.0, 0.0, 1.0],
    ]),
    rate_hz=20.0,
)

#: EuRoC cam1 (right), from ``mav0/cam1/sensor.yaml``.
EUROC_CAM1 = CameraCalibration(
    intrinsics=(457.587, 456.134, 379.999, 255.238),
    distortion_model="radial-tangential",
    distortion=(-0.28368365, 0.07451284, -0.00010473, -3.55590700e-05),
    resolution=(752, 480),
    T_BS=np.array([
        [0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556],
        [0.999598781151, 0.0130119051815, 0.0251588363115, 0.0453689425024],
        [-0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038],
        [0.0, 0.0, 0.0, 1.0],
    ]),
    rate_hz=20.0,
)

#: FnT Sec. 3.3.2's camera: its frame coincides with the IMU frame (``T_BS = I``); EuRoC cam0
#: intrinsics and image size without distortion.
BODY_CAMERA = CameraCalibration(
    intrinsics=EUROC_CAM0.intrinsics, distortion_model="none", distortion=(), resolution=(752, 480),
    T_BS=np.eye(4), rate_hz=10.0,
)

#: A fisheye stereo rig: equidistant (Kannala-Brandt) 512x512 lenses (the size and lens model of the
#: TUM-VI cameras) of 280 px focal length, so that even the image corners look less than 90 deg off
#: the axis (about 105 deg field of view across, 150 deg along the diagonal), mounted with the EuRoC
#: VI-Sensor's extrinsics (11 cm baseline).
FISHEYE_CAM0, FISHEYE_CAM1 = (
    CameraCalibration(intrinsics=(280.0, 280.0, 254.5 + dx, 256.5), distortion_model="equidistant",
                      distortion=(0.0035, 0.0007, -0.0021, 0.0002), resolution=(512, 512), T_BS=c.T_BS,
                      rate_hz=20.0)
    for dx, c in ((0.0, EUROC_CAM0), (1.5, EUROC_CAM1))
)

#: Camera rigs by name: ``euroc`` (cam0, cam1), ``fisheye`` (equidistant cam0, cam1) and ``body``
#: (one camera at the IMU frame).
CAMERA_PRESETS: dict[str, tuple[CameraCalibration, ...]] = {
    "euroc": (EUROC_CAM0, EUROC_CAM1),
    "fisheye": (FISHEYE_CAM0, FISHEYE_CAM1),
    "body": (BODY_CAMERA,),
}

IMU_NOISE_PRESETS: dict[str, ImuNoise | None] = {
    "euroc": EUROC_IMU_NOISE,
    "xsens": XSENS_MTX_NOISE,
    "none": None,
}


def imu_noise_preset(name: str) -> ImuNoise | None:
    """IMU noise preset by name (``euroc``, ``xsens``, ``none``); ``none`` returns None (noise-free)."""
    try:
        return IMU_NOISE_PRESETS[name]
    except KeyError:
        raise VinkitError(f"unknown IMU noise preset {name!r}; expected one of "
                          f"{sorted(IMU_NOISE_PRESETS)}", source="noise") from None


def camera_preset(name: str) -> tuple[CameraCalibration, ...]:
    """Camera rig preset by name (``euroc``, ``fisheye``, ``body``)."""
    try:
        return CAMERA_PRESETS[name]
    except KeyError:
        raise VinkitError(f"unknown camera preset {name!r}; expected one of {sorted(CAMERA_PRESETS)}",
                          source="cameras") from None


__all__ = [
    "BODY_CAMERA",
    "CAMERA_PRESETS",
    "EUROC_CAM0",
    "EUROC_CAM1",
    "FISHEYE_CAM0",
    "FISHEYE_CAM1",
    "EUROC_IMU_NOISE",
    "FNT_EXTRINSIC_ERROR",
    "IMU_NOISE_PRESETS",
    "XSENS_MTX_BA",
    "XSENS_MTX_BG",
    "XSENS_MTX_NOISE",
    "ZERO_IMU_NOISE",
    "camera_preset",
    "imu_noise_preset",
]
