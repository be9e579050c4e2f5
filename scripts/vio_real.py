"""The monocular VIO on all 30 s of the real EuRoC V1_01 tracks, evaluated against ground truth.

The estimator never sees the ground truth: it initializes from the rest interval at the start.
The reference is ``groundtruth_imu.txt`` (ground truth in the IMU frame; the 200 Hz file is the
motion-capture marker frame, ~5.6 deg / 4 cm away), so the rotation error is meaningful too.

    .venv/bin/python scripts/vio_real.py [--model cpi2] [--imu-noise-scale 3] [--out traj.txt]
        [--calibrate extrinsics,time-offset]

With ``--calibrate`` the camera-IMU extrinsics and/or time offset are estimated online (issue 16)
and printed with their sigma and their change from the file's calibration.
"""

from __future__ import annotations

import argparse

# The ADIS16448 of V1_01 is noisier than its datasheet once the MAV's rotors turn: the
# accelerometer's per-sample std at rest grows from 0.03 m/s^2 (the datasheet's 2e-3 m/s^2/sqrt(Hz)
# at 200 Hz) to 0.1-1 m/s^2 while they spin up (``scripts/vio_real_images.py`` prints it). Every
# run on this recording's IMU (moving tracks and static images) uses the same factor on the
# datasheet densities.
REAL_IMU_NOISE_SCALE = 3.0


def main() -> None:
    import numpy as np

    from vinkit.datasets import read_tum, shared_dir, write_tum
    from vinkit.estimation.vio.config import VioConfig
    from vinkit.estimation.vio.pipeline import load_input, run_vio
    from vinkit.eval import associate, ate, path_length

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="cpi2", choices=["cpi1", "cpi2", "discrete"])
    ap.add_argument("--imu-noise-scale", type=float, default=REAL_IMU_NOISE_SCALE)
    ap.add_argument("--pose-window", type=int, default=8)
    ap.add_argument("--out", help="write the TUM trajectory here")
    ap.add_argument("--calibrate", default="", help="calibration groups estimated online (VioConfig.calibrate)")
    ap.add_argument("--calib-passes", type=int, default=1, help="passes over the recording (VioConfig.calib_passes)")
    args = ap.parse_args()
    folder = shared_dir() / "data" / "euroc_v101_tracks30s"
    res = run_vio(load_input(folder / "eqvio_processed_30s.csv"),
                  VioConfig(model=args.model, imu_noise_scale=args.imu_noise_scale, pose_window=args.pose_window,
                            calibrate=args.calibrate, calib_passes=args.calib_passes))
    if args.out:
        write_tum(args.out, res.trajectory())
    est, ref = associate(res.trajectory(), read_tum(folder / "groundtruth_imu.txt"))
    s = res.summary()
    print(f"frames {s['frames_processed']}/{s['frames_in_input']}, init {s['init']['method']} "
          f"(rest {s['init']['rest_interval_s'][0]:.2f}-{s['init']['rest_interval_s'][1]:.2f} s), "
          f"RTF wall {s['real_time_factor']:.2f} / CPU {s['real_time_factor_cpu']:.2f}")
    for al in ("posyaw", "se3", "sim3"):
        a = ate(est, ref, al)
        print(f"ATE {al:6s} {a.rmse_m:.4f} m (max {a.max_m:.4f} m), rotation {a.rot_rmse_deg:.3f} deg, "
              f"scale error {abs(a.scale - 1) * 100:.2f} %, "
              f"path {path_length(ref):.2f} m")
    if res.calibration is not None:
        c = res.calibration
        print(f"calibration: td {1e3 * c['td_s']:.2f} ms, change from the file "
              f"{c['change_from_file']['rot_deg'][0]:.3f} deg / {1e3 * c['change_from_file']['trans_m'][0]:.1f} mm, "
              f"sigma {c['sigma']}")
        print(f"T_BS estimated: {c['T_BS'][0].round(5).tolist()}")
        if "intrinsics" in c:
            print(f"intrinsics estimated: {np.round(c['intrinsics'][0], 5).tolist()} "
                  f"(sigma {np.round(c['sigma']['intrinsics'][0], 5).tolist()})")
    for w in s["warnings"]:
        print(f"warning: {w}")


if __name__ == "__main__":
    main()
