"""The loosely-coupled direct VINS over a stereo recording (CPI Sec. 5.2, 7.2).

For each processed stereo frame ``j`` (every ``frame_stride``-th of the recording):

1. CPI preintegration (``model``, IMU samples read with ``imu_sampling``) from the previous frame,
   the state predicted from it and the frame added to the iSAM2 graph
   (:class:`~vinkit.estimation.direct.graph.DirectGraph`).
2. Field-of-view constraint (Sec. 7.2): the current keyframe is kept if at least ``min_overlap``
   of its pixels fall inside the predicted image of ``j``
   (:func:`~vinkit.vision.direct.predicted_overlap`); otherwise, or when the alignment against it
   fails, a new keyframe is made from the previous stereo pair (SGBM at every pyramid level).
3. Direct alignment of ``j`` against the keyframe from the predicted relative pose, moved to the
   IMU frames (eq. 122-124) and added as a relative-pose factor (eq. 125).
4. Loop closure, when a keyframe is made: old keyframes (older than ``loop_min_age_s``) whose
   predicted overlap with the new one (from the current estimate) is at least
   ``loop_min_overlap`` are candidates, best overlap first; a candidate is accepted only if its
   alignment converges, passes the photometric-residual test (``loop_inlier_fraction`` of the
   pixels within the Huber threshold) and the chi-square test of its relative pose against the
   predicted one (:meth:`DirectGraph.relative_chi2`, ``loop_chi2_prob``; the prediction's
   covariance is iSAM2's joint marginal plus that of a systematic translation error of the
   alignments composed along the keyframe chain, :func:`systematic_covariance`). Rejected
   candidates are counted by reason.
5. One iSAM2 update.

A frame without an accepted alignment is held by its CPI factor alone (IMU only): the estimate
drifts there but stays well posed. The summary counts those frames and the longest stretch of
them; a stretch longer than ``imu_only_warn_s`` is a warning. A GTSAM failure (e.g. iSAM2's
``IndeterminateSystemException``) is raised as :class:`DegenerateProblemError` naming the frame
and how long vision had been lost before it.

The trajectory written is the graph's final (smoothed) estimate of every processed frame.
Initialization: at rest (``static``: gravity from the mean specific force, as the indirect VIO)
or from the recording's ground truth at the first frame (``groundtruth``; the paper's Table 4
runs: "initialized with the ground truth state"); ``auto`` tries rest first.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from vinkit.datasets.euroc import EurocDataset
from vinkit.datasets.recording import RecordingOptions, open_recording
from vinkit.datasets.types import PoseTrajectory
from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.estimation.direct.graph import DirectGraph
from vinkit.estimation.vio.initialization import static_initialization
from vinkit.estimation.vio.window import NavState
from vinkit.geometry import T_inv, gravity_vector, make_T
from vinkit.geometry.so3 import Array
from vinkit.imu import MODELS, preintegrate
from vinkit.imu.preintegrator import SAMPLING, window_slice
from vinkit.sensors import ImuNoise
from vinkit.vision.camera import CameraModel
from vinkit.vision.direct import (
    AlignConfig,
    Alignment,
    DepthConfig,
    Keyframe,
    QueryFrame,
    StereoRig,
    align,
    camera_to_imu,
    make_keyframe,
    predicted_overlap,
)

__all__ = ["TIMING_KEYS", "DirectConfig", "DirectInput", "DirectResult", "load_direct_input", "run_direct",
           "systematic_covariance"]

TIMING_KEYS = ("preintegration", "images", "keyframes", "alignment", "loop_closure", "isam2")
INIT_METHODS = ("auto", "static", "groundtruth")


@dataclass
class DirectConfig:
    """Settings of the direct VINS (module docstring for the steps they belong to).

    Attributes:
        model: preintegration model, one of ``cpi1``, ``cpi2``, ``discrete``.
        frame_stride: process every ``frame_stride``-th stereo frame.
        levels: pyramid levels; ``finest_level``: the finest one aligned (0: full resolution, where
            eq. 117 and 122 hold; at half resolution the estimates are 3x worse and eq. 122 is 5-10x
            too small, README).
        sigma_int: image noise [DN] of one raw pixel (eq. 114, 117).
        min_overlap: FOV constraint for tracking against the current keyframe.
        min_inlier_fraction: photometric test of a frame-to-keyframe alignment.
        loop_closure: look for loop closures.
        loop_min_age_s: a candidate keyframe is at least this much older than the new one [s].
        loop_min_overlap: predicted overlap of a candidate.
        loop_inlier_fraction: photometric-residual test of a loop closure.
        loop_chi2_prob: chi-square test (6 dof) probability of a loop closure.
        loop_max_candidates: candidates tried per new keyframe at most.
        loop_systematic_sigma: std of each entry of a systematic error ``A`` of the aligned
            translations (``p_m = (I + A) p``, the same ``A`` in every alignment), which the
            chi-square test of a loop closure adds to the predicted relative pose
            (:func:`systematic_covariance`). Measured against the truth on rendered V1_01 and
            udel_gore (600 tracking factors each, the least-squares ``A`` of ``p_m - p`` on ``p``):
            rms entry 0.75e-3 and 1.0e-3, -1.7e-3 / -1.8e-3 along the camera's y axis in both; the
            tracking factors' noise does not contain it and along the keyframe chain it adds up
            (0.5-0.75 mm per metre of path between loop-closure candidates): without it the graph's
            predicted relative pose of far-apart keyframes had NEES median 29 / 102 (6 dof; 2-4x
            overconfident in std) and most true loop closures failed the test (README).
        imu_noise_scale: factor on the IMU noise densities.
        imu_sampling: how the preintegration reads the IMU samples (:mod:`vinkit.imu.preintegrator`):
            ``linear`` (point samples of a signal linear between them, each interval at its
            midpoint; the default, as the sliding-window VIO's ``imu_sampling``) or ``hold`` (each
            sample held until the next, CPI Sec. 4.2.1). Holding reads the signal dt/2 early: on
            rendered udel_gore (point samples, EuRoC noise) the CPI factors' residuals at the true
            states are then 6-12x their std in rotation, velocity and position (0.95-1.3x with
            ``linear``), which made the graph's relative poses of far-apart keyframes overconfident
            (README, Direct VINS).
        init: ``auto``, ``static`` or ``groundtruth``.
        sigma0: prior std of the first state (``rot`` rad, ``pos`` m, ``vel`` m/s, ``bg`` rad/s,
            ``ba`` m/s^2).
        gravity: [m/s^2].
        accel_bias: accelerometer bias [m/s^2] of a static start (a calibration, e.g. the final
            ``b_a`` of a moving run; ``vinkit run --accel-bias``): at rest it cannot be told from
            the tilt, so without it the tilt absorbs it (as the sliding-window VIO's static start).
        imu_only_warn_s: a stretch of consecutive frames without an accepted alignment (IMU only)
            longer than this [s] is a warning in the summary.
    """

    model: str = "cpi2"
    frame_stride: int = 2
    levels: int = 4
    finest_level: int = 0
    sigma_int: float = 2.0
    min_overlap: float = 0.6
    min_inlier_fraction: float = 0.5
    loop_closure: bool = True
    loop_min_age_s: float = 5.0
    loop_min_overlap: float = 0.5
    loop_inlier_fraction: float = 0.6
    loop_chi2_prob: float = 0.99
    loop_max_candidates: int = 2
    loop_systematic_sigma: float = 1e-3
    imu_noise_scale: float = 1.0
    imu_sampling: str = "linear"
    init: str = "auto"
    sigma0: dict = field(default_factory=lambda: {"rot": 1e-3, "pos": 1e-3, "vel": 0.05, "bg": 1e-3, "ba": 0.05})
    gravity: float = 9.81
    accel_bias: tuple[float, float, float] | None = None
    imu_only_warn_s: float = 1.0

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise VinkitError(f"model must be one of {list(MODELS)}, got {self.model!r}", source="--model")
        if self.init not in INIT_METHODS:
            raise VinkitError(f"init must be one of {list(INIT_METHODS)}, got {self.init!r}", source="--init")
        if int(self.frame_stride) != self.frame_stride or self.frame_stride < 1:
            raise VinkitError(f"expected a whole number >= 1, got {self.frame_stride!r}", source="frame_stride")
        if self.imu_sampling not in SAMPLING:
            raise VinkitError(f"imu_sampling must be one of {list(SAMPLING)}, got {self.imu_sampling!r}",
                              source="imu_sampling")
        if not 0 <= self.finest_level < self.levels:
            raise VinkitError(f"finest_level must be in [0, levels), got {self.finest_level} with levels "
                              f"{self.levels}", source="finest_level")

    def depth(self) -> DepthConfig:
        """Keyframe settings: ``levels`` pyramid levels, depth from ``finest_level`` up (eq. 116-117)."""
        return DepthConfig(levels=self.levels, first_level=self.finest_level, sigma_int=self.sigma_int)

    def alignment(self) -> AlignConfig:
        """Alignment settings (eq. 118): down to ``finest_level``, started from the IMU prediction, so no
        rotation-only stage; 15 LM iterations per level at most."""
        return AlignConfig(finest_level=self.finest_level, rotation_first=False, step_tol=1e-5, max_iterations=15)


@dataclass
class DirectInput:
    """A stereo recording for the direct VINS: synchronized frame pairs, IMU, calibration."""

    ds: EurocDataset
    left: int
    right: int
    t_ns: np.ndarray
    rig: StereoRig
    noise: ImuNoise
    warnings: list[str]


def load_direct_input(path: str | Path, options: RecordingOptions | None = None) -> DirectInput:
    """Open an EuRoC-layout folder (or bag) with a stereo pair of images. Raises
    :class:`VinkitError` naming the folder for a mono-only recording, cameras without image files,
    no frame taken by both cameras at once, or cameras of different resolutions, and naming the file
    for a synchronized frame whose image is missing."""
    ds = open_recording(path, options, load_features=False, load_ground_truth=True)
    if len(ds.cameras) < 2:
        raise VinkitError("the direct VINS needs a stereo pair (cam0 and cam1), this recording has "
                          f"{len(ds.cameras)} camera(s)", source=path)
    for cam in ds.cameras[:2]:
        if len(cam) == 0 or not cam.image_path(0).is_file():
            raise VinkitError(f"{cam.name} has no image files (the direct VINS aligns images; a features-only "
                              "recording cannot be used)", source=cam.folder)
    t0, t1 = ds.cameras[0].t_ns, ds.cameras[1].t_ns
    common = np.intersect1d(t0, t1)
    if common.size < 2:
        raise VinkitError("cam0 and cam1 share fewer than 2 frame timestamps: not a synchronized stereo pair",
                          source=path)
    for cam in ds.cameras[:2]:
        # checked up front: a query frame reads only its left image, the right one only if it becomes
        # a keyframe, so a missing right image would otherwise pass unnoticed or fail mid-run
        idx = np.searchsorted(cam.t_ns, common)
        missing = next((cam.image_path(int(i)) for i in idx if not cam.image_path(int(i)).is_file()), None)
        if missing is not None:
            raise VinkitError("image missing (expected a PNG listed in data.csv)", source=missing)
    rig = StereoRig(CameraModel.from_calibration(ds.cameras[0].calib), CameraModel.from_calibration(ds.cameras[1].calib))
    warnings = list(ds.warnings)
    if common.size < min(t0.size, t1.size):
        warnings.append(f"{min(t0.size, t1.size) - common.size} frames of one camera have no partner in the "
                        "other; skipped")
    return DirectInput(ds, 0, 1, common, rig, ds.imu_noise, warnings)


@dataclass
class DirectResult:
    """Outcome of :func:`run_direct` (times [s] relative to the recording's origin)."""

    t_ns: np.ndarray
    R: Array
    p: Array
    keyframes: list[int]
    loops_accepted: list[tuple[int, int]]
    loops_rejected: dict[str, int]
    timing: dict[str, Array]
    wall_s: float
    n_input_frames: int
    init: dict
    tracking_failures: int
    config: DirectConfig
    warnings: list[str] = field(default_factory=list)
    isam2_update_s: Array = field(default_factory=lambda: np.zeros(0))
    imu_only_stretches: list[tuple[int, int]] = field(default_factory=list)

    def imu_only(self) -> dict:
        """Frames without an accepted alignment (IMU only): their number, the longest run of
        consecutive ones (frames and its duration [s], from the last aligned frame before it to the
        first after it or the end) and the runs longer than ``config.imu_only_warn_s``."""
        spans = [(a, b, self._span_s(a, b)) for a, b in self.imu_only_stretches]
        longest = max(spans, key=lambda x: x[2], default=None)
        return {"frames": self.tracking_failures,
                "longest_frames": 0 if longest is None else longest[1] - longest[0],
                "longest_s": 0.0 if longest is None else longest[2],
                "stretches_over_limit": sum(d > self.config.imu_only_warn_s for _, _, d in spans)}

    def _span_s(self, a: int, b: int) -> float:
        """Time [s] from the frame before ``a`` (the last one aligned) to frame ``b``, or the last
        frame when the stretch ``[a, b)`` runs to the end."""
        return float(self.t_ns[min(b, len(self.t_ns) - 1)] - self.t_ns[max(a - 1, 0)]) * 1e-9

    def trajectory(self) -> PoseTrajectory:
        """Final smoothed poses with absolute times [s] (TUM convention)."""
        return PoseTrajectory(self.t_ns.astype(np.float64) * 1e-9, self.p, self.R)

    def graph_edges(self) -> dict[str, Array]:
        """The keyframe graph as segments (M, 2, 3) between final positions ``p_WB`` [m]:
        ``keyframes``, each keyframe to the next one made (the chain of keyframe-to-keyframe
        alignments), and ``loop_closures``, old keyframe to new for every accepted loop closure."""
        kf = np.asarray(self.keyframes, dtype=int)
        loops = np.asarray(self.loops_accepted, dtype=int).reshape(-1, 2)
        return {"keyframes": np.stack([self.p[kf[:-1]], self.p[kf[1:]]], axis=1),
                "loop_closures": np.stack([self.p[loops[:, 0]], self.p[loops[:, 1]]], axis=1)}

    def summary(self) -> dict:
        """JSON-ready summary: frames, keyframes, loop closures, time split, real-time factor."""
        duration = float(self.t_ns[-1] - self.t_ns[0]) * 1e-9 if len(self.t_ns) > 1 else 0.0
        split = {k: float(v.sum()) for k, v in self.timing.items()}
        split["other"] = max(0.0, self.wall_s - sum(split.values()))
        return {
            "frames_processed": len(self.t_ns),
            "frames_in_input": self.n_input_frames,
            "duration_s": duration,
            "wall_s": self.wall_s,
            "real_time_factor": duration / self.wall_s if self.wall_s > 0 else None,
            "time_split_s": split,
            "keyframes": len(self.keyframes),
            "keyframe_frames": self.keyframes,
            "loop_closures": {"accepted": len(self.loops_accepted), "rejected": sum(self.loops_rejected.values()),
                              "rejected_by": dict(self.loops_rejected),
                              "pairs": [list(p) for p in self.loops_accepted]},
            "tracking_failures": self.tracking_failures,
            "imu_only": self.imu_only(),
            "init": self.init,
            "config": asdict(self.config),
            "warnings": self.warnings,
        }


@dataclass
class _Key:
    """A keyframe: its graph node, time [s] and depth pyramid."""

    node: int
    t: float
    kf: Keyframe


def _predict(s: NavState, pim, dt: float, g: float) -> NavState:
    """State after ``pim`` (CPI eq. 53-54 with the linearization biases)."""
    gW = gravity_vector(g)
    return NavState(s.R @ pim.dR, s.p + s.v * dt + 0.5 * gW * dt * dt + s.R @ pim.alpha,
                    s.v + gW * dt + s.R @ pim.beta, s.bg, s.ba)


def _initial_state(inp: DirectInput, t0: float, cfg: DirectConfig) -> tuple[NavState, dict]:
    ds = inp.ds
    if cfg.init in ("auto", "static"):
        try:
            st = static_initialization(ds.imu, t0, accel_bias=cfg.accel_bias)
            return st.state, {"method": "static", "rest_interval_s": st.interval}
        except DegenerateProblemError as exc:
            if cfg.init == "static" or ds.ground_truth is None:
                raise VinkitError(f"cannot initialize: {exc}" + ("" if cfg.init == "static" else
                                  "; and the recording has no ground truth for init='groundtruth'"),
                                  source=ds.root) from None
    gt = ds.ground_truth
    if gt is None:
        raise VinkitError("init='groundtruth' needs state_groundtruth_estimate0", source=ds.root)
    i = int(np.argmin(np.abs(gt.t - t0)))
    if abs(gt.t[i] - t0) > 0.05:
        raise VinkitError(f"no ground-truth state within 50 ms of the first frame (t = {t0:.3f} s)", source=ds.root)
    bg = gt.bg[i] if np.all(np.isfinite(gt.bg[i])) else np.zeros(3)
    ba = gt.ba[i] if np.all(np.isfinite(gt.ba[i])) else np.zeros(3)
    v = gt.v[i] if np.all(np.isfinite(gt.v[i])) else np.zeros(3)
    return NavState(gt.R[i], gt.p[i], v, bg, ba), {"method": "groundtruth", "t": float(gt.t[i])}


class _Runner:
    """The frame loop's state (module docstring)."""

    def __init__(self, inp: DirectInput, cfg: DirectConfig):
        self.inp, self.cfg = inp, cfg
        self.rig = inp.rig
        self.T_BR = inp.rig.T_BR
        self.keys: list[_Key] = []
        self.current: _Key | None = None
        self.loops: list[tuple[int, int]] = []
        self.rejected = {"alignment": 0, "photometric": 0, "chi2": 0}
        self.failures = 0
        # [first, end) node ranges of consecutive frames without an accepted alignment
        self.stretches: list[list[int]] = []
        self.timing = {k: [] for k in TIMING_KEYS}
        from scipy.stats import chi2

        self.chi2_limit = float(chi2.ppf(cfg.loop_chi2_prob, 6))

    def lost_for(self, j: int, t_ns: np.ndarray) -> tuple[int, float]:
        """Frames without an accepted alignment in the stretch up to frame ``j`` (``j`` included,
        once its own alignment is decided) and the time [s] from the last aligned frame to ``j``
        (``t_ns``: every processed frame's time [ns]); ``(0, 0.0)`` when vision is not lost."""
        if not self.stretches or self.stretches[-1][1] not in (j, j + 1):
            return 0, 0.0
        a, b = self.stretches[-1]
        return b - a, float(t_ns[j] - t_ns[a - 1]) * 1e-9

    def _clock(self, key: str, dt: float) -> None:
        self.timing[key][-1] += dt

    def _image(self, k: int, side: int) -> np.ndarray:
        """Rectified left (``side`` 0) or right (1) image of synchronized frame ``k``. A query frame
        needs only its left image; the right one is read when the frame becomes a keyframe."""
        ds, t = self.inp.ds, self.inp.t_ns[k]
        cam = ds.cameras[(self.inp.left, self.inp.right)[side]]
        img = cam.image(int(np.searchsorted(cam.t_ns, t)))
        pair = self.rig.rectify(img, None, source=f"frame {t} ns") if side == 0 else \
            self.rig.rectify(None, img, source=f"frame {t} ns")
        return pair[side]

    def _relative(self, s_k: NavState, s_j: NavState) -> tuple[Array, Array]:
        """Predicted ``T_KQ`` of the rectified cameras from two body states."""
        T = T_inv(make_T(s_k.R, s_k.p) @ self.T_BR) @ make_T(s_j.R, s_j.p) @ self.T_BR
        return T[:3, :3], T[:3, 3]

    def _align(self, key: _Key, query: QueryFrame, s_k: NavState, s_j: NavState) -> Alignment:
        R0, p0 = self._relative(s_k, s_j)
        return align(key.kf, query, R0, p0, self.cfg.alignment())

    def _imu_measurement(self, a: Alignment) -> tuple[Array, Array, Array, Array]:
        """``(R_kj, p_kj, Sigma_query, Sigma_keyframe)`` in the IMU frames (eq. 123-124)."""
        R_kj, p_kj, cov_q = camera_to_imu(a.R_KQ, a.p_KQ, a.cov_query, self.T_BR)
        return R_kj, p_kj, cov_q, camera_to_imu(a.R_KQ, a.p_KQ, a.cov_keyframe, self.T_BR)[2]


@contextmanager
def _gtsam_errors(what: str, n: int, t_s: float, lost: tuple[int, float]):
    """Raise GTSAM's RuntimeError (e.g. iSAM2's ``IndeterminateSystemException``) in ``what`` at
    processed frame ``n`` (``t_s`` [s] from the recording's origin) as
    :class:`DegenerateProblemError`, with ``lost``: the frames and time [s] without an accepted
    alignment just before it (:meth:`_Runner.lost_for`)."""
    try:
        yield
    except RuntimeError as exc:
        lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
        detail = " ".join(lines[:2]).rstrip(".") if lines else type(exc).__name__
        k, dt = lost
        why = (f"{k} frames ({dt:.2f} s) without an accepted alignment (IMU only) before it" if k else
               "vision was not lost before it")
        raise DegenerateProblemError(f"GTSAM failed in {what} at frame {n} (t = {t_s:.3f} s): {detail}; {why}",
                                     source="direct VINS") from None


def run_direct(inp: DirectInput, config: DirectConfig | None = None, on_frame=None,
               max_frames: int | None = None) -> DirectResult:
    """Run the direct VINS over ``inp`` (module docstring). Raises :class:`DegenerateProblemError`
    when GTSAM fails on the graph (naming the frame and how long vision was lost before it).

    Args:
        inp: :func:`load_direct_input`.
        config: :class:`DirectConfig`.
        on_frame: called as ``on_frame(i, n)`` after each processed frame.
        max_frames: stop after this many processed frames (None: all).
    """
    cfg = config or DirectConfig()
    ds = inp.ds
    imu = ds.imu
    noise = inp.noise.scaled(cfg.imu_noise_scale) if cfg.imu_noise_scale != 1.0 else inp.noise
    t_all = (inp.t_ns - ds.t_origin_ns) * 1e-9
    sel = np.flatnonzero((t_all >= imu.t[0]) & (t_all <= imu.t[-1]))[:: cfg.frame_stride]
    if max_frames is not None:
        sel = sel[:max_frames]
    if sel.size < 2:
        raise VinkitError("fewer than 2 stereo frames inside the IMU time span", source=ds.root)
    warnings = list(inp.warnings)
    r = _Runner(inp, cfg)
    wall0 = time.perf_counter()
    state, init = _initial_state(inp, float(t_all[sel[0]]), cfg)
    graph = DirectGraph(state, cfg.sigma0)
    graph.update()
    update_s = []
    for k in TIMING_KEYS:
        r.timing[k].append(0.0)
    tic = time.perf_counter()
    prev_left, prev_right = r._image(sel[0], 0), r._image(sel[0], 1)
    prev_query = QueryFrame(prev_left, cfg.levels)
    r._clock("images", time.perf_counter() - tic)
    tic = time.perf_counter()
    r.current = _Key(0, float(t_all[sel[0]]), make_keyframe(prev_left, prev_right, r.rig.intrinsics, r.rig.baseline,
                                                            cfg.depth()))
    r.keys.append(r.current)
    r._clock("keyframes", time.perf_counter() - tic)
    s_prev = state
    for n, fi in enumerate(sel[1:], start=1):
        for k in TIMING_KEYS:
            r.timing[k].append(0.0)
        t_prev, t_j = float(t_all[sel[n - 1]]), float(t_all[fi])
        tic = time.perf_counter()
        sl = window_slice(imu.t, t_prev, t_j)
        pim = preintegrate(imu.t[sl], imu.gyro[sl], imu.accel[sl], t_prev, t_j, cfg.model, s_prev.bg, s_prev.ba,
                           noise=noise, R_lin=s_prev.R, gravity=cfg.gravity, sampling=cfg.imu_sampling)
        pred = _predict(s_prev, pim, t_j - t_prev, cfg.gravity)
        j = graph.add_frame(pim, pred)
        r._clock("preintegration", time.perf_counter() - tic)
        tic = time.perf_counter()
        left = r._image(fi, 0)
        query = QueryFrame(left, cfg.levels)
        r._clock("images", time.perf_counter() - tic)
        a = None
        key = r.current
        tic = time.perf_counter()
        with _gtsam_errors("the keyframe's estimate", j, t_j, r.lost_for(j, inp.t_ns[sel])):
            s_key = s_prev if key.node == j - 1 else graph.state(key.node)
        if predicted_overlap(key.kf, *r._relative(s_key, pred)) >= cfg.min_overlap:
            a = r._align(key, query, s_key, pred)
            if not (a.ok and a.inlier_fraction >= cfg.min_inlier_fraction):
                a = None
        r._clock("alignment", time.perf_counter() - tic)
        if a is None and key.node != j - 1:
            tic = time.perf_counter()
            prev_right = r._image(sel[n - 1], 1)
            r._clock("images", time.perf_counter() - tic)
            tic = time.perf_counter()
            key = _Key(j - 1, t_prev, make_keyframe(prev_left, prev_right, r.rig.intrinsics, r.rig.baseline,
                                                    cfg.depth()))
            r.keys.append(key)
            r.current = key
            r._clock("keyframes", time.perf_counter() - tic)
            tic = time.perf_counter()
            a = r._align(key, query, s_prev, pred)
            if not (a.ok and a.inlier_fraction >= cfg.min_inlier_fraction):
                a = None
            r._clock("alignment", time.perf_counter() - tic)
            if cfg.loop_closure:
                tic = time.perf_counter()
                with _gtsam_errors("loop closure", j, t_j, r.lost_for(j, inp.t_ns[sel])):
                    _close_loops(r, graph, key, prev_query, s_prev)
                r._clock("loop_closure", time.perf_counter() - tic)
        if a is not None:
            R_kj, p_kj, cov_q, cov_k = r._imu_measurement(a)
            graph.add_relative(key.node, j, R_kj, p_kj, cov_q, cov_keyframe=cov_k)
        else:
            r.failures += 1
            if r.stretches and r.stretches[-1][1] == j:
                r.stretches[-1][1] = j + 1
            else:
                r.stretches.append([j, j + 1])
        tic = time.perf_counter()
        with _gtsam_errors("the iSAM2 update", j, t_j, r.lost_for(j, inp.t_ns[sel])):
            graph.update()
            s_prev = graph.state(j)
        dt = time.perf_counter() - tic
        update_s.append(dt)
        r._clock("isam2", dt)
        prev_left, prev_query = left, query
        if on_frame is not None:
            on_frame(n, len(sel))
    last = len(sel) - 1
    with _gtsam_errors("the final estimate", last, float(t_all[sel[last]]), r.lost_for(last, inp.t_ns[sel])):
        R, p = graph.poses()
    wall = time.perf_counter() - wall0
    if r.failures > 0.2 * len(sel):
        warnings.append(f"{r.failures} of {len(sel)} frames had no accepted alignment: IMU only there")
    res = DirectResult(inp.t_ns[sel], R, p, [k.node for k in r.keys], r.loops, r.rejected,
                       {k: np.array(v) for k, v in r.timing.items()}, wall, len(inp.t_ns), init, r.failures, cfg,
                       warnings, np.array(update_s), [(a, b) for a, b in r.stretches])
    for a, b in res.imu_only_stretches:
        d = res._span_s(a, b)
        if d > cfg.imu_only_warn_s:
            t_a = float(t_all[sel[a]])
            res.warnings.append(f"vision lost for {d:.2f} s ({b - a} frames without an accepted alignment from "
                                f"t = {t_a:.3f} s): IMU only there, the estimate drifts")
    return res


def systematic_covariance(R_W: Array, p_W: Array, p_kj_m: Array, sigma: float) -> Array:
    """6x6 covariance (``[e_theta, e_p]`` of eq. 125 in frame k) of the error that a systematic
    translation error ``A`` of the alignments (``p_m = (I + A) p`` in every alignment's own IMU
    frame, entries i.i.d. with std ``sigma``) leaves in a loop closure's residual.

    The prediction of ``x_j`` in ``x_k`` composes the keyframe chain ``k = 0, 1, ..., n = j``
    (``R_W``, ``p_W``: (n+1, 3, 3), (n+1, 3) keyframe poses, body to world), each link measured
    with ``(I + A) p_l``, ``p_l = R_l^T (p_{l+1} - p_l)``: its error is
    ``sum_l R_k^T R_l A p_l``; the loop closure's own is ``A p_kj_m``. With row-major ``vec(A)``,
    ``A p = (I_3 kron p^T) vec(A)``, so the residual's error is ``G vec(A)`` with
    ``G = sum_l R_k^T R_l (I_3 kron p_l^T) - I_3 kron p_kj_m^T`` and the covariance is
    ``sigma^2 G G^T`` in the position block. The IMU, which would tell part of ``A`` (it measures
    the metric motion), is left out: an upper bound.
    """
    def kron(p: Array) -> Array:
        return np.kron(np.eye(3), np.asarray(p, float)[None, :])

    G = -kron(p_kj_m)
    Rk = R_W[0]
    for a in range(len(p_W) - 1):
        G += Rk.T @ R_W[a] @ kron(R_W[a].T @ (p_W[a + 1] - p_W[a]))
    Q = np.zeros((6, 6))
    Q[3:, 3:] = sigma ** 2 * G @ G.T
    return Q


def _close_loops(r: _Runner, graph: DirectGraph, new: _Key, query: QueryFrame, s_new: NavState) -> None:
    """Loop-closure candidates for the new keyframe ``new`` (state ``s_new``; module docstring, step 4)."""
    cfg = r.cfg
    cands = []
    for old in r.keys[:-1]:
        if new.t - old.t < cfg.loop_min_age_s:
            continue
        s_old = graph.state(old.node)
        ov = predicted_overlap(old.kf, *r._relative(s_old, s_new))
        if ov >= cfg.loop_min_overlap:
            cands.append((ov, old, s_old))
    cands.sort(key=lambda c: -c[0])
    for _, old, s_old in cands[: cfg.loop_max_candidates]:
        a = r._align(old, query, s_old, s_new)
        if not a.ok:
            r.rejected["alignment"] += 1
            continue
        if a.inlier_fraction < cfg.loop_inlier_fraction:
            r.rejected["photometric"] += 1
            continue
        # the old keyframe's share is not that of its tracking factors (a wider baseline weighs its
        # disparities more): one independent measurement with the whole covariance
        R_kj, p_kj, cov_q, cov_k = r._imu_measurement(a)
        cov = cov_q + cov_k
        chain = [key.node for key in r.keys if old.node <= key.node < new.node]
        states = [graph.state(n) for n in chain] + [s_new]
        Q = systematic_covariance(np.array([s.R for s in states]), np.array([s.p for s in states]), p_kj,
                                  cfg.loop_systematic_sigma)
        if graph.relative_chi2(old.node, new.node, R_kj, p_kj, cov, cov_prediction=Q) > r.chi2_limit:
            r.rejected["chi2"] += 1
            continue
        graph.add_relative(old.node, new.node, R_kj, p_kj, cov)
        r.loops.append((old.node, new.node))
