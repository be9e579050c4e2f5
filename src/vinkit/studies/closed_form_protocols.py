"""The papers' Monte Carlo protocols for the closed form: FnT 2013 Sec. 3.3 (Table 3.2), ICRA 2011 Sec. VI.

One trial = one random motion from :class:`vinkit.sim.RandomMotionTrajectory`, IMU samples from
:func:`vinkit.sim.simulate_imu`, bearings of random features with angular noise, one closed-form
solve, and the paper's error measures. :func:`run_trial` is a plain function of ``(protocol,
n_features, seed)`` so :func:`vinkit.sim.montecarlo.run_trials` can farm it out.

Choices the papers leave open (stated here and in the CLI output):

* FnT: ``n_i = 31`` images at 10 Hz (3 s; the paper states no window for Table 3.2, Sec. 3.4
  uses "the first 6 camera observations", which :mod:`vinkit.studies.closed_form_bounds` shows cannot fix the
  scale with this motion), bearings omnidirectional (the features fill a 1 m box around the start, some
  behind the camera), the solver assumes ``T_BS = I`` while the true camera pose is
  ``FNT_EXTRINSIC_ERROR``; Xsens MTx noise and constant biases uncorrected. The scale error is
  ``100 |s - 1|`` with ``s`` the least-squares ratio of estimated to true ranges.
* ICRA: one feature at the world origin, ``n_obs = 5`` observations every 0.2 s (0.8 s), initial
  position 1-3 m from the feature in a random direction, initial speed ``N(0, (0.5 m/s)^2)`` per
  axis, initial angular rate ``N(0, (10 deg/s)^2)``; no biases (the paper simulates none).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.geometry import Exp
from vinkit.geometry.so3 import Array
from vinkit.init.closed_form import ClosedFormSolver, imu_terms, roll_pitch_from_rotation
from vinkit.init.system import tangent_basis
from vinkit.sensors import ImuNoise
from vinkit.sim import RandomMotionTrajectory, simulate_imu
from vinkit.sim.presets import FNT_EXTRINSIC_ERROR, XSENS_MTX_BA, XSENS_MTX_BG, XSENS_MTX_NOISE

PROTOCOLS = ("fnt", "icra")


@dataclass(frozen=True)
class ProtocolSpec:
    """Numbers of one protocol (module docstring)."""

    cam_period: float
    n_images: int
    bearing_sigma_deg: float = 1.0
    imu_rate_hz: float = 100.0


SPECS = {"fnt": ProtocolSpec(cam_period=0.1, n_images=31), "icra": ProtocolSpec(cam_period=0.2, n_images=5)}


def noisy_bearings(P_C: Array, sigma: float, rng: np.random.Generator) -> Array:
    """Unit bearings of camera-frame points (..., 3) rotated by ``N(0, sigma^2)`` [rad] about two normal axes."""
    b = P_C / np.linalg.norm(P_C, axis=-1, keepdims=True)
    B = tangent_basis(b)
    n = sigma * rng.standard_normal(b.shape[:-1] + (2,))
    axis = np.einsum("...ak,...k->...a", B, n)
    flat = axis.reshape(-1, 3)
    out = np.stack([Exp(a) @ v for a, v in zip(flat, b.reshape(-1, 3), strict=True)])
    return out.reshape(b.shape)


def bearings_from_trajectory(traj, t_images: Array, f_W: Array, T_BS: Array) -> Array:
    """True camera-frame vectors (n_i, N_f, 3) from body poses of ``traj`` and camera pose ``T_BS``."""
    st = traj.state(np.asarray(t_images))
    R_WC = st.R_WB @ T_BS[:3, :3]
    p_WC = st.p_W + st.R_WB @ T_BS[:3, 3]
    return np.einsum("jba,jib->jia", R_WC, f_W[None] - p_WC[:, None])


def _fnt_setup(n_features: int, rng: np.random.Generator, seed: int, n_images: int):
    spec = SPECS["fnt"]
    duration = spec.cam_period * (n_images - 1) + 0.02
    traj = RandomMotionTrajectory.fnt(duration=duration, seed=seed)
    f_W = np.array([0.5, 0.5, 0.5]) + rng.uniform(-0.5, 0.5, (n_features, 3))
    return traj, f_W, XSENS_MTX_NOISE, XSENS_MTX_BG, XSENS_MTX_BA, FNT_EXTRINSIC_ERROR


#: ICRA Sec. VI.A per-sample noise 1 deg/s and 0.1 m/s^2 at 100 Hz, as densities.
ICRA_NOISE = ImuNoise(float(np.deg2rad(1.0)) * 0.1, 0.1 * 0.1, 0.0, 0.0)


def _icra_setup(n_features: int, rng: np.random.Generator, seed: int, n_images: int):
    spec = SPECS["icra"]
    duration = spec.cam_period * (n_images - 1) + 0.02
    direction = rng.standard_normal(3)
    p0 = rng.uniform(1.0, 3.0) * direction / np.linalg.norm(direction)
    traj = RandomMotionTrajectory.icra(
        duration=duration,
        seed=seed,
        p0=p0,
        v0=0.5 * rng.standard_normal(3),
        omega0=np.deg2rad(10.0) * rng.standard_normal(3),
    )
    f_W = np.zeros((n_features, 3)) + 0.2 * rng.standard_normal((n_features, 3)) * (np.arange(n_features) > 0)[:, None]
    return traj, f_W, ICRA_NOISE, np.zeros(3), np.zeros(3), np.eye(4)


def trial_world(protocol: str, n_features: int, seed: int, n_images: int | None = None):
    """The random world of one trial: ``(traj, f_W, noise, bg, ba, T_BS_true, t_images, rng)``.

    ``rng`` is the trial's generator, already advanced past the trajectory and features, so that
    :func:`simulate_trial` and :mod:`vinkit.studies.closed_form_bounds` see the same world for the same seed.
    """
    if protocol not in PROTOCOLS:
        raise VinkitError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")
    if int(n_features) < 1:
        raise VinkitError(f"n_features must be >= 1, got {n_features!r}")
    rng = np.random.default_rng([int(seed), 7])
    setup = _fnt_setup if protocol == "fnt" else _icra_setup
    spec = SPECS[protocol]
    n_images = spec.n_images if n_images is None else int(n_images)
    if n_images < 2:
        raise VinkitError(f"n_images must be >= 2, got {n_images}")
    traj, f_W, noise, bg, ba, T_BS_true = setup(int(n_features), rng, int(seed), n_images)
    return traj, f_W, noise, bg, ba, T_BS_true, spec.cam_period * np.arange(n_images), rng


def simulate_trial(protocol: str, n_features: int, seed: int, n_images: int | None = None):
    """Inputs and truth of one trial: ``(imu, t_images, bearings, truth)``.

    ``n_images`` overrides the protocol's number of images (module docstring).

    ``truth`` has ``V``, ``G`` (IMU frame at the first image), ``roll``, ``pitch`` [rad],
    ``lambdas`` (n_i, N_f) ranges [m] and ``features`` (N_f, 3) in the IMU frame.
    """
    traj, f_W, noise, bg, ba, T_BS_true, t_images, rng = trial_world(protocol, n_features, seed, n_images)
    spec = SPECS[protocol]
    imu, _, _ = simulate_imu(traj, spec.imu_rate_hz, noise, bg0=bg, ba0=ba, random_walk=False, seed=rng)
    P_C = bearings_from_trajectory(traj, t_images, f_W, T_BS_true)
    bearings = noisy_bearings(P_C, np.deg2rad(spec.bearing_sigma_deg), rng)
    return imu, t_images, bearings, trial_truth(traj, t_images, f_W, P_C)


def trial_truth(traj, t_images: Array, f_W: Array, P_C: Array) -> dict:
    """Truth of :func:`simulate_trial` from the world of :func:`trial_world` and camera vectors ``P_C``."""
    st = traj.state(t_images[:1])
    R0, p0 = st.R_WB[0], st.p_W[0]
    roll, pitch = roll_pitch_from_rotation(R0)
    return {
        "V": R0.T @ st.v_W[0],
        "G": R0.T @ np.array([0.0, 0.0, -9.81]),
        "roll": roll,
        "pitch": pitch,
        "lambdas": np.linalg.norm(P_C, axis=-1),
        "features": (f_W - p0) @ R0,
    }


def trial_errors(result, truth: dict) -> dict:
    """The papers' error measures for one solve (FnT Sec. 3.3.3, ICRA Sec. VI.B)."""
    lam_hat, lam = result.lambdas, truth["lambdas"]
    scale = float(np.sum(lam_hat * lam) / np.sum(lam * lam))
    d_true = np.linalg.norm(truth["features"][0])
    s_true = np.linalg.norm(truth["V"])
    return {
        "E_v": float(np.linalg.norm(result.V - truth["V"])),
        "E_scale_pct": 100.0 * abs(scale - 1.0),
        "E_roll_deg": abs(float(np.degrees(_wrap(result.roll - truth["roll"])))),
        "E_pitch_deg": abs(float(np.degrees(result.pitch - truth["pitch"]))),
        "E_dist_pct": 100.0 * abs(np.linalg.norm(result.features[0]) - d_true) / d_true,
        "E_speed_pct": 100.0 * abs(np.linalg.norm(result.V) - s_true) / s_true,
    }


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2.0 * np.pi) - np.pi)


