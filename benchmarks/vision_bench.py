"""Front-end speed on one core: ms per EuRoC stereo frame, and RANSAC 2-point vs OpenCV 5-point.

Run: ``.venv/bin/python benchmarks/vision_bench.py [--dataset DIR] [--repeats 3]``

1. The full tracker (grid FAST, temporal KLT + forward-backward, gyro-aided 2-point RANSAC,
   left-to-right KLT with depth hypotheses, epipolar and cheirality checks) on the 95 real V1_01
   frames, against a bare OpenCV baseline measured in the same run (``goodFeaturesToTrack`` once,
   then one temporal and one left-to-right ``calcOpticalFlowPyrLK`` per frame, no checks).
2. RANSAC on 200 synthetic correspondences per "frame" with 1 px noise and 30 % outliers:
   IMU-aided 2-point (and 1-point on planar motion) vs ``cv2.findEssentialMat`` (5-point) and
   ``cv2.findFundamentalMat`` (8-point); time per frame, iterations for 99 % confidence, F1.
"""

from __future__ import annotations

import os

# One core: BLAS/OpenMP pools must be limited before numpy is imported (cv2 below).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from vinkit.datasets import load_euroc, shared_dir  # noqa: E402
from vinkit.geometry import Exp  # noqa: E402
from vinkit.vision.camera import CameraModel  # noqa: E402
from vinkit.vision.frontend import gyro_camera_rotations  # noqa: E402
from vinkit.vision.ransac import (  # noqa: E402
    ransac_1pt,
    ransac_2pt,
    ransac_5pt,
    ransac_8pt,
    required_iterations,
)
from vinkit.vision.tracker import StereoTracker  # noqa: E402


def bench_tracker(path: str, repeats: int) -> None:
    ds = load_euroc(path, load_features=False)
    c0, c1 = ds.cameras
    right = {int(t): j for j, t in enumerate(c1.t_ns)}
    frames = [k for k in range(len(c0)) if int(c0.t_ns[k]) in right]
    imgs = [(c0.image(k), c1.image(right[int(c0.t_ns[k])])) for k in frames]
    cam0, cam1 = CameraModel.from_calibration(c0.calib), CameraModel.from_calibration(c1.calib)
    bias = np.column_stack([np.interp(c0.t[frames], ds.ground_truth.t, ds.ground_truth.bg[:, i])
                            for i in range(3)])
    rots = gyro_camera_rotations(ds.imu, c0.t[frames], bias, cam0.T_BC)
    ours, base = [], []
    for _ in range(repeats):
        tracker = StereoTracker(cam0, cam1)
        for (a, b), k, R in zip(imgs, frames, rots, strict=True):
            t0, cpu0 = time.perf_counter(), time.thread_time()
            tracker.process(int(c0.t_ns[k]), a, b, R)
            ours.append((time.perf_counter() - t0, time.thread_time() - cpu0))
        base += _bare_opencv(imgs)
    ours_ms, base_ms = 1e3 * np.array(ours), 1e3 * np.array(base)
    print(f"tracker  {len(imgs)} stereo frames x {repeats}, 752x480, 1 thread "
          "(wall; CPU time of this thread in brackets, less disturbed by a busy machine)")
    for name, ms in (("vinkit StereoTracker    ", ours_ms), ("bare OpenCV KLT baseline", base_ms)):
        print(f"  {name} median {np.median(ms[:, 0]):6.2f} ms [{np.median(ms[:, 1]):6.2f}]  "
              f"p90 {np.percentile(ms[:, 0], 90):6.2f} ms [{np.percentile(ms[:, 1], 90):6.2f}]")
    print("  target < 15 ms median;  ratio vinkit / bare "
          f"{np.median(ours_ms[:, 0]) / np.median(base_ms[:, 0]):5.2f} "
          f"[{np.median(ours_ms[:, 1]) / np.median(base_ms[:, 1]):5.2f}]")


