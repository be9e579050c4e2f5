"""Cramer-Rao bounds of the papers' closed-form Monte Carlo trials (FnT 2013 Sec. 3.3, ICRA 2011 Sec. VI).

The bound itself is :func:`vinkit.init.bounds.cramer_rao`; this module builds its exact inputs for
one trial of :mod:`vinkit.studies.closed_form_protocols`: the same trajectory and features as the
trial of the same seed, an exact IMU (no noise, no bias) and exact extrinsics.
"""

from __future__ import annotations

import numpy as np

from vinkit.init.bounds import cramer_rao
from vinkit.init.closed_form import imu_terms
from vinkit.sensors import ImuNoise
from vinkit.sim import simulate_imu
from vinkit.studies import closed_form_protocols as protocols


def protocol_bound(protocol: str, n_features: int, seed: int, n_images: int | None = None) -> dict:
    """Cramer-Rao bound of one Monte Carlo trial of :mod:`vinkit.studies.closed_form_protocols` (same
    seed = same trajectory and features), with an exact IMU and exact extrinsics (module docstring)."""
    traj, f_W, *_, t_images, _ = protocols.trial_world(protocol, n_features, seed, n_images)
    truth = protocols.trial_truth(traj, t_images, f_W, protocols.bearings_from_trajectory(traj, t_images, f_W, np.eye(4)))
    exact, _, _ = simulate_imu(traj, 1000.0, ImuNoise(0.0, 0.0, 0.0, 0.0), random_walk=False, seed=0)
    terms = imu_terms(exact.t, exact.gyro, exact.accel, t_images)
    sigma = np.deg2rad(protocols.SPECS[protocol].bearing_sigma_deg)
    return cramer_rao(terms, np.eye(4), truth["G"], truth["V"], truth["features"], sigma).as_dict()
