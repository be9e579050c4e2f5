"""The simulated scenarios of ICRA 2011 Sec. VI.A and FnT 2013 Sec. 3.3.1-3.3.2 / 3.4.1.

Motion and IMU come from :mod:`vinkit.sim` (random-motion protocols, ``simulate_imu``); this module
only places the features and the first pose, and draws the bearings of the papers:

* ICRA: one feature at the origin, observed every 0.2 s with 1 deg noise on the two bearing angles
  ``atan(F_x/F_z), atan(F_y/F_z)`` (pinhole observations; none when the feature is more than
  ``PINHOLE_HALF_FOV_DEG`` off the optical axis, as a real lens would lose it); IMU noise 1 deg/s and 0.1 m/s^2 per
  100 Hz sample, no bias. The paper "adopts many different values for the initial vehicle speed
  and position": here the start is 3-6 m from the feature in a random direction, looking at it
  (random rotation about the line of sight), with a random initial speed (0.3 m/s per axis).
* FnT: features at the origin and at ``[p_x, 0, p_z] = [2, 0, 1]`` m, start at
  ``r = [0.5, 0.5, 0.5]`` m, ``v = [0.1, 0.1, 0.1]`` m/s, identity attitude; Xsens MTx noise and
  biases; camera every 0.1 s with 1 deg noise and the camera-IMU extrinsic error of Sec. 3.3.2.
  The two features are ~120 deg apart, so the bearings are unit vectors (spherical bearing
  sensor, as the closed form uses them) rather than pinhole coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vinkit.datasets import ImuData
from vinkit.errors import VinkitError
from vinkit.estimation.ekf.full import FullState
from vinkit.estimation.ekf.modes import ObservableModes, gravity_direction
from vinkit.geometry import GRAVITY, Exp
from vinkit.geometry.so3 import Array
from vinkit.sensors import ImuNoise
from vinkit.sim.imu import simulate_imu
from vinkit.sim.presets import FNT_EXTRINSIC_ERROR, XSENS_MTX_BA, XSENS_MTX_BG, XSENS_MTX_NOISE
from vinkit.sim.random_motion import RandomMotionTrajectory

#: ICRA Sec. VI.A IMU noise per 100 Hz sample (1 deg/s, 0.1 m/s^2) as continuous densities.
ICRA_IMU_NOISE = ImuNoise(
    sigma_g=float(np.deg2rad(1.0)) * np.sqrt(0.01), sigma_a=0.1 * np.sqrt(0.01), sigma_bg=0.0, sigma_ba=0.0
)
BEARING_SIGMA_RAD = float(np.deg2rad(1.0))
IMU_RATE_HZ = 100.0
#: Half field of view [deg] of the ICRA pinhole camera (the paper does not state one).
PINHOLE_HALF_FOV_DEG = 60.0


@dataclass
class Scenario:
    """One simulated run: IMU, camera frames and the truth at the frame times.

    Attributes:
        imu: IMU readings (times [s] from 0).
        frame_t: (M,) camera times [s], on the IMU grid.
        bearings: (M, N, 2) pinhole coordinates or (M, N, 3) unit bearings; NaN where a feature is
            not visible.
        R_WB, p_W, v_W: truth at ``frame_t`` ((M, 3, 3), (M, 3), (M, 3)).
        features: (N, 3) feature positions in W [m] (row 0 at the origin).
        bg, ba: true constant biases [rad/s], [m/s^2].
        noise: IMU noise densities the filters should assume.
        sigma_bearing: bearing-angle noise [rad].
        gravity: [m/s^2].
        protocol: ``"icra"`` or ``"fnt"``.
    """

    imu: ImuData
    frame_t: Array
    bearings: Array
    R_WB: Array
    p_W: Array
    v_W: Array
    features: Array
    bg: Array
    ba: Array
    noise: ImuNoise
    sigma_bearing: float
    gravity: float
    protocol: str

    def truth_modes(self, k: int) -> ObservableModes:
        """Observable modes of the truth at frame ``k``."""
        R = self.R_WB[k]
        return ObservableModes(F=(self.features - self.p_W[k]) @ R, V=R.T @ self.v_W[k], z=gravity_direction(R))

    def truth_state(self, k: int) -> FullState:
        """Full state of the truth at frame ``k``."""
        return FullState(r=self.p_W[k], v=self.v_W[k], R=self.R_WB[k], features=self.features,
                         ba=self.ba, bg=self.bg)


def _look_at(direction: Array, roll_about: float) -> Array:
    """``R_WB`` whose body z axis points along ``direction``, turned by ``roll_about`` about it."""
    z = direction / np.linalg.norm(direction)
    a = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(a, z)
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z])
    return R @ Exp([0.0, 0.0, roll_about])


def _pinhole_bearings(F_C: Array, sigma: float, rng: np.random.Generator) -> Array:
    """Noisy normalized coordinates from noisy bearing angles (NaN when behind the camera)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ang = np.arctan2(F_C[..., :2], F_C[..., 2:3]) + sigma * rng.standard_normal(F_C[..., :2].shape)
        y = np.tan(ang)
    off_axis = np.arctan2(np.linalg.norm(F_C[..., :2], axis=-1), F_C[..., 2])
    y[off_axis > np.deg2rad(PINHOLE_HALF_FOV_DEG)] = np.nan
    return y


