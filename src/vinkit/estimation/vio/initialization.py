"""Initialization of the VIO: from a rest interval found automatically in the IMU data, or in
motion from the closed-form VI-SfM solver (``vinkit.init``, Martinelli FnT eq. 3.5–3.10).

Static:
At rest (CONVENTIONS: ``a_m = R_WB^T (a_W - g_W) + b_a + n_a`` with ``a_W = 0``) the mean specific
force is ``R_WB^T [0, 0, g]`` (plus the accelerometer bias, which is not separable from tilt here
and is taken as zero with a loose prior), and the mean angular rate is the gyroscope bias. Roll and
pitch follow from the gravity direction; yaw and position are unobservable and set to zero
(the window's gauge prior holds them).

Dynamic: the solver, run on the first ``window_s`` of camera-0 tracks (features seen in every
image), returns the velocity ``V`` and gravity ``G`` in the IMU frame at the first image and the
gyroscope bias (refined on the bearings). ``R_WB`` is the zero-yaw rotation that maps ``-G`` onto
``+z_W`` and ``v_W = R_WB V``. A window whose solution is degenerate or implausible
(``|V| > max_speed``, residual above ``max_residual``) or fails its chi-square test against the
bearing noise (:meth:`vinkit.init.ClosedFormResult.chi_square`: a residual only twice the noise
over ~500 bearings is a wrong solution, e.g. |V| 10x the truth) is reported and the next window
is tried; no state is ever made up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vinkit.datasets.inspect import rest_at
from vinkit.datasets.types import FeatureTracks, ImuData
from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.estimation.vio.window import NavState
from vinkit.geometry import GRAVITY, Exp
from vinkit.geometry.so3 import Array

__all__ = [
    "DynamicInit",
    "StaticInit",
    "dynamic_initialization",
    "gravity_aligned_rotation",
    "static_initialization",
]


@dataclass
class StaticInit:
    """Result of :func:`static_initialization`: the state and the rest interval used [s]."""

    state: NavState
    interval: tuple[float, float]
    accel_norm: float


def gravity_aligned_rotation(f_B: Array) -> Array:
    """``R_WB`` with zero yaw mapping the mean specific force ``f_B`` [m/s^2] onto ``+z_W``.

    The smallest rotation taking ``f_B/|f_B|`` to ``z`` gives ``R_BW``'s tilt; its yaw about
    ``z_W`` is then removed so that the body x axis projects onto the world x axis.
    """
    f = np.asarray(f_B, float) / np.linalg.norm(f_B)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(f, z)
    s, c = np.linalg.norm(axis), float(f @ z)
    R = Exp(axis / s * np.arctan2(s, c)) if s > 1e-12 else (np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0]))
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return Exp([0.0, 0.0, -yaw]) @ R


def static_initialization(imu: ImuData, t_start: float, max_lead_s: float = 0.5,
                          accel_bias: Array | None = None) -> StaticInit:
    """State at ``t_start`` [s] from the rest interval that contains it.

    Gravity is the mean specific force minus ``accel_bias`` [m/s^2] (a calibration; zero when
    None): at rest the accelerometer bias and the tilt are indistinguishable.

    The rest interval and its mean readings come from :func:`vinkit.datasets.inspect.rest_at`
    (vibration-robust block statistics, edges trimmed). It must contain ``t_start`` (or begin at
    most ``max_lead_s`` after it, for a rig that is still while the first images arrive).

    Raises:
        DegenerateProblemError: when the rig is not at rest around ``t_start``.
    """
    rest = rest_at(imu, t_start, max_lead_s=max_lead_s)
    if rest is not None:
        ba = np.zeros(3) if accel_bias is None else np.asarray(accel_bias, float)
        R = gravity_aligned_rotation(rest.accel_mean - ba)
        state = NavState(R, np.zeros(3), np.zeros(3), rest.gyro_mean, ba)
        return StaticInit(state, (float(rest.t0), float(rest.t1)), float(np.linalg.norm(rest.accel_mean)))
    raise DegenerateProblemError(
        f"the IMU is not at rest around the first frame (t = {t_start:.3f} s): no static interval "
        "of >= 1 s found there, so the static initialization cannot be used"
    )


@dataclass
class DynamicInit:
    """Result of :func:`dynamic_initialization`: the state at ``t`` [s] and what was tried."""

    state: NavState
    t: float
    residual_rms: float
    solvability: str
    attempts: list[str]


def dynamic_initialization(
    imu: ImuData,
    tracks: FeatureTracks,
    t_origin_ns: int,
    T_BS: Array,
    t_start: float,
    gravity: float = GRAVITY,
    window_s: float = 1.0,
    max_images: int = 8,
    max_features: int = 40,
    max_attempts: int = 5,
    max_speed: float = 10.0,
    max_residual: float = 0.01,
    accel_bias: Array | None = None,
    bearing_sigma: float | None = None,
    alpha: float = 1e-3,
    ransac_threshold: float | None = None,
) -> DynamicInit:
    """Closed-form initialization on the first window at or after ``t_start`` that solves.

    Args:
        imu: IMU samples; tracks: feature tracks (camera 0 is used); t_origin_ns: their origin.
        T_BS: camera-0 pose in the body frame. window_s: window length [s]; max_images,
            max_features: subsampling of the window (evenly spread images, longest tracks).
        max_attempts: windows tried, each starting where the previous one ended.
        max_speed [m/s], max_residual [rad]: plausibility limits of a solution.
        accel_bias: known accelerometer bias [m/s^2] the window is integrated with (None: zero).
        bearing_sigma: bearing noise [rad per axis] of the tracks; when given, a solution whose
            chi-square test fails at significance ``alpha`` is rejected.
        ransac_threshold: when given [normalized units], tracks that fail the gyro-aided 2-point
            RANSAC (FnT Sec. 4.3.2) between any two consecutive images of the window are removed
            before the solve (:func:`vinkit.vision.ransac.consistent_tracks`, rotations from the
            gyroscope with zero bias): one wrong association spoils the whole closed form.

    Raises:
        DegenerateProblemError: no window gave a plausible solution; the message lists why each
            attempt failed.
    """
    from vinkit.init import ClosedFormSolver
    from vinkit.init.windows import track_window

    solver = ClosedFormSolver(gravity=gravity, T_BS=T_BS, model="cpi1", estimate_gyro_bias=True)
    feature_filter = None
    if ransac_threshold is not None:
        from vinkit.vision.frontend import gyro_camera_rotations
        from vinkit.vision.ransac import consistent_tracks

        def feature_filter(win) -> np.ndarray:
            rotations = gyro_camera_rotations(imu, win.t_images, None, T_BS)[1:]
            return consistent_tracks(win.xy, rotations, ransac_threshold)
    attempts: list[str] = []
    t0 = t_start
    t_last = float(np.max(tracks.t_ns) - t_origin_ns) * 1e-9 if len(tracks) else t_start
    for _ in range(max_attempts):
        if t0 >= t_last:  # no frame left to build a window of (never list windows past the data)
            break
        try:
            win = track_window(tracks, t_origin_ns, t0, window_s, max_images, max_features,
                               feature_filter=feature_filter)
        except VinkitError as exc:
            attempts.append(f"[{t0:.2f}, {t0 + window_s:.2f}] s: {exc}")
            t0 += window_s
            continue
        res, why = _try_window(solver, imu, win, accel_bias, max_speed, max_residual, bearing_sigma, alpha)
        if why is not None:
            attempts.append(f"[{t0:.2f}, {t0 + window_s:.2f}] s: {why}")
            t0 += window_s
            continue
        R = gravity_aligned_rotation(-np.asarray(res.G))
        bg = np.zeros(3) if res.bias_gyro is None else np.asarray(res.bias_gyro, float)
        ba = res.bias_accel if res.bias_accel is not None else accel_bias
        ba = np.zeros(3) if ba is None else np.asarray(ba, float)
        state = NavState(R, np.zeros(3), R @ np.asarray(res.V, float), bg, ba)
        return DynamicInit(state, float(win.t_images[0]), float(res.residual_rms), res.solvability, attempts)
    raise DegenerateProblemError(
        "closed-form initialization failed on every window: " + "; ".join(attempts))


def _try_window(solver, imu: ImuData, win, accel_bias, max_speed: float, max_residual: float,
                bearing_sigma: float | None, alpha: float):
    """``(result, None)`` for a plausible solution of the window, else ``(None, why not)``."""
    try:
        res = solver.solve(imu.t, imu.gyro, imu.accel, win.t_images, win.xy, ba=accel_bias)
    except VinkitError as exc:  # includes DegenerateProblemError / InfiniteSolutionsError
        return None, str(exc)
    speed = float(np.linalg.norm(res.V))
    if speed > max_speed or not res.residual_rms < max_residual:
        return None, f"implausible solution (|V| = {speed:.2f} m/s, residual {res.residual_rms:.2e} rad)"
    test = res.chi_square(bearing_sigma) if bearing_sigma is not None else None
    if test is not None and not test.passes(alpha):
        return None, (f"the solution fails its chi-square test (chi2 {test.stat:.0f} for {test.dof} dof, "
                      f"p = {test.p_value:.1e}; residual {res.residual_rms:.2e} rad vs bearing noise "
                      f"{bearing_sigma:.2e} rad; |V| = {speed:.2f} m/s)")
    return res, None
