"""The stereo VIO on the real EuRoC V1_01 images (``euroc_v101_start``: 95 frames, rig at rest).

Images go through the front end (``vinkit.vision``), the VIO initializes from the rest interval;
ground truth is read only here, to check the drift (the rig does not move) and the gravity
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
    from vinkit.datasets import shared_dir
    from vinkit.estimation.vio import VioConfig, load_input, run_vio

    moving = run_vio(load_input(shared_dir() / "data" / "euroc_v101_tracks30s" / "eqvio_processed_30s.csv"),
                     VioConfig(imu_noise_scale=3.0))
    return tuple(float(b) for b in moving.ba[-1])


def main() -> None:
    import numpy as np

    from vinkit.datasets import load_euroc, shared_dir
    from vinkit.estimation.vio import VioConfig, load_input, run_vio

    data = shared_dir() / "data"
    folder = data / "euroc_v101_start"
    ba = moving_accel_bias()
    print(f"accelerometer bias from the moving mono run: {np.round(ba, 4).tolist()} m/s^2")
    gt = load_euroc(folder, load_features=False).ground_truth
    inp = load_input(folder)
    for name, cfg in (("uncalibrated", VioConfig()), ("b_a calibrated", VioConfig(accel_bias=ba))):
        res = run_vio(inp, cfg)
        s = res.summary()
        drift = np.linalg.norm(res.p - res.p[0], axis=1)
        z = np.array([0.0, 0.0, 1.0])
        k = int(np.argmin(np.abs(gt.t - res.t[0])))
        g_gt = gt.R[k].T @ z
        angles = [np.degrees(np.arccos(np.clip((R.T @ z) @ g_gt, -1.0, 1.0))) for R in res.R]
        print(f"[{name}] frames {s['frames_processed']}/{s['frames_in_input']}, init {s['init']['method']}, "
              f"{s['mean_landmarks']:.0f} landmarks/window, RTF wall {s['real_time_factor']:.2f} / CPU "
              f"{s['real_time_factor_cpu']:.2f}")
        print(f"[{name}] max drift {1e3 * drift.max():.1f} mm (check: < 20 mm); gravity direction vs ground "
              f"truth {angles[0]:.2f} deg at the start, {angles[-1]:.2f} deg at the end (check: < 0.5 deg)")


if __name__ == "__main__":
    main()