def run_trial(
    protocol: str, n_features: int, seed: int, refine: bool = True, n_images: int | None = None
) -> dict:
    """One Monte Carlo trial: errors (:func:`trial_errors`) plus ``failed`` (0/1) and ``solvability``.

    The solver is the closed form of the papers (``|G| = g`` enforced, nominal ``T_BS = I``, no
    bias estimation, CPI Model 1), followed by the bearing refinement unless ``refine`` is False.
    A problem classified infinite counts as failed.
    """
    imu, t_images, bearings, truth = simulate_trial(protocol, n_features, seed, n_images)
    solver = ClosedFormSolver(bearing_sigma=np.deg2rad(SPECS[protocol].bearing_sigma_deg), refine=refine)
    try:
        res = solver.solve(imu.t, imu.gyro, imu.accel, t_images, bearings)
    except DegenerateProblemError as exc:
        nan = float("nan")
        out = dict.fromkeys(("E_v", "E_scale_pct", "E_roll_deg", "E_pitch_deg", "E_dist_pct", "E_speed_pct"), nan)
        return out | {"failed": 1, "solvability": "infinite", "reason": str(exc)[:200]}
    return trial_errors(res, truth) | {"failed": 0, "solvability": res.solvability, "reason": ""}


def outlier_trial(fraction: float, seed: int, n_features: int = 50, n_images: int = 8) -> dict:
    """FnT Table 4.1 analogue: ``N_f = 50`` features in ``n_i = 8`` images, a ``fraction`` of wrong
    associations in the last image (each replaced by another feature's bearing), histogram voting.

    Returns missed inliers ``MI_*`` and false inliers ``FI_*`` [%] for the speed histograms
    (``V``), the attitude ones (``rp``) and all five (``all``).
    """
    from vinkit.init.outliers import (
        ATTITUDE,
        QUANTITIES,
        SPEED,
        histogram_vote,
        single_feature_values,
    )

    if not 0.0 <= fraction < 1.0:
        raise VinkitError(f"fraction must be in [0, 1), got {fraction!r}")
    rng = np.random.default_rng([int(seed), 11])
    traj, f_W, noise, bg, ba, T_BS_true = _fnt_setup(n_features, rng, int(seed), n_images)
    spec = SPECS["fnt"]
    t_images = spec.cam_period * np.arange(n_images)
    imu, _, _ = simulate_imu(traj, spec.imu_rate_hz, noise, bg0=bg, ba0=ba, random_walk=False, seed=rng)
    P_C = bearings_from_trajectory(traj, t_images, f_W, T_BS_true)
    bearings = noisy_bearings(P_C, np.deg2rad(spec.bearing_sigma_deg), rng)
    n_out = int(round(fraction * n_features))
    outliers = np.zeros(n_features, dtype=bool)
    outliers[rng.choice(n_features, n_out, replace=False)] = True
    last = bearings[-1].copy()
    for i in np.flatnonzero(outliers):
        other = rng.choice(np.delete(np.arange(n_features), i))
        last[i] = bearings[-1, other]
    bearings[-1] = last
    solver = ClosedFormSolver(bearing_sigma=np.deg2rad(spec.bearing_sigma_deg))
    terms = imu_terms(imu.t, imu.gyro, imu.accel, t_images)
    values, solved = single_feature_values(solver, terms, bearings)
    out = {}
    for name, use in (("V", SPEED), ("rp", ATTITUDE), ("all", QUANTITIES)):
        vote = histogram_vote(values, solved, use)
        inl = ~outliers
        out[f"MI_{name}"] = 100.0 * float(np.mean(~vote.inliers[inl])) if inl.any() else np.nan
        out[f"FI_{name}"] = 100.0 * float(np.mean(vote.inliers[outliers])) if outliers.any() else np.nan
    return out
