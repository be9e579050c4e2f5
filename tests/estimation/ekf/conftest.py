"""Fixtures of the EKF tests: noise-free scenarios built from ``vinkit.sim`` trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.datasets import ImuData
from vinkit.geometry import GRAVITY
from vinkit.sensors import ImuNoise
from vinkit.studies.ekf_scenarios import Scenario

#: Near-zero noise densities the filters assume on noise-free data (keeps P positive definite).
TINY_NOISE = ImuNoise(1e-7, 1e-6, 1e-9, 1e-8)


def readings(traj, rate_hz: float = 100.0):
    """Noise-free, unbiased IMU readings of ``traj`` just after each sample time.

    The papers' inputs are piecewise constant over each 100 Hz step; the reading of step ``k`` is
    the right limit at ``t_k``.
    """
    t = traj.sample_times(rate_hz)
    st = traj.state(np.minimum(t + 1e-9, traj.t_end))
    return t, st.omega_B, st.specific_force_B(GRAVITY)


def build_scenario(traj, features, frame_rate: float = 10.0, pinhole: bool = False) -> Scenario:
    """Noise-free scenario (IMU at 100 Hz, exact bearings at ``frame_rate``) of a trajectory."""
    t, gyro, accel = readings(traj)
    frame_t = t[:: int(round(100.0 / frame_rate))]
    st = traj.state(frame_t)
    F = np.einsum("mji,mnj->mni", st.R_WB, features[None] - st.p_W[:, None])
    if pinhole:
        b = F[..., :2] / F[..., 2:3]
        b[F[..., 2] <= 0] = np.nan
    else:
        b = F / np.linalg.norm(F, axis=-1, keepdims=True)
    return Scenario(ImuData(t, gyro, accel), frame_t, b, st.R_WB, st.p_W, st.v_W, features,
                    np.zeros(3), np.zeros(3), TINY_NOISE, 1e-4, GRAVITY, "test")


@pytest.fixture
def make_scenario():
    """:func:`build_scenario` as a fixture."""
    return build_scenario
