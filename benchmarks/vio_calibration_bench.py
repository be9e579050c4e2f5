"""Per-frame cost of the online calibration groups (issue 16), each on vs off in the same run.

One simulated recording (udel_gore from 20 s, ``--duration`` s, 10 Hz stereo or mono, 200 Hz IMU,
``--features`` per camera, 1 px; exact calibration, so every run sees the same tracks). Each
calibration setting (each group alone, extrinsics with the offset, all three) runs right after a
run without calibration (a first run warms the kernels), so that each ratio compares two runs made
back to back on a shared machine. Prints ms per frame (wall clock of the whole run,
initialization included), the optimization's share, and the ratio to the run without.

    .venv/bin/python benchmarks/vio_calibration_bench.py [--duration 20] [--features 250] [--mono]
"""

from __future__ import annotations

import argparse

from vinkit.datasets import shared_dir
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.pipeline import VioInput, run_vio
from vinkit.sensors import EUROC_IMU_NOISE
from vinkit.sim import SimConfig, simulate_dataset
from vinkit.threads import limit_threads

GROUPS = ("time-offset", "extrinsics", "intrinsics", "extrinsics,time-offset", "extrinsics,time-offset,intrinsics")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--features", type=int, default=250)
    ap.add_argument("--mono", action="store_true")
    args = ap.parse_args()
    limit_threads(1)
    traj = shared_dir() / "data" / "trajectories" / "udel_gore.txt"
    data = simulate_dataset(SimConfig(trajectory=str(traj), duration=args.duration, t_offset=20.0, cam_rate=10.0,
                                      n_features=args.features, seed=2))
    feats = data.tracks.select(data.tracks.cam_id < 1) if args.mono else data.tracks
    calibs = data.calibs[:1] if args.mono else data.calibs
    inp = VioInput(data.imu, EUROC_IMU_NOISE, feats, calibs, data.trajectory.t_origin_ns, "sim")
    def ms(groups: str) -> tuple[float, float]:
        res = run_vio(inp, VioConfig(calibrate=groups), init="auto")
        return 1e3 * res.wall_s / len(res.t), 1e3 * res.time_split()["optimization"] / len(res.t)

    ms("extrinsics,time-offset,intrinsics")  # compiles every kernel path
    print(f"udel_gore {args.duration:.0f} s, {'mono' if args.mono else 'stereo'}, {args.features} features/camera")
    print(f"{'calibrate':34s} {'ms/frame':>9s} {'optimization':>13s} {'without':>8s} {'ratio':>6s}")
    for g in GROUPS:
        base, _ = ms("")
        t, opt = ms(g)
        print(f"{g:34s} {t:9.2f} {opt:13.2f} {base:8.2f} {t / base:6.2f}")


if __name__ == "__main__":
    main()
