"""Run the sliding-window VIO over a recording: input loading, initialization, the frame loop.

Inputs are an EuRoC-layout folder with ``mav0/features.csv`` (real or simulated; stereo when the
tracks have camera-1 rows) or the real-tracks CSV of ``euroc_v101_tracks30s``. Ground truth, if the
recording has one, is never read here.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vinkit.datasets.recording import RecordingOptions
from vinkit.datasets.rosbag import is_bag
from vinkit.datasets.types import FeatureTracks, ImuData, PoseTrajectory, ns_to_s
from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.estimator import FrameEstimate, SlidingWindowVio
from vinkit.estimation.vio.factors import CameraExtrinsics
from vinkit.estimation.vio.initialization import dynamic_initialization, static_initialization
from vinkit.estimation.vio.window import NavState
from vinkit.geometry import Exp, Log
from vinkit.geometry.so3 import Array
from vinkit.sensors import EUROC_IMU_NOISE, CameraCalibration, ImuNoise

__all__ = ["VioInput", "VioResult", "load_input", "run_vio"]

INIT_METHODS = ("auto", "static", "dynamic", "given")
TIMING_KEYS = ("initialization", "preintegration", "features", "optimization", "marginalization")


@dataclass
class VioInput:
    """What the VIO consumes: IMU, its noise, feature tracks, camera calibrations."""

    imu: ImuData
    noise: ImuNoise
    features: FeatureTracks
    calibs: list[CameraCalibration]
    t_origin_ns: int
    source: str
    warnings: list[str] = field(default_factory=list)  # the reader's (trimmed images, default noise ...)


@dataclass
class VioResult:
    """Per-frame causal estimates (each frame right after its own window optimization).

    ``t`` [s] relative to ``t_origin_ns``; ``timing`` maps each stage of :data:`TIMING_KEYS` to a
    (F,) array [s] of wall-clock time: the first frame's ``initialization`` is the whole start
    (rest detection or the closed-form solve, and the window's first frame), zero elsewhere.
    ``wall_s`` runs from the initialization's start to the last frame's end.
    """

    t: Array
    t_ns: np.ndarray
    R: Array
    p: Array
    v: Array
    bg: Array
    ba: Array
    n_landmarks: np.ndarray
    timing: dict[str, Array]
    cov: Array | None  # (F, 6, 6) pose covariances [dtheta, p] when ``config.covariance``
    landmarks: list[tuple[np.ndarray, Array]]  # per frame, in-window (ids, p_W [m]); empty unless
    # ``config.record_landmarks``
    wall_s: float
    cpu_s: float
    n_input_frames: int
    init: dict
    warnings: list[str] = field(default_factory=list)
    # per frame: observations of window landmarks dropped by the prediction gate, and checked
    gated: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    # the online calibration (``config.calibrate``): :func:`calibration_report`; None without
    calibration: dict | None = None

    def trajectory(self) -> PoseTrajectory:
        """Poses with absolute times [s] (TUM convention)."""
        return PoseTrajectory(self.t_ns.astype(np.float64) * 1e-9, self.p, self.R)

    def time_split(self) -> dict[str, float]:
        """Seconds per stage; ``other`` is the rest of :attr:`wall_s` (the frame loop's own
        bookkeeping, the progress callback, building the result), so the values sum to it."""
        split = {k: float(v.sum()) for k, v in self.timing.items()}
        split["other"] = max(0.0, self.wall_s - sum(split.values()))
        return split

    def summary(self) -> dict:
        duration = float(self.t[-1] - self.t[0]) if len(self.t) > 1 else 0.0
        return {
            "frames_processed": len(self.t),
            "frames_in_input": self.n_input_frames,
            "processed_fraction": len(self.t) / max(self.n_input_frames, 1),
            "duration_s": duration,
            "wall_s": self.wall_s,
            "real_time_factor": duration / self.wall_s if self.wall_s > 0 else None,
            "cpu_s": self.cpu_s,
            "real_time_factor_cpu": duration / self.cpu_s if self.cpu_s > 0 else None,
            "time_split_s": self.time_split(),
            "mean_landmarks": float(self.n_landmarks.mean()) if len(self.n_landmarks) else 0.0,
            "final_bias": {"gyro_rad_s": self.bg[-1].tolist(), "accel_m_s2": self.ba[-1].tolist()},
            "init": self.init,
            "observations_gated": {"dropped": int(self.gated[:, 0].sum()), "checked": int(self.gated[:, 1].sum())},
            **({"calibration": _jsonable(self.calibration)} if self.calibration is not None else {}),
            "warnings": self.warnings,
        }


def load_input(path: str | Path, mono: bool = False, options: RecordingOptions | None = None) -> VioInput:
    """Load an EuRoC folder, a ROS bag or a real-tracks CSV file.

    A folder's or bag's tracks come from ``mav0/features.csv`` when present (simulated data, or a
    previous ``vinkit track``), else from the front end (``vinkit.vision.frontend.track_euroc``,
    stereo KLT with IMU-aided RANSAC) run on its images.
    ``mono`` keeps only camera 0. ``options`` (:class:`vinkit.datasets.recording.RecordingOptions`)
    carry a replacement calibration (e.g. a Kalibr ``camchain.yaml``; a ``features.csv``'s
    normalized coordinates are kept as written), the camera-IMU time shift, the IMU noise and a
    bag's topics. Raises :class:`VinkitError` naming the path when nothing fits.
    """
    from vinkit.datasets import load_tracks_csv
    from vinkit.datasets.recording import open_recording, shift_tracks

    path, opts = Path(path), options or RecordingOptions()
    if path.is_file() and not is_bag(path):
        rec = load_tracks_csv(path)
        feats = rec.features
        if opts.time_shift_s:
            feats = shift_tracks(feats, opts.time_shift_s)
        return VioInput(rec.imu, opts.imu_noise or EUROC_IMU_NOISE, feats,
                        [rec.calib] if opts.calibs is None else opts.calibs[:1], rec.t_origin_ns, str(path))
    if path.is_dir() and not (path / "mav0").is_dir() and any(path.glob("*.csv")):
        csvs = sorted(path.glob("*processed*.csv")) or sorted(path.glob("*.csv"))
        return load_input(csvs[0], mono, opts)
    ds = open_recording(path, opts, load_ground_truth=False)  # never used here, so never a reason to fail
    feats, warnings = ds.features, []  # the reader's warnings are about images: moot with features.csv
    if feats is None:
        if not ds.cameras or len(ds.cameras[0]) == 0 or not ds.cameras[0].image_path(0).is_file():
            raise VinkitError("neither mav0/features.csv nor cam0 images: nothing to track", source=path)
        from vinkit.vision.frontend import track_euroc

        feats, warnings = track_euroc(ds, use_imu=True).tracks, ds.warnings
    n_cams = 1 if mono else max(1, len(ds.cameras))
    feats = feats.select(feats.cam_id < n_cams)
    calibs = [c.calib for c in ds.cameras[:n_cams]]
    if not calibs:
        raise VinkitError("no camera folders (cam0/sensor.yaml) found", source=path)
    return VioInput(ds.imu, ds.imu_noise, feats, calibs, ds.t_origin_ns, str(path), warnings)


def run_vio(
    inp: VioInput,
    config: VioConfig | None = None,
    on_frame: Callable[[int, int], None] | None = None,
    init: str = "auto",
    initial_state: NavState | None = None,
) -> VioResult:
    """Initialize, then process every frame.

    ``init``: ``static`` (rest interval at the first frame), ``dynamic`` (closed-form solver on
    the first window that solves; earlier frames are skipped with a warning), ``auto`` (static if
    the rig rests at the first frame, else dynamic) or ``given`` (``initial_state`` at the first
    frame, e.g. ground truth for a simulation study).

    Frames outside the IMU's time span cannot be predicted and are skipped with a warning in
    :attr:`VioResult.warnings` (never silently). A hole of more than 0.1 s in the IMU data, or a
    divergence (non-finite state, speed above ``max_speed``), restarts the estimator on the data
    after it (static where the rig rests, else the closed form; from the last good position and
    yaw), at most ``config.max_restarts`` times, each listed in ``warnings`` and ``init["restarts"]``.

    With ``config.calibrate`` and ``config.calib_passes`` > 1 the whole run is repeated, each pass
    from the calibration the previous one ended with (:func:`recalibrated_input`); the result is the
    last pass's, its ``calibration`` relative to ``inp``'s (time offset summed over the passes).
    Why: the window's marginal prior keeps what the first seconds taught it while the calibration
    was still far off, and a second pass starts near the truth (``scripts/vio_results.md``).
    """
    cfg = config or VioConfig()
    res = _run_pass(inp, cfg, on_frame, init, initial_state, inp.calibs, 0.0)
    for _ in range(cfg.calib_passes - 1 if cfg.calibration_groups() else 0):
        td = res.calibration["td_s"]
        res = _run_pass(recalibrated_input(inp, res.calibration, td), cfg, on_frame, init, initial_state, inp.calibs,
                        td)
    if res.calibration is not None:
        res.calibration["passes"] = cfg.calib_passes
    return res


def estimated_calibrations(calibs: list[CameraCalibration], calib: dict) -> list[CameraCalibration]:
    """``calibs`` with the ``T_BS`` and, when estimated, the intrinsics and distortion of the
    calibration ``calib`` (:func:`calibration_report`)."""
    out = [dataclasses.replace(c, T_BS=np.array(T)) for c, T in zip(calibs, calib["T_BS"], strict=True)]
    if "intrinsics" in calib:
        out = [dataclasses.replace(c, intrinsics=tuple(k[:4]), distortion=tuple(k[4:4 + len(c.distortion)]))
               for c, k in zip(out, calib["intrinsics"], strict=True)]
    return out


def recalibrated_input(inp: VioInput, calib: dict, td_s: float) -> VioInput:
    """``inp`` as the calibration ``calib`` (:func:`calibration_report`) describes it: its ``T_BS``
    and intrinsics, the camera times moved by ``td_s`` [s] (the offset from ``inp``'s times), and
    the normalized coordinates re-made from the pixels that ``inp``'s lenses imply."""
    from vinkit.datasets.recording import shift_tracks
    from vinkit.vision.camera import CameraModel

    calibs = estimated_calibrations(inp.calibs, calib)
    feats = shift_tracks(inp.features, td_s)
    if "intrinsics" in calib:
        xy = feats.xy.copy()
        for j, (old, new) in enumerate(zip(inp.calibs, calibs, strict=True)):
            sel = feats.cam_id == j
            px = CameraModel.from_calibration(old).normalized_to_pixel(xy[sel])
            xy[sel] = CameraModel.from_calibration(new).undistort(px)
        feats = dataclasses.replace(feats, xy=xy)
    return dataclasses.replace(inp, features=feats, calibs=calibs)


def _run_pass(inp: VioInput, cfg: VioConfig, on_frame, init: str, initial_state: NavState | None,
              file_calibs: list[CameraCalibration], td_before: float) -> VioResult:
    """One pass of :func:`run_vio` (``file_calibs``: the calibration file the calibration's change
    is reported against; ``td_before`` [s]: the offset already applied to ``inp``'s camera times)."""
    imu = inp.imu
    ext = CameraExtrinsics.from_T_BS([c.T_BS for c in inp.calibs])
    focal = float(inp.calibs[0].intrinsics[0])
    frames = list(inp.features.frames())
    if not frames:
        raise VinkitError("the feature tracks hold no observation (a features.csv with only its header?)",
                          source=inp.source)
    n_input = len(frames)
    warnings = list(inp.warnings)
    t_all = ns_to_s(np.array([t_ns for t_ns, _ in frames]), inp.t_origin_ns)
    imu = _hold_to_cover(imu, t_all, warnings)
    inside = (t_all >= imu.t[0]) & (t_all <= imu.t[-1])
    if not inside.any():
        raise VinkitError(f"no frame lies within the IMU time span [{imu.t[0]:.3f}, {imu.t[-1]:.3f}] s",
                          source=inp.source)
    if not inside.all():
        warnings.append(f"{int((~inside).sum())} frames outside the IMU time span were skipped")
    frames = [f for f, ok in zip(frames, inside, strict=True) if ok]
    t_all = t_all[inside]
    gaps = _imu_gaps(imu)
    if init not in INIT_METHODS:
        raise VinkitError(f"init must be one of {', '.join(INIT_METHODS)}, got {init!r}")

    tic, cpu_tic = time.perf_counter(), time.process_time()
    state, i0, init_info, cfg = _initialize(inp, imu, t_all, cfg, init, initial_state)
    if i0 > 0:
        warnings.append(f"{i0} frames before the initialization at t = {t_all[i0]:.3f} s were skipped")
    def start(j: int, s: NavState, c: VioConfig) -> SlidingWindowVio:
        # A restart keeps the calibration estimated so far (with the file's prior sigmas).
        v = SlidingWindowVio(vio.ext if est else ext, imu.t, imu.gyro, imu.accel, inp.noise, focal, c, inp.calibs)
        t_ns_j, obs_j = frames[j]
        est.append(v.initialize(t_all[j], t_ns_j, obs_j.cam_id, obs_j.feature_id, obs_j.xy, s))
        kept.append(j)
        return v

    est: list[FrameEstimate] = []
    kept: list[int] = []  # index (into frames) of every estimate
    restarts: list[dict] = []
    vio = None
    vio = start(i0, state, cfg)
    est[0].timing["initialization"] = time.perf_counter() - tic
    i = i0 + 1
    while i < len(frames):
        t_ns, obs = frames[i]
        gap = next(((a, b) for a, b in gaps if a < t_all[i] and b > t_all[kept[-1]]), None)
        try:
            if gap is not None:
                # The IMU cannot carry the state across a hole: start again after it.
                i = int(np.searchsorted(t_all, gap[1]))
                raise DegenerateProblemError(f"the IMU data has a {gap[1] - gap[0]:.3f} s gap in "
                                             f"[{gap[0]:.3f}, {gap[1]:.3f}] s")
            est.append(vio.add_frame(t_all[i], t_ns, obs.cam_id, obs.feature_id, obs.xy))
            kept.append(i)
        except DegenerateProblemError as exc:
            if i >= len(frames) - 1:
                warnings.append(f"stopped at t = {t_all[kept[-1]]:.3f} s: {exc}, and no frame is left after it")
                break
            if len(restarts) >= cfg.max_restarts:
                raise
            tic_r = time.perf_counter()
            try:
                j, vio = _restart(inp, imu, t_all, i, cfg, est[-1].state, est[-1].t, exc, restarts, warnings,
                                  start)
            except DegenerateProblemError as again:
                warnings.append(f"stopped at t = {t_all[kept[-1]]:.3f} s: {exc}; re-initializing after it "
                                f"failed: {again}")
                break
            est[-1].timing["initialization"] = time.perf_counter() - tic_r
            i = j
        if on_frame is not None:
            on_frame(i, len(frames))
        i += 1
    wall = time.perf_counter() - tic
    cpu = time.process_time() - cpu_tic
    n_lm = np.array([e.n_landmarks for e in est])
    _health_warnings(est, n_lm, cfg, warnings)
    timing = {k: np.array([e.timing.get(k, 0.0) for e in est]) for k in TIMING_KEYS}
    if restarts:
        init_info = {**init_info, "restarts": restarts}
    calib = calibration_report(vio, est, file_calibs, cfg, warnings, td_before) if cfg.calibration_groups() else None
    return VioResult(
        t=t_all[np.array(kept)],  # the processed frames (those before a (re)start are skipped)
        t_ns=np.array([e.t_ns for e in est], dtype=np.int64),
        R=np.stack([e.state.R for e in est]),
        p=np.stack([e.state.p for e in est]),
        v=np.stack([e.state.v for e in est]),
        bg=np.stack([e.state.bg for e in est]),
        ba=np.stack([e.state.ba for e in est]),
        n_landmarks=n_lm,
        timing=timing,
        cov=np.stack([e.cov for e in est]) if cfg.covariance else None,
        landmarks=[e.landmarks or (np.zeros(0, np.int64), np.zeros((0, 3))) for e in est],
        wall_s=wall,
        cpu_s=cpu,
        n_input_frames=n_input,
        init=init_info,
        warnings=warnings,
        gated=np.array([e.gate for e in est], dtype=np.int64).reshape(-1, 2),
        calibration=calib,
    )


def calibration_report(vio: SlidingWindowVio, est: list[FrameEstimate], file_calibs: list[CameraCalibration],
                       cfg: VioConfig, warnings: list[str], td_before: float = 0.0) -> dict:
    """The online calibration at the end of a run (issue 16): ``T_BS`` (4x4 per camera), ``td_s``
    (an image stamped ``t`` was taken at IMU time ``t + td``), their marginal standard deviations
    (per axis: ``rot_deg`` of the right perturbation of ``R_BS``, ``trans_m`` in the body frame,
    ``td_s``, ``intrinsics`` in the order of ``intrinsics``), the change from the calibration
    file, and the per-frame history (``t`` [s], ``T_BS`` (F, C, 4, 4), ``td_s`` (F,), with the
    intrinsics ``intrinsics`` (F, C, 8)). With the
    intrinsics: ``intrinsics`` (C, 8) ``[fu, fv, cu, cv]`` [px] and the four distortion
    coefficients of each camera's model. A change beyond 3 sigma of the file's prior is flagged
    in ``warnings``: the file is then off by more than ``calib_sigma_*`` says it can be.
    ``td_before`` [s], the offset an earlier pass applied to the camera times, is added to
    ``td_s``."""
    cal = vio.store.calib
    td = float(cal.td) + td_before
    ext_file = CameraExtrinsics.from_T_BS([c.T_BS for c in file_calibs])
    groups = cfg.calibration_groups()
    sd = np.sqrt(np.clip(np.diag(vio.calibration_covariance()), 0.0, None))
    T = [cal.block_value(f"x{j}") for j in range(cal.n_cams)]
    rot = [float(np.degrees(np.linalg.norm(Log(R0.T @ t[:3, :3])))) for R0, t in zip(ext_file.R_BC, T, strict=True)]
    trans = [float(np.linalg.norm(t[:3, 3] - p0)) for p0, t in zip(ext_file.p_BC, T, strict=True)]
    sigma: dict = {}
    if cal.extrinsics:
        e = sd[:6 * cal.n_cams].reshape(-1, 6)
        sigma["rot_deg"] = np.degrees(e[:, :3]).tolist()
        sigma["trans_m"] = e[:, 3:].tolist()
    if cal.time_offset:
        sigma["td_s"] = float(sd[cal.td_col])
    if cal.intrinsics:
        o = int(cal.intr_col[0])
        sigma["intrinsics"] = sd[o:o + 8 * cal.n_cams].reshape(-1, 8).tolist()
    for j, (r, t) in enumerate(zip(rot, trans, strict=True)):
        if cal.extrinsics and (np.radians(r) > 3 * cfg.calib_sigma_rot or t > 3 * cfg.calib_sigma_trans):
            warnings.append(f"camera {j}'s estimated extrinsics differ from the calibration file by {r:.2f} deg / "
                            f"{100 * t:.1f} cm, beyond 3 sigma of its prior: check the calibration")
    for j, k in enumerate(cal.intr if cal.intrinsics else ()):
        k0 = np.array(file_calibs[j].intrinsics, float)
        focal = np.abs(k[:2] / k0[:2] - 1)
        if focal.max() > 3 * cfg.calib_sigma_focal or np.abs(k[2:4] - k0[2:4]).max() > 3 * cfg.calib_sigma_center:
            warnings.append(f"camera {j}'s estimated intrinsics differ from the calibration file by {100 * focal.max():.1f} % "
                            f"(focal) / {np.abs(k[2:4] - k0[2:4]).max():.1f} px (principal point), beyond 3 sigma of "
                            "its prior: check the calibration")
    if cal.time_offset and abs(td) > 3 * cfg.calib_sigma_td:
        warnings.append(f"the estimated camera-IMU time offset {1e3 * td:.1f} ms is beyond 3 sigma of its "
                        "prior: check the time stamps")
    hist = [e for e in est if e.calibration is not None]
    return {
        "groups": list(groups),
        "T_BS": T,
        "td_s": td,
        **({"intrinsics": cal.intr.tolist()} if cal.intrinsics else {}),
        "sigma": sigma,
        "change_from_file": {"rot_deg": rot, "trans_m": trans},
        "history": {"t": np.array([e.t for e in hist]),
                    "T_BS": np.array([[e.calibration.block_value(f"x{j}") for j in range(cal.n_cams)] for e in hist]),
                    "td_s": np.array([e.calibration.td + td_before for e in hist]),
                    **({"intrinsics": np.array([e.calibration.intr for e in hist])} if cal.intrinsics else {})},
    }


def _jsonable(calib: dict) -> dict:
    """:func:`calibration_report` for the summary JSON (arrays as lists, no per-frame history)."""
    return {k: ([np.asarray(t).tolist() for t in v] if k == "T_BS" else v) for k, v in calib.items()
            if k != "history"}


def _initialize(inp: VioInput, imu: ImuData, t_frames: Array, cfg: VioConfig, method: str,
                given: NavState | None) -> tuple[NavState, int, dict, VioConfig]:
    """State, index of the first frame, a report, and the config with the matching prior sigmas."""
    if method == "given":
        if given is None:
            raise VinkitError("init='given' needs initial_state")
        return given, 0, {"method": "given"}, cfg
    if method in ("auto", "static"):
        try:
            st = static_initialization(imu, float(t_frames[0]), accel_bias=cfg.accel_bias)
            return st.state, 0, {"method": "static", "rest_interval_s": st.interval,
                                 "accel_norm": st.accel_norm, "bg": st.state.bg}, cfg
        except DegenerateProblemError as exc:
            if method == "static":
                raise
            reason = str(exc)
    else:
        reason = "dynamic initialization requested"
    dyn = dynamic_initialization(imu, inp.features, inp.t_origin_ns, inp.calibs[0].T_BS, float(t_frames[0]),
                                 cfg.gravity, cfg.init_window_s, max_attempts=cfg.init_attempts,
                                 accel_bias=cfg.accel_bias,
                                 bearing_sigma=cfg.sigma_px / float(inp.calibs[0].intrinsics[0]),
                                 ransac_threshold=None if cfg.init_ransac_px is None
                                 else cfg.init_ransac_px / float(inp.calibs[0].intrinsics[0]))
    i0 = int(np.argmin(np.abs(t_frames - dyn.t)))
    cfg = dataclasses.replace(cfg, init_sigma_tilt=cfg.dynamic_sigma_tilt, init_sigma_v=cfg.dynamic_sigma_v,
                              init_sigma_bg=cfg.dynamic_sigma_bg)
    info = {"method": "dynamic", "why": reason, "t": dyn.t, "residual_rms_rad": dyn.residual_rms,
            "solvability": dyn.solvability, "failed_windows": dyn.attempts, "bg": dyn.state.bg,
            "v": dyn.state.v}
    return dyn.state, i0, info, cfg


#: A window whose landmarks miss their observations by more than this many ``sigma_px`` (median
#: over landmarks of each one's largest error component) no longer fits its measurements. With a
#: correct fit and Gaussian noise that median is ~2.7 sigma (the largest of the 10-60 components
#: of a track; simulated V1_01 and udel_gore: 99th percentile 3.1-3.2, maximum 3.4 sigma).
_MISFIT_SIGMAS = 5.0
#: Share of frames (after the first few) without any landmark, or misfit, above which to warn.
_HEALTH_SHARE = 0.05
#: The IMU factors' cost ``0.5 sum |r|^2`` (whitened) in an optimized window above which it does not
#: fit its noise model. Measured on runs whose model holds, 30 s each: simulated V1_01 and
#: udel_gore, stereo and mono, at most 1.3; the real 30 s tracks (--imu-noise-scale 3) at most
#: 1.8. A 0.2 m/s^2 / 0.01 rad/s bias step: median 0.7-5.3, 90th percentile 3.3-14 after it.
#: But the level depends on the motion too (a monocular 1 cm hover: 6), hence also the rise over
#: the run's median so far (0.2-0.4 before the step).
_IMU_COST_LIMIT = 3.0
_IMU_COST_RISE = 5.0
#: Share of the checked observations dropped by the prediction gate above which to warn (a clean
#: simulated run drops none: V1_01 and udel_gore, 1 px).
_GATE_SHARE = 0.02


def _health_warnings(est: list, n_lm: Array, cfg: VioConfig, warnings: list[str]) -> None:
    """Warn when the visual constraints are missing or do not fit (no silent IMU-only stretches)."""
    if len(est) <= 1:
        return
    if not n_lm[1:].any():
        warnings.append("no feature was tracked long enough to become a landmark: the trajectory is IMU "
                        "dead reckoning (check the tracks: each feature needs several frames, or a stereo match)")
        return
    settled = np.arange(len(est)) >= min(len(est) - 1, cfg.min_track_frames + 2)
    blind = settled & (n_lm == 0)
    if blind.mean() > _HEALTH_SHARE:
        first = est[int(np.argmax(blind))].t
        warnings.append(f"{100 * blind.mean():.0f} % of the frames ({int(blind.sum())}, the first at t = {first:.2f} s) "
                        "had no landmark in the window: IMU dead reckoning there")
    dropped, checked = np.array([e.gate for e in est]).sum(axis=0)
    if checked and dropped > _GATE_SHARE * checked:
        warnings.append(f"the prediction gate dropped {100 * dropped / checked:.0f} % of the observations of "
                        f"window landmarks ({dropped} of {checked}) as more than gate_px "
                        f"({cfg.gate_px:g} px) from where the IMU put them: wrong associations in the tracks")
    imu_cost = np.array([e.imu_cost for e in est])
    _warn_share(est, _imu_cost_jumps(imu_cost, settled), warnings,
                lambda off: f"the IMU factors stop fitting the window (their cost {np.nanmedian(imu_cost[off]):.1f}, "
                f"above {_IMU_COST_LIMIT:g} and {_IMU_COST_RISE:g} x its median before): a bias step or IMU fault")
    fit = np.array([e.reproj_median_px for e in est])
    _warn_share(est, settled & (fit > _MISFIT_SIGMAS * cfg.sigma_px), warnings,
                lambda off: f"the landmarks miss their observations by more than {_MISFIT_SIGMAS:g} x sigma_px "
                f"({cfg.sigma_px:g} px; median {np.nanmedian(fit[off]):.1f} px): the estimate does not fit the "
                "tracks (calibration, time offset, pixel noise or outliers)")


def _imu_cost_jumps(imu_cost: Array, settled: np.ndarray) -> np.ndarray:
    """Frames whose IMU factor cost exceeds both :data:`_IMU_COST_LIMIT` and
    :data:`_IMU_COST_RISE` times the median of the settled frames before them: a change of the
    IMU's behaviour, not a run-long level (that differs between motions: a monocular hover sits
    at 6 with its model holding)."""
    off = settled & (imu_cost > _IMU_COST_LIMIT)
    seen = np.flatnonzero(settled)
    for i in np.flatnonzero(off):
        before = imu_cost[seen[seen < i]]
        off[i] = before.size > 0 and imu_cost[i] > _IMU_COST_RISE * np.nanmedian(before)
    return off


def _warn_share(est: list, off: np.ndarray, warnings: list[str], what: Callable[[np.ndarray], str]) -> None:
    """Warn ``what(off)`` when more than :data:`_HEALTH_SHARE` of the frames are ``off``."""
    if off.mean() > _HEALTH_SHARE:
        first = est[int(np.argmax(off))].t
        warnings.append(f"in {100 * off.mean():.0f} % of the frames (the first at t = {first:.2f} s) {what(off)}")


def _restart(inp: VioInput, imu: ImuData, t_all: Array, i: int, cfg: VioConfig, last: NavState, t_last: float,
             exc: Exception, restarts: list[dict], warnings: list[str], start) -> tuple[int, SlidingWindowVio]:
    """Re-initialize from frame ``i`` after a divergence or an IMU hole (static if the rig rests
    there, else the closed form on the next windows), keeping the last good yaw and position
    (moved on at the last good velocity from ``t_last``: a restart loses the gauge, not the path);
    returns the new first frame and estimator."""
    state, j, info, cfg_j = _initialize(inp, imu, t_all[i:], cfg, "auto", None)
    j += i
    dyaw = _yaw(last.R) - _yaw(state.R)
    Rz = Exp(np.array([0.0, 0.0, dyaw]))
    # Across the skipped stretch the rig kept moving: carry the last good velocity over it.
    p = last.p + last.v * float(t_all[j] - t_last)
    state = NavState(Rz @ state.R, p, Rz @ state.v, state.bg, state.ba)
    restarts.append({"diverged_at_s": float(t_all[i]), "restarted_at_s": float(t_all[j]), "method": info["method"],
                     "why": str(exc)})
    warnings.append(f"re-initialized ({info['method']}) at t = {t_all[j]:.3f} s from the last good position, "
                    f"velocity and yaw, {j - i} frames skipped, after: {exc}")
    return j, start(j, state, cfg_j)


def _yaw(R: Array) -> float:
    return float(np.arctan2(R[1, 0], R[0, 0]))


#: Holding the IMU over less than this [s] is the rounding of nanosecond timestamps, not worth a word.
_SILENT_HOLD_S = 1e-6


def _hold_to_cover(imu: ImuData, t_frames: Array, warnings: list[str]) -> ImuData:
    """Extend the IMU by holding its first/last sample when a frame lies less than one IMU
    period outside its span (timestamps of the two streams are rounded independently)."""
    period = float(np.median(np.diff(imu.t)))
    t, gyro, accel = imu.t, imu.gyro, imu.accel
    lead, tail = imu.t[0] - t_frames.min(), t_frames.max() - imu.t[-1]
    if 0 < lead <= period:
        t, gyro, accel = np.r_[t_frames.min(), t], np.vstack([gyro[:1], gyro]), np.vstack([accel[:1], accel])
        if lead > _SILENT_HOLD_S:
            warnings.append(f"first frame {lead * 1e6:.3f} us before the first IMU sample: held it")
    if 0 < tail <= period:
        t, gyro, accel = np.r_[t, t_frames.max()], np.vstack([gyro, gyro[-1:]]), np.vstack([accel, accel[-1:]])
        if tail > _SILENT_HOLD_S:
            warnings.append(f"last frame {tail * 1e6:.3f} us after the last IMU sample: held it")
    return ImuData(t, gyro, accel, imu.t_origin_ns)


def _imu_gaps(imu: ImuData, max_gap_s: float = 0.1) -> list[tuple[float, float]]:
    """Holes ``(a, b)`` [s] in the IMU data longer than ``max_gap_s``: the VIO restarts after each
    (:func:`_restart`) rather than integrate across it."""
    d = np.diff(imu.t)
    return [(float(imu.t[g]), float(imu.t[g + 1])) for g in np.flatnonzero(d > max_gap_s)]
