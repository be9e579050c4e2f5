"""Small synthetic camera+IMU sequences built inside the tests (independent of ``vinkit.sim``).

A rig drives a horizontal circle at constant speed and yaw rate: the body-frame angular velocity
``[0, 0, w]`` and specific force ``[0, w u, g]`` are constant, so every preintegration model is
exact and a noise-free window must reproduce the truth. Landmarks lie on a cylinder around the
circle; camera 0 looks forward (camera z = body x), camera 1 is 0.11 m to its right.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vinkit.estimation.vio.factors import CameraExtrinsics
from vinkit.geometry import Exp


@dataclass
class Sequence:
    imu_t: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    frame_t: np.ndarray
    R: np.ndarray  # (F, 3, 3) true R_WB at frames
    p: np.ndarray
    v: np.ndarray
    obs: list[tuple[np.ndarray, np.ndarray, np.ndarray]]  # per frame (cams, ids, xy)
    ext: CameraExtrinsics
    landmarks: np.ndarray  # (N, 3) true world points; feature id = row


def rig(stereo: bool = True) -> CameraExtrinsics:
    R_BC = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    p0 = np.array([0.05, 0.02, 0.0])
    Rs = [R_BC, R_BC] if stereo else [R_BC]
    ps = [p0, p0 + R_BC @ np.array([0.11, 0.0, 0.0])] if stereo else [p0]
    return CameraExtrinsics(np.stack(Rs), np.stack(ps))


def circle_sequence(duration: float = 4.0, imu_hz: float = 200.0, cam_hz: float = 10.0,
                    speed: float = 1.0, yaw_rate: float = 0.5, stereo: bool = True,
                    pixel_sigma: float = 0.0, focal: float = 450.0, n_landmarks: int = 800,
                    seed: int = 0, g: float = 9.81) -> Sequence:
    rng = np.random.default_rng(seed)
    ext = rig(stereo)
    w, u = yaw_rate, speed
    radius = u / w
    imu_t = np.arange(0.0, duration + 1e-9, 1.0 / imu_hz)
    gyro = np.tile([0.0, 0.0, w], (len(imu_t), 1))
    accel = np.tile([0.0, w * u, g], (len(imu_t), 1))
    frame_t = np.arange(0.0, duration - 1e-9, 1.0 / cam_hz)
    yaw = w * frame_t
    R = np.stack([Exp([0.0, 0.0, a]) for a in yaw])
    p = np.column_stack([radius * np.sin(yaw), radius * (1 - np.cos(yaw)), np.zeros_like(yaw)])
    v = np.column_stack([u * np.cos(yaw), u * np.sin(yaw), np.zeros_like(yaw)])
    ang = rng.uniform(0, 2 * np.pi, n_landmarks)
    rad = radius + rng.uniform(3.0, 6.0, n_landmarks)
    lms = np.column_stack([rad * np.sin(ang), radius - rad * np.cos(ang), rng.uniform(-2, 3, n_landmarks)])
    obs = []
    for Rk, pk in zip(R, p, strict=True):
        cams, ids, xy = [], [], []
        for c in range(ext.n_cams):
            p_C = (lms - pk) @ Rk @ ext.R_BC[c] - ext.p_BC[c] @ ext.R_BC[c]
            z = p_C[:, 2]
            x = p_C[:, :2] / np.where(z > 0.1, z, 1.0)[:, None]
            ok = (z > 0.5) & (np.abs(x[:, 0]) < 0.7) & (np.abs(x[:, 1]) < 0.5)
            idx = np.flatnonzero(ok)
            cams.append(np.full(len(idx), c))
            ids.append(idx)
            xy.append(x[idx] + rng.normal(0.0, pixel_sigma / focal, (len(idx), 2)))
        obs.append((np.concatenate(cams), np.concatenate(ids), np.concatenate(xy)))
    return Sequence(imu_t, gyro, accel, frame_t, R, p, v, obs, ext, lms)
