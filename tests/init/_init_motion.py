"""Analytic motions and exact closed-form inputs for the init tests (independent of vinkit.imu).

``alpha_j`` and ``R_0j`` are computed from the poses by their definition (FnT eq. 3.2):
``alpha_j = R_W0^T (p_j - p_0 - v_0 t_j - g_W t_j^2 / 2)``, ``R_0j = R_W0^T R_Wj``.
"""

from __future__ import annotations

import numpy as np

from vinkit.geometry import Exp, gravity_vector, make_T
from vinkit.init import ImuTerms

G_W = gravity_vector(9.81)


def varying(t):
    """Position, velocity, rotation of a smooth motion with time-varying acceleration."""
    p = np.array([0.4 * np.sin(1.3 * t) + 0.3 * t, 0.5 * np.cos(0.9 * t) - 0.2 * t**2, 0.3 * np.sin(2.1 * t)])
    v = np.array([0.52 * np.cos(1.3 * t) + 0.3, -0.45 * np.sin(0.9 * t) - 0.4 * t, 0.63 * np.cos(2.1 * t)])
    R = Exp([0.1 + 0.3 * np.sin(t), -0.2 + 0.25 * t, 0.4 * np.cos(0.7 * t)])
    return p, v, R


def constant_acceleration(t, a=(0.4, -0.3, 0.2)):
    p = np.array([0.1, 0.2, 0.3]) + np.array([0.3, 0.1, -0.2]) * t + 0.5 * np.asarray(a) * t**2
    v = np.array([0.3, 0.1, -0.2]) + np.asarray(a) * t
    return p, v, Exp([0.1 + 0.3 * t, -0.2 + 0.2 * t, 0.3 - 0.4 * t])


def constant_velocity(t):
    return constant_acceleration(t, a=(0.0, 0.0, 0.0))


T_BS_TEST = make_T(Exp([0.02, -0.03, 1.55]), [0.05, -0.02, 0.01])


def exact_problem(motion, n_images, n_features, duration=1.0, T_BS=None, seed=0):
    """(terms, bearings (n_i, N_f, 3), truth dict) for ``motion`` sampled at ``n_images`` times."""
    rng = np.random.default_rng(seed)
    T_BS = np.eye(4) if T_BS is None else T_BS
    t = np.linspace(0.0, duration, n_images)
    states = [motion(tj) for tj in t]
    p0, v0, R0 = states[0]
    R_BC, p_BC = T_BS[:3, :3], T_BS[:3, 3]
    # Features 2-5 m in front of the first camera.
    R_WC0, p_WC0 = R0 @ R_BC, p0 + R0 @ p_BC
    f_C = np.column_stack([rng.uniform(-1, 1, n_features), rng.uniform(-1, 1, n_features), rng.uniform(2, 5, n_features)])
    f_W = p_WC0 + f_C @ R_WC0.T
    R = np.stack([R0.T @ Rj for (_, _, Rj) in states])
    alpha = np.stack([R0.T @ (pj - p0 - v0 * tj - 0.5 * G_W * tj**2) for tj, (pj, _, _) in zip(t, states, strict=True)])
    bearings = np.empty((n_images, n_features, 3))
    ranges = np.empty((n_images, n_features))
    for j, (pj, _, Rj) in enumerate(states):
        R_WC, p_WC = Rj @ R_BC, pj + Rj @ p_BC
        d = (f_W - p_WC) @ R_WC
        ranges[j] = np.linalg.norm(d, axis=1)
        bearings[j] = d / ranges[j][:, None]
    truth = {
        "V": R0.T @ v0,
        "G": R0.T @ G_W,
        "features": (f_W - p0) @ R0,
        "lambdas": ranges,
        "R0": R0,
    }
    return ImuTerms(t, R, alpha), bearings, truth
