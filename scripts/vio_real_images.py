"""The stereo VIO on the real EuRoC V1_01 images (``euroc_v101_start``: 95 frames, rig at rest).

Images go through the front end (``vinkit.vision``), the VIO initializes from the rest interval;
ground truth is read only here, to check the drift (the rig rests, shaken by its rotors) and the gravity
direction of the estimate against the ground truth's.

At rest the accelerometer bias and the tilt cannot be told apart, so the run is repeated with the
accelerometer bias calibrated the way a user would: the final ``b_a`` of the monocular VIO on the
moving tracks of the same recording and IMU (``euroc_v101_tracks30s``, no ground truth used),
passed as ``VioConfig.accel_bias`` (``vinkit run --accel-bias``).

    .venv/bin/python scripts/vio_real_images.py
"""

from __future__ import annotations


def moving_accel_bias() -> tuple[float, float, float]:
    """The final ``b_a`` [m/s^2] of the monocular VIO on the moving tracks of V1_01 (no ground truth)."""
    from vio_real import REAL_IMU_NOISE_SCALE

    from vinkit.datasets import shared_dir
    from vinkit.estimation.vio import VioConfig, load_input, run_vio

    moving = run_vio(load_input(shared_dir() / "data" / "euroc_v101_tracks30s" / "eqvio_processed_30s.csv"),
                     VioConfig(imu_noise_scale=REAL_IMU_NOISE_SCALE))
    return tuple(float(b) for b in moving.ba[-1])


def vibration(imu, t0: float, t1: float, block_s: float = 0.5) -> list[float]:
    """Largest per-axis std [m/s^2] of the accelerometer samples in each ``block_s`` block of [t0, t1]."""
    import numpy as np

    out = []
    for a in np.arange(t0, t1, block_s):
        sel = (imu.t >= a) & (imu.t < a + block_s)
        out.append(float(imu.accel[sel].std(axis=0).max()))
    return out


def main() -> None:
    import numpy as np
    from vio_real import REAL_IMU_NOISE_SCALE

    from vinkit.datasets import load_euroc, shared_dir
    from vinkit.estimation.vio import VioConfig, load_input, run_vio

    data = shared_dir() / "data"
    folder = data / "euroc_v101_start"
    ba = moving_accel_bias()
    print(f"accelerometer bias from the moving mono run: {np.round(ba, 4).tolist()} m/s^2")
    rec = load_euroc(folder, load_features=False)
    gt = rec.ground_truth
    inp = load_input(folder)
    runs = (("datasheet IMU noise, uncalibrated", VioConfig()),
            (f"IMU noise x{REAL_IMU_NOISE_SCALE:g}, uncalibrated", VioConfig(imu_noise_scale=REAL_IMU_NOISE_SCALE)),
            (f"IMU noise x{REAL_IMU_NOISE_SCALE:g}, b_a calibrated",
             VioConfig(imu_noise_scale=REAL_IMU_NOISE_SCALE, accel_bias=ba)))
    for i, (name, cfg) in enumerate(runs):
        res = run_vio(inp, cfg)
        if i == 0:
            std = vibration(rec.imu, res.t[0], res.t[-1])
            sel = (gt.t >= res.t[0]) & (gt.t <= res.t[-1])
            moved = np.linalg.norm(gt.p[sel] - gt.p[sel][0], axis=1)
            print(f"accelerometer std per 0.5 s block over the images: {np.round(std, 3).tolist()} m/s^2 "
                  f"(the datasheet's white noise: {inp.noise.sigma_a / np.sqrt(np.median(np.diff(rec.imu.t))):.3f})")
            print(f"ground truth over the images: moves {1e3 * moved.max():.1f} mm at most, "
                  f"{1e3 * moved[-1]:.1f} mm at the end (motion capture noise and the rotors' shake)")
        s = res.summary()
        drift = np.linalg.norm(res.p - res.p[0], axis=1)
        z = np.array([0.0, 0.0, 1.0])
        k = int(np.argmin(np.abs(gt.t - res.t[0])))
        g_gt = gt.R[k].T @ z
        angles = [np.degrees(np.arccos(np.clip((R.T @ z) @ g_gt, -1.0, 1.0))) for R in res.R]
        print(f"[{name}] frames {s['frames_processed']}/{s['frames_in_input']}, init {s['init']['method']}, "
              f"{s['mean_landmarks']:.0f} landmarks/window, RTF wall {s['real_time_factor']:.2f} / CPU "
              f"{s['real_time_factor_cpu']:.2f}")
        print(f"[{name}] max drift {1e3 * drift.max():.1f} mm at {res.t[np.argmax(drift)] - res.t[0]:.2f} s "
              f"(check: < 4 mm), {1e3 * drift[-1]:.1f} mm at the end; gravity direction vs ground truth "
              f"{angles[0]:.2f} deg at the start, {angles[-1]:.2f} deg at the end (check: < 0.5 deg)")


if __name__ == "__main__":
    main()
