"""What a user checks first about a recording: rates, gaps, overlap, rest intervals, warnings."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vinkit.datasets.euroc import EurocDataset
from vinkit.datasets.types import ImuData
from vinkit.errors import VinkitError


@dataclass
class StreamStats:
    """Timing statistics of one sensor stream (times in seconds)."""

    count: int
    t_first: float
    t_last: float
    rate_hz: float
    median_gap_s: float
    max_gap_s: float
    n_large_gaps: int

    @property
    def duration_s(self) -> float:
        return self.t_last - self.t_first


def stream_stats(t: np.ndarray, gap_factor: float = 3.0) -> StreamStats:
    """Rate from the median period; gaps larger than ``gap_factor`` periods are counted."""
    t = np.asarray(t, dtype=float)
    if len(t) < 2:
        return StreamStats(len(t), float(t[0]) if len(t) else np.nan, float(t[-1]) if len(t) else np.nan,
                           np.nan, np.nan, np.nan, 0)
    d = np.diff(t)
    med = float(np.median(d))
    return StreamStats(len(t), float(t[0]), float(t[-1]), 1.0 / med, med, float(d.max()),
                       int(np.sum(d > gap_factor * med)))


def check_imu_holes(imu: ImuData, t0: float, t1: float, source, max_periods: float = 2.0) -> None:
    """Raise :class:`VinkitError` when the IMU samples covering ``[t0, t1]`` [s] have a hole longer
    than ``max_periods`` nominal sample periods (the median one): integrating straight across it
    (holding or interpolating a sample for a whole second) gives a silently wrong result."""
    t = imu.t
    i0 = max(int(np.searchsorted(t, t0, side="right")) - 1, 0)
    i1 = min(int(np.searchsorted(t, t1, side="left")), len(t) - 1)
    if i1 <= i0:
        return
    period = float(np.median(np.diff(t)))
    d = np.diff(t[i0:i1 + 1])
    big = np.flatnonzero(d > max_periods * period)
    if len(big):
        k = i0 + int(big[np.argmax(d[big])])
        raise VinkitError(
            f"the IMU data has a {t[k + 1] - t[k]:.3f} s hole at [{t[k]:.3f}, {t[k + 1]:.3f}] s (times from "
            f"the first sample) inside the window [{t0:.3f}, {t1:.3f}] s: more than {max_periods:g} sample "
            f"periods ({1e3 * period:.1f} ms); integrating across it would be wrong", source=source)


def detect_static_intervals(
    imu: ImuData,
    window_s: float = 0.5,
    block_s: float = 0.1,
    gyro_std_max: float = 0.01,
    accel_std_max: float = 0.15,
    min_duration_s: float = 1.0,
    gyro_rate_max: float = 0.2,
    gravity: float = 9.81,
    accel_norm_tol: float = 0.5,
) -> list[tuple[float, float]]:
    """Intervals ``[(t0, t1), ...]`` [s] where the IMU is at rest.

    The signals are first averaged over blocks of ``block_s`` so that motor and frame vibration
    (tens of Hz, up to 1 m/s^2 on a MAV standing on the ground) averages out; a window of
    ``window_s`` is static when the per-axis standard deviation of the block means stays below
    ``gyro_std_max`` [rad/s] and ``accel_std_max`` [m/s^2]. Deviations, not means, are tested, so
    constant biases and gravity do not matter. Steady motion with constant readings (a circle at
    constant speed) is told apart by the means: at rest the mean rate is only the gyro bias
    (``|w| < gyro_rate_max`` [rad/s], larger than any MEMS bias) and the mean specific force has
    the magnitude of gravity within ``accel_norm_tol`` [m/s^2]. Static windows are merged;
    intervals shorter than ``min_duration_s`` are dropped.
    """
    t = imu.t
    if len(t) < 3:
        return []
    dt = float(np.median(np.diff(t)))
    per_block = max(1, int(round(block_s / dt)))
    n_blocks = len(t) // per_block
    blocks_per_window = max(2, int(round(window_s / (per_block * dt))))
    if n_blocks < blocks_per_window:
        return []
    cut = n_blocks * per_block
    g = imu.gyro[:cut].reshape(n_blocks, per_block, 3).mean(axis=1)
    a = imu.accel[:cut].reshape(n_blocks, per_block, 3).mean(axis=1)
    win = np.lib.stride_tricks.sliding_window_view
    g_std = win(g, blocks_per_window, axis=0).std(axis=-1).max(axis=1)
    a_std = win(a, blocks_per_window, axis=0).std(axis=-1).max(axis=1)
    g_mean = win(g, blocks_per_window, axis=0).mean(axis=-1)
    a_mean = win(a, blocks_per_window, axis=0).mean(axis=-1)
    static = (
        (g_std < gyro_std_max)
        & (a_std < accel_std_max)
        & (np.linalg.norm(g_mean, axis=1) < gyro_rate_max)
        & (np.abs(np.linalg.norm(a_mean, axis=1) - gravity) < accel_norm_tol)
    )
    # Window w covers blocks [w, w + blocks_per_window); merge runs of static windows.
    intervals: list[tuple[float, float]] = []
    padded = np.concatenate([[False], static, [False]])
    starts = np.flatnonzero(~padded[:-1] & padded[1:])
    ends = np.flatnonzero(padded[:-1] & ~padded[1:])
    for w0, w1 in zip(starts, ends, strict=True):
        t0 = float(t[w0 * per_block])
        t1 = float(t[min(cut, (w1 - 1 + blocks_per_window) * per_block) - 1])
        if t1 - t0 >= min_duration_s:
            intervals.append((t0, t1))
    return intervals


@dataclass
class RestInterval:
    """A rest interval and the mean IMU readings over its core (edges trimmed)."""

    t0: float
    t1: float
    gyro_mean: np.ndarray
    accel_mean: np.ndarray


def rest_at(imu: ImuData, t: float, max_lead_s: float = 0.5, edge_s: float = 0.25) -> RestInterval | None:
    """The rest interval containing time ``t`` [s] (or starting at most ``max_lead_s`` after it).

    The means are taken ``edge_s`` inside the detected edges (the detector is only block-accurate)
    except at the very start of the recording. At rest the gyroscope mean is the gyro bias and the
    accelerometer mean is ``R_WB^T [0, 0, g] + b_a``. Returns None when the IMU is not at rest there.
    """
    for t0, t1 in detect_static_intervals(imu):
        if t0 - max_lead_s <= t <= t1:
            m = (imu.t >= t0 + edge_s * (t0 > imu.t[0])) & (imu.t <= t1 - edge_s)
            return RestInterval(t0, t1, imu.gyro[m].mean(axis=0), imu.accel[m].mean(axis=0))
    return None


@dataclass
class DatasetReport:
    """Summary of a recording, as ``vinkit info`` prints it."""

    root: str
    duration_s: float
    imu: StreamStats
    cameras: dict[str, StreamStats]
    ground_truth: StreamStats | None
    static_intervals: list[tuple[float, float]]
    overlap_s: float
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        """JSON-ready dictionary with the keys documented for ``vinkit info --json``."""
        def s(st: StreamStats) -> dict:
            return {"count": st.count, "rate_hz": st.rate_hz, "t_first_s": st.t_first,
                    "t_last_s": st.t_last, "duration_s": st.duration_s,
                    "median_gap_s": st.median_gap_s, "max_gap_s": st.max_gap_s,
                    "n_large_gaps": st.n_large_gaps}

        return {
            "dataset": self.root,
            "duration_s": self.duration_s,
            "imu": s(self.imu),
            "cameras": [{"name": k, **s(v)} for k, v in self.cameras.items()],
            "ground_truth": {"present": self.ground_truth is not None,
                             **(s(self.ground_truth) if self.ground_truth else {})},
            "imu_camera_overlap_s": self.overlap_s,
            "static_intervals": [{"t0_s": a, "t1_s": b} for a, b in self.static_intervals],
            "moving": _moving(self.static_intervals, self.imu),
            "warnings": self.warnings,
        }


def _moving(static: list[tuple[float, float]], imu: StreamStats) -> list[dict]:
    edges = [imu.t_first] + [x for iv in static for x in iv] + [imu.t_last]
    out = []
    for a, b in zip(edges[0::2], edges[1::2], strict=False):
        if b - a > 2.0 * imu.median_gap_s:  # not the one-sample seam at a rest interval's edge
            out.append({"t0_s": a, "t1_s": b})
    return out


def inspect_dataset(ds: EurocDataset) -> DatasetReport:
    """Rates, gaps, overlap, rest intervals and warnings of a loaded EuRoC-layout dataset."""
    warnings = list(ds.warnings)
    imu = stream_stats(ds.imu.t)
    if imu.n_large_gaps:
        warnings.append(f"imu0: {imu.n_large_gaps} gaps longer than 3x the nominal period "
                        f"(largest {imu.max_gap_s * 1e3:.1f} ms)")
    if ds.imu_rate_hz and abs(imu.rate_hz - ds.imu_rate_hz) > 0.05 * ds.imu_rate_hz:
        warnings.append(f"imu0: measured rate {imu.rate_hz:.1f} Hz differs from sensor.yaml "
                        f"rate_hz {ds.imu_rate_hz:g}")
    cams = {}
    t0s, t1s = [imu.t_first], [imu.t_last]
    for cam in ds.cameras:
        st = stream_stats(cam.t)
        cams[cam.name] = st
        t0s.append(st.t_first)
        t1s.append(st.t_last)
        if st.n_large_gaps:
            warnings.append(f"{cam.name}: {st.n_large_gaps} dropped frames (gaps > 3x the period, "
                            f"largest {st.max_gap_s * 1e3:.1f} ms)")
        if st.t_first < imu.t_first or st.t_last > imu.t_last:
            warnings.append(f"{cam.name}: frames outside the IMU time range")
    if len(ds.cameras) > 1:
        ref = ds.cameras[0]
        for cam in ds.cameras[1:]:
            n = min(len(ref), len(cam))
            offset = np.median((cam.t_ns[:n] - ref.t_ns[:n]).astype(float)) * 1e-9
            if abs(offset) > 1e-4:
                warnings.append(f"{cam.name}: clock offset of {offset * 1e3:.3f} ms to {ref.name}")
            if len(cam) != len(ref):
                warnings.append(f"{cam.name} has {len(cam)} frames, {ref.name} has {len(ref)}")
    gt = stream_stats(ds.ground_truth.t) if ds.ground_truth is not None else None
    overlap = imu.duration_s
    if cams:
        overlap = max(0.0, min(imu.t_last, *(c.t_last for c in cams.values()))
                      - max(imu.t_first, *(c.t_first for c in cams.values())))
    return DatasetReport(
        root=str(ds.root), duration_s=max(t1s) - min(t0s), imu=imu, cameras=cams,
        ground_truth=gt, static_intervals=detect_static_intervals(ds.imu),
        overlap_s=overlap, warnings=warnings,
    )
