"""Benchmark of the sliding-window VIO: real-time factor, time split, peak memory.

Runs, in one process (so the ratios compare like with like on a shared machine):

1. simulated stereo at EuRoC rates (20 Hz stereo, 200 Hz IMU, ``--features`` per frame) along the
   real V1_01 trajectory, with the vectorized per-track visual factor and the Schur-complement
   window solver (the defaults);
2. the same sequence (first ``--baseline-s`` seconds) with ``gtsam.LevenbergMarquardtOptimizer``
   on the same factor graph (``solver="gtsam"``, the previous path): the per-frame cost ratio and
   the final-position difference of the two;
3. the same prefix with one GTSAM CustomFactor per observation and GTSAM's robust Cauchy noise
   model (the reference variant of the visual factor, GTSAM solver);
4. the real monocular EuRoC V1_01 tracks (30 s), if ``../shared`` is there.

Real-time factor = sequence duration / processing time (wall clock and process CPU time; the CPU
figure is what the code costs when the machine is shared).

    .venv/bin/python benchmarks/vio_bench.py [--duration 10] [--features 100] [--baseline-s 3]
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np

from vinkit.datasets import shared_dir
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.estimator import NavState
from vinkit.estimation.vio.pipeline import VioInput, load_input, run_vio
from vinkit.sensors import EUROC_IMU_NOISE
from vinkit.sim import SimConfig, simulate_dataset


def _sim_input(duration: float, features: int) -> tuple[VioInput, NavState]:
    traj = shared_dir() / "data" / "trajectories" / "euroc_V1_01_easy.txt"
    data = simulate_dataset(SimConfig(trajectory=str(traj), duration=duration, t_offset=20.0,
                                      n_features=features, cam_rate=20.0, imu_rate=200.0))
    gt = data.ground_truth
    inp = VioInput(data.imu, EUROC_IMU_NOISE, data.tracks, data.calibs, data.trajectory.t_origin_ns, "sim")
    return inp, NavState(gt.R[0], gt.p[0], gt.v[0], gt.bg[0], gt.ba[0])


def _prefix(inp: VioInput, seconds: float) -> VioInput:
    f = inp.features
    return VioInput(inp.imu, inp.noise, f.select(f.t_ns < f.t_ns.min() + int(seconds * 1e9)), inp.calibs,
                    inp.t_origin_ns, inp.source)


def _report(name: str, res) -> dict:
    s = res.summary()
    n = s["frames_processed"]
    split = s["time_split_s"]
    total = sum(split.values())
    print(f"{name}: {n} frames, {s['duration_s']:.1f} s of data, wall {s['wall_s']:.1f} s "
          f"(RTF {s['real_time_factor']:.2f}), CPU {s['cpu_s']:.1f} s (RTF {s['real_time_factor_cpu']:.2f}), "
          f"{s['mean_landmarks']:.0f} landmarks/window, {1e3 * s['cpu_s'] / n:.1f} ms CPU/frame")
    print("   split: " + ", ".join(f"{k} {100 * v / total:.0f} %" for k, v in split.items()))
    return s


def _per_frame(s: dict) -> float:
    return s["cpu_s"] / s["frames_processed"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    ap.add_argument("--features", type=int, default=100, help="features per frame (default 100)")
    ap.add_argument("--baseline-s", type=float, default=3.0, help="seconds for the baseline (default 3)")
    ap.add_argument("--no-real", action="store_true", help="skip the real-tracks run")
    args = ap.parse_args()
    if shared_dir() is None:
        raise SystemExit("shared data folder not found (set VINKIT_SHARED)")

    tic = time.perf_counter()
    inp, s0 = _sim_input(args.duration, args.features)
    print(f"simulation: {time.perf_counter() - tic:.1f} s")
    # Warm-up (numba compilation) on a short prefix so that neither variant pays for it.
    run_vio(_prefix(inp, 0.5), VioConfig(), init="given", initial_state=s0)
    track = _report("stereo sim, per-track factors", run_vio(inp, VioConfig(), init="given", initial_state=s0))
    short = _prefix(inp, args.baseline_s)
    res_schur = run_vio(short, VioConfig(), init="given", initial_state=s0)
    t_track = _report(f"  same, first {args.baseline_s:.0f} s", res_schur)
    res_gtsam = run_vio(short, VioConfig(solver="gtsam"), init="given", initial_state=s0)
    t_gtsam = _report("  baseline: GTSAM Levenberg-Marquardt on the same graph", res_gtsam)
    dp = float(np.max(np.linalg.norm(res_schur.p - res_gtsam.p, axis=1)))
    print(f"Schur solver is {_per_frame(t_gtsam) / _per_frame(t_track):.2f}x faster per frame than GTSAM LM "
          f"(max position difference {1e3 * dp:.2f} mm)")
    t_obs = _report("  baseline: per-observation factors (GTSAM Robust Cauchy, GTSAM LM)",
                    run_vio(short, VioConfig(visual_factor="observation", solver="gtsam"), init="given",
                            initial_state=s0))
    print(f"per-track factors + Schur solver are {_per_frame(t_obs) / _per_frame(t_track):.2f}x faster per "
          "frame than per-observation factors + GTSAM LM")
    if not args.no_real:
        path = shared_dir() / "data" / "euroc_v101_tracks30s" / "eqvio_processed_30s.csv"
        if path.is_file():
            _report("real mono V1_01 tracks (30 s)", run_vio(load_input(path), VioConfig(imu_noise_scale=3.0)))
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"peak memory (max RSS): {peak_mb:.0f} MB")
    target = track["real_time_factor_cpu"]
    print(f"stereo sim real-time factor (CPU) {target:.2f} vs target 2.0: "
          f"{'met' if target >= 2.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
