"""Settings of the sliding-window VIO (defaults: the CPI paper's EuRoC setup, Sec. 7.1.1)."""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vinkit.errors import VinkitError
from vinkit.estimation.vio.window import CALIB_GROUPS

MODELS = ("cpi1", "cpi2", "discrete")
_POSITIVE = ("rel_error_tol", "max_reproj_px", "min_depth", "max_depth", "rho_prior_sigma", "imu_noise_scale",
             "init_sigma_tilt", "init_sigma_yaw", "init_sigma_p", "init_sigma_v", "init_sigma_bg",
             "init_sigma_ba", "calib_sigma_rot", "calib_sigma_trans", "calib_sigma_td", "calib_sigma_focal",
             "calib_sigma_center", "calib_sigma_dist", "slam_depth_sigma", "slam_gate_sigma", "dynamic_sigma_tilt", "dynamic_sigma_v", "dynamic_sigma_bg", "init_window_s",
             "gravity", "max_speed")


@dataclass
class VioConfig:
    """Sliding-window VIO parameters.

    Attributes:
        model: preintegration model, ``cpi1`` / ``cpi2`` (CPI Model 1 / 2) or ``discrete``.
        inertial_window: number of newest frames with full 15-DoF states (paper: 6).
        pose_window: number of older pose-only clones (paper: 8).
        sigma_px: feature measurement noise [px] (converted with the focal length).
        calib_cauchy_k: the Cauchy scale instead of ``cauchy_k`` while calibration states are
            estimated (``calibrate``): the file's calibration is wrong by assumption, and until the
            states converge its systematic residuals must weigh as outliers. Measured on issue
            16's udel_gore study (stereo, all groups from a file off by 2 deg, 3 cm, 1 %, 8 ms):
            ATE 0.031 m at 2, 207 m at 3, 30 m at 4 (``scripts/vio_results.md``).
        noise_in_image: ``sigma_px`` is white noise in the raw (distorted) image, as a front end
            measures it: each undistorted normalized residual is whitened by the projection's
            Jacobian at its measurement (the first-order pixel error), which at the edge of the
            EuRoC lenses is up to 2x the isotropic ``sigma_px / focal`` (needs the cameras'
            calibrations; ``scripts/vio_results.md``, "Pixel noise in the image"). False: isotropic
            in normalized coordinates (the model before 2026-12-22).
        cauchy_k: Cauchy loss scale in units of ``sigma_px`` (``None``: quadratic). At 4 the loss
            keeps 98.8 % of the quadratic's efficiency on Gaussian pixel noise (92.6 % at 2), and
            bounds what a wrong association can pull. Measured with the default window
            (``scripts/vio_results.md``, "Robust loss scale"): 2 -> 4 lowers the simulated ATE
            by 13-20 % on issue 19's rows. Larger values (8, or quadratic) lose on the real
            30 s tracks.
        max_iterations: Levenberg–Marquardt iterations per window.
        rel_error_tol: the window optimization stops when an iteration lowers the cost by less
            than this fraction.
        visual_factor: the GTSAM reference path's visual factors (``solver="gtsam"`` only):
            ``track`` (one ``CustomFactor`` per feature track, Cauchy applied per observation
            inside) or ``observation`` (one ``CustomFactor`` per observation with GTSAM's
            ``noiseModel.Robust`` Cauchy; same cost, slower). The native solver always evaluates
            whole tracks.
        solver: ``schur`` (the native Gauss–Newton/LM on the window store, compiled kernels,
            landmarks eliminated analytically, :mod:`vinkit.estimation.vio.solver`) or ``gtsam``
            (``gtsam.LevenbergMarquardtOptimizer`` on the same factors,
            :mod:`vinkit.estimation.vio.reference`, the reference).
        min_track_frames: distinct frames a monocular track needs before it enters the window
            (a stereo-matched track needs 2).
        max_reproj_px: observations of an optimized landmark beyond this error [px] remove it.
        gate_px: a new observation of a window landmark further than this [px] from where the
            IMU-predicted pose puts it is dropped (its track goes on); ``None``: no gate.
        min_depth, max_depth: accepted landmark depth in its anchor camera [m].
        rho_prior_sigma: std [1/m] of a weak prior on each new landmark's inverse depth (keeps
            zero-parallax landmarks, e.g. while the rig is at rest, well posed).
        imu_noise_scale: factor on the IMU noise densities (unmodelled vibration, timing).
        imu_sampling: how the preintegration reads the IMU samples: ``linear`` (point samples of
            a signal linear between them, each interval at its midpoint; the default) or ``hold``
            (each sample held until the next, CPI Sec. 4.2.1; :mod:`vinkit.imu.preintegrator`).
            Holding reads the signal dt/2 early, an error of order dt that dominated the VIO's
            error on fast motion (``scripts/vio_results.md``: udel_gore noise-free 3.5 cm -> 1.3 mm
            ATE; the real 30 s tracks 4.08 -> 3.45 cm).
        init_sigma_tilt, init_sigma_yaw: std [rad] of the initial orientation prior (roll/pitch
            from gravity; yaw fixes the gauge).
        init_sigma_p, init_sigma_v: std [m], [m/s] of the initial position/velocity prior.
        init_sigma_bg, init_sigma_ba: std [rad/s], [m/s^2] of the initial bias prior.
        accel_bias: a known accelerometer bias [m/s^2] (IMU frame), e.g. the final estimate of an
            earlier run with motion on the same IMU; the mean of the initial ``b_a`` prior and what
            the static initialization subtracts before taking gravity (at rest the bias and the
            tilt cannot be told apart, so without it the tilt error is ``|b_a,horizontal| / g``).
            None: zero.
        dynamic_sigma_tilt, dynamic_sigma_v, dynamic_sigma_bg: the same prior sigmas when the
            closed-form (in-motion) initialization gives the start.
        init_window_s: window of the closed-form initialization [s].
        init_ransac_px: Sampson-distance limit [px] of the gyro-aided 2-point RANSAC that removes
            wrong associations from the closed-form window before it is solved
            (:func:`vinkit.vision.ransac.consistent_tracks`); ``None``: no test.
        init_attempts: closed-form windows tried one after the other (a start that is almost at
            rest, without detectable rest, has too little parallax and excitation: later windows
            with more motion solve).
        gravity: gravity magnitude [m/s^2].
        max_speed: a speed estimate above this [m/s] (or a non-finite state) is a divergence.
        max_restarts: re-initializations after a divergence (static where the rig rests, else the
            closed form on the next windows; from the last good position and yaw) before the run
            stops with the error; 0 stops at the first.
        covariance: also compute each new frame's marginal pose covariance (for NEES; costs one
            more elimination per frame).
        record_landmarks: also return each frame's in-window landmarks in W (for recordings).
        calibrate: calibration groups estimated online as window states (issue 16), comma
            separated: ``extrinsics`` (every camera's ``T_BS``), ``time-offset`` (camera-IMU
            ``t_d``), ``intrinsics`` (every camera's ``fu, fv, cu, cv`` and distortion; the
            residuals are then raw pixels, CPI eq. 104); empty: the calibration file is exact.
        calib_sigma_rot, calib_sigma_trans, calib_sigma_td: std [rad], [m], [s] of the prior that
            the calibration file puts on the estimated groups; calib_sigma_focal (relative, 0.02 =
            2 % of the focal length), calib_sigma_center [px] and calib_sigma_dist (each distortion
            coefficient) the same for the intrinsics.
        calib_passes: with ``calibrate``, run the whole recording this many times, each pass
            from the calibration the previous one ended with (:func:`~.pipeline.run_vio`).
        slam_landmarks: at most this many long-lived landmarks kept as states across
            marginalizations (OpenVINS' SLAM features; :class:`~.window.WindowStore`): a landmark
            of the frame about to leave the window that is still tracked stays, re-anchored,
            instead of being marginalized with the frame; 0: every landmark leaves with its
            anchor frame (a 1.4 s memory).
        slam_depth_sigma: a landmark becomes long-lived only once the relative std of its inverse
            depth given the poses is below this (its Jacobians stay at that first estimate).
        slam_gate_sigma: an observation of a long-lived landmark whose residual exceeds this many
            ``sigma_px`` (either component, after the optimization) is dropped. 3 lowers the ATE
            with 20 % wrong associations (V1_01 stereo 0.026 -> 0.021 m) but raises it on clean
            data (issue 19's OpenVINS rows: 3 of 6 at or below OpenVINS instead of 5), so the
            default is the window landmarks' 10 (``scripts/vio_results.md``).
    """

    model: str = "cpi2"
    inertial_window: int = 6
    pose_window: int = 8
    sigma_px: float = 1.0
    cauchy_k: float | None = 4.0
    calib_cauchy_k: float | None = 2.0
    noise_in_image: bool = True
    max_iterations: int = 4
    rel_error_tol: float = 1e-4
    visual_factor: str = "track"
    solver: str = "schur"
    min_track_frames: int = 3
    max_reproj_px: float = 10.0
    gate_px: float | None = 40.0
    min_depth: float = 0.1
    max_depth: float = 80.0
    rho_prior_sigma: float = 5.0
    imu_noise_scale: float = 1.0
    imu_sampling: str = "linear"
    init_sigma_tilt: float = 0.02
    init_sigma_yaw: float = 1e-4
    init_sigma_p: float = 1e-4
    init_sigma_v: float = 0.02
    init_sigma_bg: float = 2e-3
    init_sigma_ba: float = 0.1
    accel_bias: tuple[float, float, float] | None = None
    dynamic_sigma_tilt: float = 0.03
    dynamic_sigma_v: float = 0.1
    dynamic_sigma_bg: float = 5e-3
    init_window_s: float = 1.0
    init_ransac_px: float | None = 6.0
    init_attempts: int = 30
    gravity: float = 9.81
    max_speed: float = 50.0
    max_restarts: int = 3
    covariance: bool = False
    record_landmarks: bool = False
    calibrate: str = ""
    calib_sigma_rot: float = 0.05
    calib_sigma_trans: float = 0.05
    calib_sigma_td: float = 0.02
    calib_sigma_focal: float = 0.02
    calib_sigma_center: float = 10.0
    calib_sigma_dist: float = 0.05
    calib_passes: int = 1
    slam_landmarks: int = 60
    slam_depth_sigma: float = 0.1
    slam_gate_sigma: float = 10.0

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise VinkitError(f"--model must be one of {', '.join(MODELS)}, got {self.model!r}")
        if self.visual_factor not in ("track", "observation"):
            raise VinkitError(f"visual_factor must be 'track' or 'observation', got {self.visual_factor!r}")
        if self.imu_sampling not in ("hold", "linear"):
            raise VinkitError(f"imu_sampling must be 'hold' or 'linear', got {self.imu_sampling!r}")
        if self.solver not in ("schur", "gtsam"):
            raise VinkitError(f"solver must be 'schur' or 'gtsam', got {self.solver!r}")
        if self.inertial_window < 2 or self.pose_window < 0:
            raise VinkitError(
                f"inertial_window must be >= 2 and pose_window >= 0, got {self.inertial_window}, "
                f"{self.pose_window}"
            )
        if self.accel_bias is not None and (len(self.accel_bias) != 3 or not all(
                np.isfinite(b) and abs(b) < 5.0 for b in self.accel_bias)):
            raise VinkitError(f"--accel-bias must be three finite values in m/s^2 (|b| < 5), got {self.accel_bias}")
        if self.sigma_px <= 0 or any(k is not None and k <= 0 for k in (self.cauchy_k, self.calib_cauchy_k)):
            raise VinkitError(f"sigma_px, cauchy_k and calib_cauchy_k must be > 0, got {self.sigma_px}, "
                              f"{self.cauchy_k}, {self.calib_cauchy_k}")
        for name in _POSITIVE:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
                raise VinkitError(f"{name} must be a finite number > 0, got {value!r}")
        if self.max_depth <= self.min_depth:
            raise VinkitError(f"max_depth must exceed min_depth, got {self.max_depth} <= {self.min_depth}")
        for name in ("init_ransac_px", "gate_px"):
            if getattr(self, name) is not None and not getattr(self, name) > 0:
                raise VinkitError(f"{name} must be > 0 [px] or None, got {getattr(self, name)}")
        if self.init_attempts < 1:
            raise VinkitError(f"init_attempts must be >= 1, got {self.init_attempts}")
        if not (isinstance(self.max_restarts, int) and self.max_restarts >= 0):
            raise VinkitError(f"max_restarts must be a whole number >= 0, got {self.max_restarts!r}")
        if not (isinstance(self.calib_passes, int) and self.calib_passes >= 1):
            raise VinkitError(f"calib_passes must be a whole number >= 1, got {self.calib_passes!r}")
        if not (isinstance(self.slam_landmarks, int) and self.slam_landmarks >= 0):
            raise VinkitError(f"slam_landmarks must be a whole number >= 0, got {self.slam_landmarks!r}")
        if self.slam_landmarks and self.solver != "schur":
            raise VinkitError("slam_landmarks > 0 needs the native solver (solver='schur'); the GTSAM reference "
                              "graph has no long-lived landmarks: set slam_landmarks=0 with solver='gtsam'")
        if self.calibration_groups() and self.solver != "schur":
            raise VinkitError("--calibrate needs the native solver (solver='schur')")
        if self.max_iterations < 1 or self.min_track_frames < 2:
            raise VinkitError(f"max_iterations must be >= 1 and min_track_frames >= 2, got "
                              f"{self.max_iterations}, {self.min_track_frames}")

    def calibration_groups(self) -> tuple[str, ...]:
        """The groups of :attr:`calibrate`, validated (``VinkitError`` names an unknown one)."""
        groups = tuple(g.strip() for g in self.calibrate.split(",") if g.strip())
        for g in groups:
            if g not in CALIB_GROUPS:
                raise VinkitError(f"--calibrate: unknown group {g!r}; the groups are {', '.join(CALIB_GROUPS)}")
        return groups

    @property
    def robust_k(self) -> float | None:
        """The Cauchy scale the window uses: :attr:`calib_cauchy_k` while calibrating, else
        :attr:`cauchy_k`."""
        return self.calib_cauchy_k if self.calibration_groups() else self.cauchy_k

    # ----------------------------------------------------------------------- YAML estimator file
    def to_dict(self) -> dict:
        """Every field by name (tuples as lists): the content of an estimator YAML file."""
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in dataclasses.fields(self)}

    def to_yaml(self) -> str:
        """:meth:`to_dict` as YAML, one field per line in declaration order."""
        import yaml

        return yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=False)

    @classmethod
    def from_yaml(cls, path: str | Path, **overrides) -> VioConfig:
        """A config from an estimator YAML file (any subset of the fields; the rest default), then
        ``overrides``. Unknown fields, values of the wrong type and invalid values raise
        :class:`VinkitError` naming the file (and line) and the field."""
        import yaml

        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8", errors="replace")
        except OSError as exc:
            raise VinkitError(f"cannot read the estimator file: {exc.strerror}", source=path) from None
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            raise VinkitError(f"not valid YAML ({getattr(exc, 'problem', exc)})", source=path,
                              line=mark.line + 1 if mark else None) from None
        doc = {} if doc is None else doc
        if not isinstance(doc, dict):
            raise VinkitError("expected a mapping of VioConfig fields (name: value)", source=path)
        lines = {key: i + 1 for i, raw in enumerate(text.splitlines())
                 for key in doc if raw.split(":", 1)[0].strip() == str(key)}
        hints = typing.get_type_hints(cls)
        values = {}
        for key, value in doc.items():
            if key not in hints:
                raise VinkitError(f"unknown field {key!r}; the fields are {', '.join(hints)}",
                                  source=path, line=lines.get(key))
            values[key] = _coerce(value, hints[key], key, path, lines.get(key))
        values.update(overrides)
        return cls(**values)