def _sphere_bearings(F_C: Array, sigma: float, rng: np.random.Generator) -> Array:
    """Unit bearings rotated by a small random rotation with ``sigma`` [rad] per tangent axis."""
    mu = F_C / np.linalg.norm(F_C, axis=-1, keepdims=True)
    out = np.empty_like(mu)
    for idx in np.ndindex(mu.shape[:-1]):
        u = mu[idx]
        n = rng.standard_normal(3) * sigma
        n -= (n @ u) * u  # tangent perturbation: 2 dof with sigma each
        out[idx] = Exp(n) @ u
    return out


def _frames(rate_hz: float, duration: float) -> Array:
    """Camera times ``0, 1/rate, ...`` up to ``duration``, snapped to the IMU grid."""
    n = int(np.floor(duration * rate_hz + 1e-9))
    return np.round(np.arange(n + 1) / rate_hz * IMU_RATE_HZ) / IMU_RATE_HZ


def icra_scenario(seed: int, duration: float = 30.0, gravity: float = GRAVITY) -> Scenario:
    """ICRA 2011 Sec. VI.A scenario (module docstring); ``duration`` [s]."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(3)
    p0 = -rng.uniform(3.0, 6.0) * u / np.linalg.norm(u)
    R0 = _look_at(-p0, rng.uniform(-np.pi, np.pi))
    v0 = 0.3 * rng.standard_normal(3)
    traj = RandomMotionTrajectory.icra(duration=duration, seed=int(rng.integers(2**31)), p0=p0, v0=v0, R0=R0)
    imu, _, _ = simulate_imu(traj, IMU_RATE_HZ, ICRA_IMU_NOISE, random_walk=False, gravity=gravity,
                             seed=int(rng.integers(2**31)))
    frame_t = _frames(5.0, duration)
    st = traj.state(frame_t)
    features = np.zeros((1, 3))
    F_B = np.einsum("mji,mnj->mni", st.R_WB, features[None, :, :] - st.p_W[:, None, :])
    return Scenario(imu, frame_t, _pinhole_bearings(F_B, BEARING_SIGMA_RAD, rng), st.R_WB, st.p_W,
                    st.v_W, features, np.zeros(3), np.zeros(3), ICRA_IMU_NOISE, BEARING_SIGMA_RAD,
                    gravity, "icra")


def fnt_scenario(seed: int, duration: float = 10.0, gravity: float = GRAVITY,
                 extrinsic_error: bool = True) -> Scenario:
    """FnT 2013 Sec. 3.3.1-3.3.2 / 3.4.1 scenario with two features (module docstring)."""
    rng = np.random.default_rng(seed)
    traj = RandomMotionTrajectory.fnt(duration=duration, seed=int(rng.integers(2**31)))
    imu, _, _ = simulate_imu(traj, IMU_RATE_HZ, XSENS_MTX_NOISE, bg0=XSENS_MTX_BG, ba0=XSENS_MTX_BA,
                             random_walk=False, gravity=gravity, seed=int(rng.integers(2**31)))
    frame_t = _frames(10.0, duration)
    st = traj.state(frame_t)
    features = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 1.0]])
    F = np.einsum("mji,mnj->mni", st.R_WB, features[None, :, :] - st.p_W[:, None, :])
    if extrinsic_error:  # true camera pose T_BC = T_error, the filters assume identity
        T = FNT_EXTRINSIC_ERROR
        F = (F - T[:3, 3]) @ T[:3, :3]
    return Scenario(imu, frame_t, _sphere_bearings(F, BEARING_SIGMA_RAD, rng), st.R_WB, st.p_W,
                    st.v_W, features, XSENS_MTX_BG.copy(), XSENS_MTX_BA.copy(), XSENS_MTX_NOISE,
                    BEARING_SIGMA_RAD, gravity, "fnt")


def scenario(protocol: str, seed: int, duration: float | None = None) -> Scenario:
    """``icra_scenario`` or ``fnt_scenario`` by name (default durations 30 s and 10 s)."""
    if protocol == "icra":
        return icra_scenario(seed, 30.0 if duration is None else duration)
    if protocol == "fnt":
        return fnt_scenario(seed, 10.0 if duration is None else duration)
    raise VinkitError(f"protocol must be 'icra' or 'fnt', got {protocol!r}", source="--protocol")
