"""Kalibr calibration files: ``camchain.yaml`` (cameras) and ``imu.yaml`` (IMU noise).

``camchain.yaml`` holds ``cam0``, ``cam1``, ... each with ``camera_model: pinhole``,
``intrinsics [fu, fv, cu, cv]``, ``distortion_model`` (``radtan`` or ``equidistant``),
``distortion_coeffs``, ``resolution [w, h]``, ``T_cam_imu`` (4x4, IMU -> camera) and optionally
``timeshift_cam_imu`` [s] (``t_imu = t_cam + timeshift``). vinkit keeps the camera pose in the
IMU (body) frame, so ``T_BS = T_cam_imu^-1``. ``imu.yaml`` holds the four noise densities (at
the top level or under ``imu0``) and ``update_rate``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vinkit.datasets.yamlfile import load_yaml_mapping
from vinkit.errors import VinkitError
from vinkit.geometry import is_rotation
from vinkit.sensors import CameraCalibration, ImuNoise

_MODELS = {"radtan": "radial-tangential", "radial-tangential": "radial-tangential", "equidistant": "equidistant",
           "equi": "equidistant", "none": "none"}


def _load(path: str | Path) -> tuple[Path, dict]:
    return Path(path), load_yaml_mapping(path, "Kalibr file")


def _numbers(value, n: int, key: str, path: Path) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.size != n or not np.all(np.isfinite(arr)):
        raise VinkitError(f"{key}: expected {n} finite numbers, got {value!r}", source=path)
    return arr


def read_camchain(path: str | Path) -> tuple[list[CameraCalibration], list[float]]:
    """Cameras ``cam0, cam1, ...`` of a Kalibr ``camchain.yaml`` and their ``timeshift_cam_imu`` [s]."""
    path, data = _load(path)
    names = sorted((k for k in data if str(k).startswith("cam") and str(k)[3:].isdigit()), key=lambda k: int(k[3:]))
    if not names or names[0] != "cam0":
        raise VinkitError(f"expected cam0, cam1, ... entries, got {sorted(data)}", source=path)
    calibs, shifts = [], []
    for name in names:
        cam = data[name]
        if not isinstance(cam, dict):
            raise VinkitError(f"{name}: expected a mapping", source=path)
        if cam.get("camera_model", "pinhole") != "pinhole":
            raise VinkitError(f"{name}.camera_model {cam.get('camera_model')!r} not supported (expected pinhole)",
                              source=path)
        model = _MODELS.get(str(cam.get("distortion_model", "none")))
        if model is None:
            raise VinkitError(f"{name}.distortion_model {cam.get('distortion_model')!r} not supported (expected "
                              "radtan or equidistant)", source=path)
        n_dist = 0 if model == "none" else 4
        dist = _numbers(cam.get("distortion_coeffs", []), n_dist, f"{name}.distortion_coeffs", path)
        T_ci = _numbers(cam.get("T_cam_imu"), 16, f"{name}.T_cam_imu", path).reshape(4, 4)
        if not is_rotation(T_ci[:3, :3], tol=1e-4) or not np.allclose(T_ci[3], [0, 0, 0, 1]):
            raise VinkitError(f"{name}.T_cam_imu is not a rigid transform", source=path)
        res = _numbers(cam.get("resolution"), 2, f"{name}.resolution", path)
        intr = _numbers(cam.get("intrinsics"), 4, f"{name}.intrinsics", path)
        calibs.append(CameraCalibration(tuple(intr), model, tuple(dist), (int(res[0]), int(res[1])),
                                        np.linalg.inv(T_ci)))
        shifts.append(float(_numbers(cam.get("timeshift_cam_imu", 0.0), 1, f"{name}.timeshift_cam_imu", path)[0]))
    return calibs, shifts


def read_kalibr_imu(path: str | Path) -> tuple[ImuNoise, float]:
    """Noise densities and ``update_rate`` [Hz] of a Kalibr ``imu.yaml``."""
    path, data = _load(path)
    node = data.get("imu0", data)
    if not isinstance(node, dict):
        raise VinkitError("imu0: expected a mapping", source=path)
    keys = ("gyroscope_noise_density", "accelerometer_noise_density", "gyroscope_random_walk",
            "accelerometer_random_walk")
    missing = [k for k in keys if k not in node]
    if missing:
        raise VinkitError(f"missing {missing}", source=path)
    vals = [float(_numbers(node[k], 1, k, path)[0]) for k in keys]
    if min(vals) < 0:
        raise VinkitError(f"noise densities must be >= 0, got {dict(zip(keys, vals, strict=True))}", source=path)
    rate = float(_numbers(node.get("update_rate", 200.0), 1, "update_rate", path)[0])
    return ImuNoise(*vals), rate


_KALIBR_MODELS = {"radial-tangential": "radtan", "equidistant": "equidistant", "none": "none"}


def write_camchain(path: str | Path, calibs: list[CameraCalibration], timeshifts_s: list[float] | None = None,
                   topics: list[str] | None = None) -> None:
    """Write a Kalibr ``camchain.yaml`` that :func:`read_camchain` reads back exactly
    (``T_cam_imu = T_BS^-1``; ``timeshift_cam_imu`` [s] per camera, default 0)."""
    import yaml

    data = {}
    for i, c in enumerate(calibs):
        cam = {"camera_model": "pinhole", "intrinsics": [float(x) for x in c.intrinsics],
               "distortion_model": _KALIBR_MODELS[c.distortion_model],
               "distortion_coeffs": [float(x) for x in c.distortion],
               "resolution": [int(x) for x in c.resolution],
               "T_cam_imu": [[float(x) for x in row] for row in np.linalg.inv(c.T_BS)],
               "timeshift_cam_imu": float(timeshifts_s[i]) if timeshifts_s else 0.0}
        if topics:
            cam["rostopic"] = topics[i]
        data[f"cam{i}"] = cam
    Path(path).write_text(yaml.safe_dump(data, sort_keys=False))


def write_kalibr_imu(path: str | Path, noise: ImuNoise, rate_hz: float, topic: str = "/imu0") -> None:
    """Write a Kalibr ``imu.yaml`` (noise densities, ``update_rate`` [Hz]) for :func:`read_kalibr_imu`."""
    import yaml

    node = {"accelerometer_noise_density": float(noise.sigma_a), "accelerometer_random_walk": float(noise.sigma_ba),
            "gyroscope_noise_density": float(noise.sigma_g), "gyroscope_random_walk": float(noise.sigma_bg),
            "rostopic": topic, "update_rate": float(rate_hz)}
    Path(path).write_text(yaml.safe_dump({"imu0": node}, sort_keys=False))
