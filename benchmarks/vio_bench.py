"""Benchmark of the sliding-window VIO: whole runs timed end to end (initialization included).

Runs, in one process with one compute thread (``vinkit.threads``), so that the ratios compare
like with like on a shared machine:

1. the ``vinkit demo`` sequence: 20 Hz stereo, 200 Hz IMU, 60 features, along the real V1_01
   path, with the default ``init="auto"`` (in motion: the closed-form dynamic initialization),
   then the same with ``init="given"`` (ground-truth start) — real-time factor and time split;
2. 10 Hz stereo with ``--features`` (250) per camera along udel_gore (``--udel-s`` seconds, the
   issue's 169.8 s by default): ms per frame next to the OpenVINS figure quoted for the same
   settings on this machine kind (12–16 ms per stereo frame, single-threaded), and the peak RSS;
   then the cost of the long-lived landmarks: the same run with and without them, ``--pairs``
   times each in the order with, without, without, with, with, without, ... (the ratio of the
   means, and each adjacent pair's);
3. the real monocular EuRoC V1_01 tracks (30 s, static initialization at rest);
4. the baseline: GTSAM's Levenberg–Marquardt on the same window factors (``solver="gtsam"``,
   :mod:`vinkit.estimation.vio.reference`) over the first ``--baseline-s`` seconds of (1), with
   the per-frame cost ratio and the largest position difference of the two.

Real-time factor = data duration / wall time of the whole run (``VioResult.wall_s``: from the
start of the initialization to the end of the last frame). Compilation is excluded by a warm-up
(``vinkit compile`` does the same once after installing).

    .venv/bin/python benchmarks/vio_bench.py [--udel-s 169.8] [--features 250] [--baseline-s 3] [--pairs 2]
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np

from vinkit.cli.compile import warm_up
from vinkit.datasets import shared_dir
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.pipeline import VioInput, load_input, run_vio
from vinkit.estimation.vio.window import NavState
from vinkit.sensors import EUROC_IMU_NOISE
from vinkit.sim import SimConfig, simulate_dataset
from vinkit.threads import limit_threads

OPENVINS_MS_PER_FRAME = (12.0, 16.0)  # issue 13: same settings, this machine kind, one thread


def _sim(path: str, duration: float, t_offset: float, features: int, cam_rate: float) -> tuple[VioInput, NavState]:
    data = simulate_dataset(SimConfig(trajectory=str(shared_dir() / "data" / "trajectories" / path),
                                      duration=duration, t_offset=t_offset, n_features=features,
                                      cam_rate=cam_rate, imu_rate=200.0, seed=0))
    gt = data.ground_truth
    inp = VioInput(data.imu, EUROC_IMU_NOISE, data.tracks, data.calibs, data.trajectory.t_origin_ns, path)
    return inp, NavState(gt.R[0], gt.p[0], gt.v[0], gt.bg[0], gt.ba[0])


def _prefix(inp: VioInput, seconds: float) -> VioInput:
    f = inp.features
    return VioInput(inp.imu, inp.noise, f.select(f.t_ns < f.t_ns.min() + int(seconds * 1e9)), inp.calibs,
                    inp.t_origin_ns, inp.source)


def _report(name: str, res) -> dict:
    s = res.summary()
    n = s["frames_processed"]
    split = s["time_split_s"]
    print(f"{name}: {n} frames, {s['duration_s']:.1f} s of data, wall {s['wall_s']:.2f} s "
          f"(real-time factor {s['real_time_factor']:.2f}), {1e3 * s['wall_s'] / n:.1f} ms/frame, "
          f"init {s['init']['method']}, {s['mean_landmarks']:.0f} landmarks/window")
    print("   split [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in split.items()))
    return s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--udel-s", type=float, default=169.8, help="seconds of udel_gore (default 169.8)")
    ap.add_argument("--features", type=int, default=250, help="features per camera on udel_gore (default 250)")
    ap.add_argument("--baseline-s", type=float, default=3.0, help="seconds for the GTSAM baseline (default 3)")
    ap.add_argument("--pairs", type=int, default=2, help="runs with and without long-lived landmarks, each (default 2)")
    args = ap.parse_args()
    if shared_dir() is None:
        raise SystemExit("shared data folder not found (set VINKIT_SHARED)")
    limit_threads(1)
    tic = time.perf_counter()
    warm_up()
    print(f"warm-up (numba cache load or compile): {time.perf_counter() - tic:.1f} s")

    demo, s0 = _sim("euroc_V1_01_easy.txt", 20.0, 20.0, 60, 20.0)
    d = _report("demo sequence (20 Hz stereo, 60 features, V1_01), init auto", run_vio(demo, VioConfig(), init="auto"))
    _report("   same, init given (ground truth)", run_vio(demo, VioConfig(), init="given", initial_state=s0))

    udel, _ = _sim("udel_gore.txt", args.udel_s, 2.1, args.features, 10.0)
    u = _report(f"udel_gore {args.udel_s:.1f} s (10 Hz stereo, {args.features} features/camera), init auto",
                run_vio(udel, VioConfig(), init="auto"))
    ms = 1e3 * u["wall_s"] / u["frames_processed"]
    lo, hi = OPENVINS_MS_PER_FRAME
    print(f"   {ms:.1f} ms/frame vs OpenVINS {lo:.0f}-{hi:.0f} ms/frame (ratio {ms / hi:.2f}-{ms / lo:.2f}); "
          f"real-time factor {u['real_time_factor']:.2f} (target >= 5)")
    # A B B A ...: the machine's speed drifts by 10-30 % within minutes, so the settings alternate
    # (with, without, without, with, with, without, ...) and each adjacent pair gives one ratio.
    runs = [(True, 1e3 * u["wall_s"] / u["frames_processed"])]
    for j in range(1, 2 * args.pairs):
        slam = (j + 1) // 2 % 2 == 0
        name = "   with long-lived landmarks again" if slam else \
            "   without long-lived landmarks (slam_landmarks=0, the window before issue 19)"
        r = _report(name, run_vio(udel, VioConfig() if slam else VioConfig(slam_landmarks=0), init="auto"))
        runs.append((slam, 1e3 * r["wall_s"] / r["frames_processed"]))
    ms = {flag: [t for f, t in runs if f == flag] for flag in (True, False)}
    ratios = [(a[1] / b[1] if a[0] else b[1] / a[1]) for a, b in zip(runs[::2], runs[1::2], strict=True)]
    print(f"   {VioConfig().slam_landmarks} SLAM landmarks cost {np.mean(ms[True]) / np.mean(ms[False]):.2f}x per "
          f"frame ({np.mean(ms[True]):.1f} vs {np.mean(ms[False]):.1f} ms, means of {args.pairs} runs each; adjacent "
          f"pairs {', '.join(f'{q:.2f}' for q in ratios)}; issue 19: within 1.5x)")

    path = shared_dir() / "data" / "euroc_v101_tracks30s" / "eqvio_processed_30s.csv"
    if path.is_file():
        r = _report("real mono V1_01 tracks (30 s), init auto", run_vio(load_input(path), VioConfig(imu_noise_scale=3.0)))
        print(f"   real-time factor {r['real_time_factor']:.2f} (target >= 5)")

    short = _prefix(demo, args.baseline_s)
    # The reference graph has no SLAM landmarks: both sides run the window without them.
    ours = run_vio(short, VioConfig(slam_landmarks=0), init="given", initial_state=s0)
    ref = run_vio(short, VioConfig(solver="gtsam", slam_landmarks=0), init="given", initial_state=s0)
    _report(f"   demo, first {args.baseline_s:.0f} s, native solver", ours)
    _report("   baseline: GTSAM Levenberg-Marquardt on the same factors", ref)
    dp = float(np.max(np.linalg.norm(ours.p - ref.p, axis=1)))
    print(f"native solver {ref.wall_s / ours.wall_s:.2f}x faster than GTSAM LM (max position difference "
          f"{1e3 * dp:.2f} mm)")
    print(f"demo real-time factor {d['real_time_factor']:.2f} (target >= 3)")
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"peak memory (max RSS of the whole benchmark): {peak_mb:.0f} MB (target < 500 MB for 172 s)")


if __name__ == "__main__":
    main()