def _bare_opencv(imgs: list[tuple[np.ndarray, np.ndarray]]) -> list[tuple[float, float]]:
    """(wall, thread CPU) seconds per frame of the minimum OpenCV work, no checks."""
    lk = {"winSize": (21, 21), "maxLevel": 3}
    out, prev, pts = [], None, None
    for a, b in imgs:
        t0, c0 = time.perf_counter(), time.thread_time()
        if prev is None:
            pts = cv2.goodFeaturesToTrack(a, 200, 0.01, 15)
        else:
            pts, _, _ = cv2.calcOpticalFlowPyrLK(prev, a, pts, None, **lk)
        cv2.calcOpticalFlowPyrLK(a, b, pts, None, **lk)
        prev = a
        out.append((time.perf_counter() - t0, time.thread_time() - c0))
    return out


def synthetic_frame(rng: np.random.Generator, n: int, outliers: float, planar: bool,
                    focal: float = 460.0):
    P1 = np.column_stack([rng.uniform(-4, 4, n), rng.uniform(-3, 3, n), rng.uniform(3, 12, n)])
    if planar:
        R = Exp([0.0, 0.0, rng.uniform(-0.1, 0.1)])
        phi = rng.uniform(-np.pi, np.pi)
        t = 0.3 * np.array([np.cos(phi), np.sin(phi), 0.0])
    else:
        R = Exp(rng.normal(0, 0.03, 3))
        t = rng.normal(0, 1, 3)
        t *= 0.3 / np.linalg.norm(t)
    P2 = P1 @ R.T + t
    x1, x2 = P1[:, :2] / P1[:, 2:], P2[:, :2] / P2[:, 2:]
    truth = np.ones(n, bool)
    idx = rng.choice(n, int(outliers * n), replace=False)
    x2[idx] = rng.uniform([-0.8, -0.5], [0.8, 0.5], (len(idx), 2))
    truth[idx] = False
    x1 += rng.normal(0, 1.0 / focal, x1.shape)
    x2 += rng.normal(0, 1.0 / focal, x2.shape)
    return x1, x2, R, truth


def bench_ransac(n_frames: int, outliers: float = 0.3, n: int = 200, focal: float = 460.0) -> None:
    rng = np.random.default_rng(0)
    thr = 3.0 / focal  # ~2 sigma of the Sampson distance with 1 px noise in both views
    gen = {"3d": [synthetic_frame(rng, n, outliers, False) for _ in range(n_frames)],
           "planar": [synthetic_frame(rng, n, outliers, True) for _ in range(n_frames)]}
    solvers = {
        "2-point (gyro R)": ("3d", lambda x1, x2, R: ransac_2pt(x1, x2, R, thr, seed=0), 2),
        "1-point (planar)": ("planar", lambda x1, x2, R: ransac_1pt(x1, x2, R, thr, seed=0), 1),
        "5-point cv2": ("3d", lambda x1, x2, R: ransac_5pt(x1, x2, thr), 5),
        "8-point cv2": ("3d", lambda x1, x2, R: ransac_8pt(x1, x2, thr), 8),
    }
    print(f"ransac   {n_frames} frames x {n} correspondences, 1 px noise, {outliers:.0%} outliers,"
          f" threshold 3 px, 1 thread")
    times = {}
    for name, (kind, fn, s) in solvers.items():
        ms, f1s, iters = [], [], []
        for x1, x2, R, truth in gen[kind]:
            t0 = time.perf_counter()
            res = fn(x1, x2, R)
            ms.append(1e3 * (time.perf_counter() - t0))
            tp = np.sum(res.inliers & truth)
            f1s.append(2 * tp / (res.inliers.sum() + truth.sum()))
            iters.append(res.iterations)
        times[name] = np.median(ms)
        print(f"  {name:18s} median {np.median(ms):6.3f} ms/frame  hypotheses {np.median(iters):5.0f}"
              f" (99 % at {1 - outliers:.0%} inliers: {required_iterations(1 - outliers, s)})"
              f"  median F1 {np.median(f1s):.3f}")
    print(f"  ratio 5-point / 2-point time {times['5-point cv2'] / times['2-point (gyro R)']:6.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = shared_dir()
    parser.add_argument("--dataset", default=None if default is None else
                        str(default / "data" / "euroc_v101_start"))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ransac-frames", type=int, default=200)
    args = parser.parse_args()
    cv2.setNumThreads(1)
    if args.dataset is None:
        print("tracker  skipped: shared data not found (set VINKIT_SHARED)")
    else:
        bench_tracker(args.dataset, args.repeats)
    bench_ransac(args.ransac_frames)


if __name__ == "__main__":
    main()
