"""Simulator benchmark: generation speed and Monte Carlo throughput (ratios measured in this run).

1. Seconds of simulated data per wall-clock second at 200 Hz IMU + 20 Hz stereo with 100 features
   (spline through the real EuRoC V1_01 path, wall landmarks), split into IMU and feature stages,
   plus writing the EuRoC folder.
2. Monte Carlo throughput of ``simulation_trial`` with 1 vs 2 local workers (ratio), and on a
   2-worker Dask ``LocalCluster`` when ``--dask`` is given.

Run: ``.venv/bin/python benchmarks/sim_bench.py [--duration 60] [--trials 16] [--dask]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from vinkit.datasets import shared_dir
from vinkit.sim import SimConfig, WallLandmarks, simulate_dataset, simulate_features, simulate_imu
from vinkit.sim.dataset import make_trajectory
from vinkit.sim.montecarlo import run_trials, simulation_trial
from vinkit.sim.presets import EUROC_CAM0, EUROC_CAM1, EUROC_IMU_NOISE


def _best(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def generation(duration: float) -> None:
    root = shared_dir()
    path = root / "data/trajectories/euroc_V1_01_easy.txt" if root else None
    cfg = SimConfig(trajectory=str(path) if path else "figure-eight", duration=duration,
                    t_offset=10.0 if path else 0.0, imu_rate=200, cam_rate=20, stereo=True,
                    n_features=100, seed=0)
    traj = make_trajectory(cfg)
    cams = [EUROC_CAM0, EUROC_CAM1]
    t_cam = traj.sample_times(20.0)
    t_imu = _best(lambda: simulate_imu(traj, 200.0, EUROC_IMU_NOISE, seed=1))
    t_feat = _best(lambda: simulate_features(traj, t_cam, cams, WallLandmarks(n=3000), n_features=100,
                                             seed=2), repeat=2)
    t_all = _best(lambda: simulate_dataset(cfg), repeat=2)
    with tempfile.TemporaryDirectory() as tmp:
        t_write = _best(lambda: simulate_dataset(cfg, Path(tmp) / "run"), repeat=1)
    print(f"trajectory: {Path(cfg.trajectory).name}, {duration:.0f} s, 200 Hz IMU, 20 Hz stereo, "
          "100 features")
    print(f"  IMU only                 {duration / t_imu:10.0f} s simulated / s wall")
    print(f"  features only            {duration / t_feat:10.1f} s simulated / s wall")
    print(f"  simulate_dataset         {duration / t_all:10.1f} s simulated / s wall")
    print(f"  simulate_dataset + write {duration / t_write:10.1f} s simulated / s wall")


def throughput(trials: int, dask: bool) -> None:
    import os

    print(f"  load average before: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    params = [{"trajectory": "figure-eight", "duration": 20.0, "n_features": 100}]
    rates = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        result = run_trials(simulation_trial, params, seeds=trials, workers=workers, progress=False)
        wall = time.perf_counter() - t0
        assert result.failures.empty, result.failures["error"].tolist()
        rates[workers] = trials / wall
        # Trials in flight on average; below `workers` when process start-up or a busy machine
        # (other users' load) dominates.
        concurrency = result.table["wall_s"].sum() / wall
        print(f"  local workers={workers}: {rates[workers]:6.2f} trials/s ({wall:.1f} s for {trials}), "
              f"{concurrency:.2f} trials in flight on average")
    print(f"  speed-up 2 vs 1 workers: {rates[2] / rates[1]:.2f}x (includes process start-up)")
    if dask:
        from distributed import LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster:
            t0 = time.perf_counter()
            result = run_trials(simulation_trial, params, seeds=trials,
                                scheduler=cluster.scheduler_address, progress=False)
            wall = time.perf_counter() - t0
        print(f"  dask LocalCluster(2): {trials / wall:6.2f} trials/s, "
              f"{trials / wall / rates[1]:.2f}x the 1-worker rate")
        local = run_trials(simulation_trial, params, seeds=trials, workers=1, progress=False)
        same = np.array_equal(local.table["observations"], result.table["observations"])
        print(f"  dask and local tables identical: {same}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated seconds")
    parser.add_argument("--trials", type=int, default=16, help="Monte Carlo trials per executor")
    parser.add_argument("--dask", action="store_true", help="also time a 2-worker Dask LocalCluster")
    args = parser.parse_args()
    generation(args.duration)
    print("Monte Carlo (simulation_trial, 20 s figure-eight, 100 stereo features):")
    throughput(args.trials, args.dask)


if __name__ == "__main__":
    main()
