"""Running the stereo tracker over an EuRoC recording: gyro rotations, summary statistics, drawing.

:func:`track_euroc` pairs the two cameras' frames by timestamp, feeds the tracker the camera
rotation between frames from the gyroscope (``vinkit.imu.preintegrate(...).dR`` mapped into cam0
by :func:`vinkit.vision.ransac.camera_rotation`), and returns the observations as
:class:`vinkit.datasets.FeatureTracks` plus per-frame statistics.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from vinkit.datasets import EurocDataset, FeatureTracks, ImuData
from vinkit.datasets.inspect import rest_at
from vinkit.errors import VinkitError
from vinkit.geometry.so3 import Array
from vinkit.vision.camera import CameraModel, epipolar_distance, essential_matrix, relative_pose
from vinkit.vision.ransac import camera_rotation
from vinkit.vision.tracker import FrameStats, StereoTracker, TrackerConfig

#: Called after each frame with (frame index, left image, right image or None, tracker, stats).
FrameCallback = Callable[[int, np.ndarray, "np.ndarray | None", StereoTracker, FrameStats], None]


@dataclass
class TrackingRun:
    """Result of :func:`track_euroc`.

    Attributes:
        tracks: every observation (``features.csv`` rows).
        frames: per-frame statistics in time order.
        cam0, cam1: the camera models used (``cam1`` None for monocular data).
        gyro_bias: bias subtracted from the gyroscope: ``"rest interval T0-T1 s"``, ``"zero"`` or
            ``"none"`` (rotation not used).
        warnings: e.g. left frames without a right frame at the same timestamp.
    """

    tracks: FeatureTracks
    frames: list[FrameStats]
    cam0: CameraModel
    cam1: CameraModel | None
    gyro_bias: str
    warnings: list[str] = field(default_factory=list)

    def summary(self) -> dict[str, float | int | str]:
        """Medians of tracks per frame, track length [frames], stereo epipolar error [px], time."""
        lengths = track_lengths(self.tracks)
        epi = (stereo_epipolar_errors(self.tracks, self.cam0, self.cam1)
               if self.cam1 is not None else np.zeros(0))
        stat = np.array([[f.n_tracks, f.n_stereo, f.ms] for f in self.frames]).reshape(-1, 3)
        nan = float("nan")
        return {
            "n_frames": len(self.frames),
            "n_features": len(lengths),
            "median_tracks": float(np.median(stat[:, 0])) if len(stat) else nan,
            "min_tracks": int(stat[:, 0].min()) if len(stat) else 0,
            "median_stereo": float(np.median(stat[:, 1])) if len(stat) else nan,
            "median_track_length": float(np.median(lengths)) if len(lengths) else nan,
            "epipolar_median_px": float(np.median(epi)) if len(epi) else nan,
            "epipolar_p95_px": float(np.percentile(epi, 95)) if len(epi) else nan,
            "median_ms": float(np.median(stat[:, 2])) if len(stat) else nan,
            "gyro_bias": self.gyro_bias,
        }


def track_lengths(tracks: FeatureTracks, cam_id: int = 0) -> np.ndarray:
    """Number of frames each feature id was observed in camera ``cam_id``."""
    return np.unique(tracks.feature_id[tracks.cam_id == cam_id], return_counts=True)[1]


def stereo_epipolar_errors(tracks: FeatureTracks, cam0: CameraModel, cam1: CameraModel) -> Array:
    """Distance [px, undistorted cam1] of each stereo match to its calibrated epipolar line."""
    left, right = tracks.cam_id == 0, tracks.cam_id == 1
    # Row of each right observation's left partner (same timestamp and id).
    lookup = {key: i for i, key in enumerate(zip(tracks.t_ns[left].tolist(),
                                                 tracks.feature_id[left].tolist(), strict=True))}
    idx = np.array([lookup[key] for key in zip(tracks.t_ns[right].tolist(),
                                               tracks.feature_id[right].tolist(), strict=True)],
                   dtype=int)
    if not len(idx):
        return np.zeros(0)
    E = essential_matrix(relative_pose(cam0, cam1))
    return epipolar_distance(E, tracks.xy[left][idx], tracks.xy[right]) * cam1.focal


def gyro_camera_rotations(imu: ImuData, t: Array, bias: Array | None, T_BC: Array,
                          source: str | Path | None = None) -> list[Array | None]:
    """``R_{C_k C_{k-1}}`` for consecutive frame times ``t`` [s] (None for the first frame).

    Uses :func:`vinkit.imu.preintegrate` (its ``dR = R_{B_{k-1} B_k}``) over each interval of
    ``imu``; ``bias`` (len(t), 3) is the gyroscope bias [rad/s] at each frame (zero if None); the
    bias at the start of an interval is used for it. ``source`` names the IMU in errors.
    """
    from vinkit.imu import preintegrate, window_slice

    out: list[Array | None] = [None]
    for k in range(1, len(t)):
        t0, t1 = float(t[k - 1]), float(t[k])
        if t0 < imu.t[0] or t1 > imu.t[-1]:
            raise VinkitError(f"IMU data ({imu.t[0]:.3f}-{imu.t[-1]:.3f} s) does not cover the "
                              f"frame interval {t0:.3f}-{t1:.3f} s", source)
        sl = window_slice(imu.t, t0, t1)
        bg = np.zeros(3) if bias is None else bias[k - 1]
        pim = preintegrate(imu.t[sl], imu.gyro[sl], imu.accel[sl], t0, t1, bg=bg)
        out.append(camera_rotation(pim.dR, T_BC))
    return out


def track_euroc(dataset: EurocDataset, start: float = 0.0, duration: float | None = None,
                config: TrackerConfig | None = None, use_imu: bool = True,
                on_frame: FrameCallback | None = None) -> TrackingRun:
    """Track ``dataset`` from ``start`` [s after the first cam0 frame] for ``duration`` [s].

    Stereo when the dataset has cam1 (frames paired by identical timestamps; unpaired left frames
    are skipped with a warning). With ``use_imu`` the gyroscope rotation between frames drives the
    2-point RANSAC and KLT prediction; the gyro bias is the mean rate over the rest interval that
    contains the first frame (:func:`vinkit.datasets.inspect.rest_at`), else zero. Ground truth is
    never used.
    """
    if not dataset.cameras:
        raise VinkitError("dataset has no camera (expected mav0/cam0)", dataset.root)
    c0 = dataset.cameras[0]
    c1 = dataset.cameras[1] if len(dataset.cameras) > 1 else None
    cam0 = CameraModel.from_calibration(c0.calib)
    cam1 = CameraModel.from_calibration(c1.calib) if c1 is not None else None
    if len(c0) == 0:
        raise VinkitError("cam0 has no frames", c0.folder / "data.csv")
    t_rel = c0.t - c0.t[0]
    end = np.inf if duration is None else start + duration
    frames = np.flatnonzero((t_rel >= start - 1e-9) & (t_rel <= end + 1e-9))
    if not len(frames):
        raise VinkitError(f"--start {start} s / --duration {duration} s select no frame; cam0 "
                          f"spans 0-{t_rel[-1]:.3f} s", c0.folder / "data.csv")
    warnings: list[str] = []
    right: dict[int, int] = {}
    if c1 is not None:
        right = {int(t): j for j, t in enumerate(c1.t_ns)}
        unpaired = [k for k in frames if int(c0.t_ns[k]) not in right]
        if unpaired:
            warnings.append(f"{len(unpaired)} cam0 frames have no cam1 frame at the same "
                            "timestamp; skipped")
            frames = np.array([k for k in frames if int(c0.t_ns[k]) in right], dtype=int)
    bias_name, rotations = "none", [None] * len(frames)
    if use_imu:
        bias = None
        bias_name = "zero"
        rest = rest_at(dataset.imu, float(c0.t[frames[0]]))
        if rest is not None:
            bias = np.tile(rest.gyro_mean, (len(frames), 1))
            bias_name = f"rest interval {rest.t0:.2f}-{rest.t1:.2f} s"
        rotations = gyro_camera_rotations(dataset.imu, c0.t[frames], bias, cam0.T_BC, dataset.root / "imu0")
    tracker = StereoTracker(cam0, cam1, config)
    stats: list[FrameStats] = []
    for i, k in enumerate(frames):
        img0 = c0.image(int(k))
        img1 = c1.image(right[int(c0.t_ns[k])]) if c1 is not None else None
        stats.append(tracker.process(int(c0.t_ns[k]), img0, img1, rotations[i]))
        if on_frame is not None:
            on_frame(i, img0, img1, tracker, stats[-1])
    return TrackingRun(tracker.tracks(), stats, cam0, cam1, bias_name, warnings)


def draw_tracks(img0: np.ndarray, img1: np.ndarray | None, tracks: FeatureTracks,
                timestamp_ns: int, trail: int = 10) -> np.ndarray:
    """BGR picture of the frame at ``timestamp_ns``: left (and right) image side by side.

    Stereo features are green, mono ones yellow; each left feature has a red trail through its
    last ``trail`` positions; stereo matches are also marked in the right image.
    """
    vis = cv2.cvtColor(img0 if img1 is None else np.hstack([img0, img1]), cv2.COLOR_GRAY2BGR)
    now = tracks.t_ns == timestamp_ns
    left = tracks.select(now & (tracks.cam_id == 0))
    right = tracks.select(now & (tracks.cam_id == 1))
    right_uv = dict(zip(right.feature_id.tolist(), right.uv, strict=True))
    times = np.unique(tracks.t_ns[tracks.t_ns <= timestamp_ns])[-trail:]
    past = tracks.select(np.isin(tracks.t_ns, times) & (tracks.cam_id == 0))
    width = img0.shape[1]
    for fid, uv in zip(left.feature_id.tolist(), left.uv, strict=True):
        hist = past.uv[past.feature_id == fid]
        if len(hist) > 1:
            cv2.polylines(vis, [np.round(hist).astype(np.int32)], False, (0, 0, 255), 1)
        p = (int(round(uv[0])), int(round(uv[1])))
        q = right_uv.get(fid)
        cv2.circle(vis, p, 3, (0, 255, 0) if q is not None else (0, 255, 255), -1)
        if q is not None and img1 is not None:
            qq = (int(round(q[0])) + width, int(round(q[1])))
            cv2.circle(vis, qq, 3, (0, 255, 0), -1)
    return vis