def _coerce(value, hint, key: str, path: Path, line: int | None):
    """``value`` as the field's type (``int`` accepted for ``float``; a list of 3 for tuples)."""
    def bad():
        return VinkitError(f"field {key!r} expects {_type_name(hint)}, got {value!r}", source=path, line=line)

    args = typing.get_args(hint)
    if value is None:
        if type(None) in args:
            return None
        raise bad()
    if type(None) in args:  # X | None
        hint = next(a for a in args if a is not type(None))
    origin = typing.get_origin(hint)
    if origin is tuple:
        if not isinstance(value, list | tuple) or len(value) != len(typing.get_args(hint)):
            raise bad()
        return tuple(_coerce(v, t, key, path, line) for v, t in zip(value, typing.get_args(hint), strict=True))
    if hint is bool:
        if not isinstance(value, bool):
            raise bad()
        return value
    if hint is float and isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    if hint in (int, str) and isinstance(value, hint) and not isinstance(value, bool):
        return value
    raise bad()


def _type_name(hint) -> str:
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        return " or ".join(_type_name(a) for a in typing.get_args(hint))
    if typing.get_origin(hint) is tuple:
        return f"a list of {len(typing.get_args(hint))} numbers"
    return "null" if hint is type(None) else getattr(hint, "__name__", str(hint))
