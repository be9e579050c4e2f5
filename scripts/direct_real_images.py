"""The direct VINS on the real EuRoC V1_01 images at rest (``euroc_v101_start``), next to the
sliding-window VIO on the same frames: drift and the gravity direction against the ground truth.

Both are measured the two ways: against the ground truth at the first frame (as
``scripts/vio_real_images.py`` prints it) and against the ground truth at the same time. The rig
is not perfectly still: the script also prints the rotation of the last frame against the first
as the direct alignment, the gyroscope (its bias the mean rate of the first half of the rest
interval, so that a turn late in the interval is not absorbed into it) and the ground truth see
it, and the ground truth's own jitter of the gravity direction (0.5 s blocks against its mean).
Then both systems again with the accelerometer bias of the moving mono run (``--accel-bias``).

    .venv/bin/python scripts/direct_real_images.py
"""

from __future__ import annotations


def _gravity_errors(gt, t, R) -> tuple[float, float, float]:
    """Angles [deg] between estimated and true gravity directions in the body frame: first frame,
    last frame against the truth at the first frame, last frame against the truth at its time."""
    import numpy as np

    z = np.array([0.0, 0.0, 1.0])
    k = [int(np.argmin(np.abs(gt.t - x))) for x in t]

    def ang(Ra, Rb):
        return float(np.degrees(np.arccos(np.clip((Ra.T @ z) @ (Rb.T @ z), -1.0, 1.0))))

    return ang(R[0], gt.R[k[0]]), ang(R[-1], gt.R[k[0]]), ang(R[-1], gt.R[k[-1]])


def main() -> None:
    import numpy as np
    from vio_real_images import moving_accel_bias

    from vinkit.datasets import load_euroc, shared_dir
    from vinkit.estimation.direct.pipeline import DirectConfig, load_direct_input, run_direct
    from vinkit.estimation.vio import VioConfig, load_input, run_vio
    from vinkit.geometry import Exp, Log

    folder = shared_dir() / "data" / "euroc_v101_start"
    gt = load_euroc(folder, load_features=False).ground_truth
    inp = load_direct_input(folder)
    vio_inp = load_input(folder)
    ba = moving_accel_bias()
    print(f"accelerometer bias from the moving mono run: {np.round(ba, 4).tolist()} m/s^2")
    for name, bias in (("uncalibrated", None), ("b_a calibrated", ba)):
        d = run_direct(inp, DirectConfig(init="static", accel_bias=bias))
        v = run_vio(vio_inp, VioConfig(accel_bias=bias))
        td = (d.t_ns - inp.ds.t_origin_ns) * 1e-9
        for system, t, R, p in (("direct", td, d.R, d.p), ("VIO", v.t, v.R, v.p)):
            g0, g1, g1t = _gravity_errors(gt, t, R)
            drift = 1e3 * np.linalg.norm(p - p[0], axis=1).max()
            print(f"[{name}] {system:6s} {len(t)} frames, drift {drift:.1f} mm; gravity vs GT at the first frame "
                  f"{g0:.2f} deg at the start, {g1:.2f} deg at the end; vs GT at the same time {g1t:.2f} deg at the end")
    # the rig's own motion over the interval, seen three ways (body frame, last frame vs first)
    imu = inp.ds.imu
    t0, t1 = float(td[0]), float(td[-1])
    half = (imu.t >= t0) & (imu.t <= 0.5 * (t0 + t1))
    bg = imu.gyro[half].mean(axis=0)
    sel = (imu.t >= t0) & (imu.t < t1)
    R_gyro = np.eye(3)
    for w, dt in zip(imu.gyro[sel][:-1], np.diff(imu.t[sel]), strict=True):
        R_gyro = R_gyro @ Exp((w - bg) * dt)
    k0, k1 = (int(np.argmin(np.abs(gt.t - x))) for x in (t0, t1))
    for what, R in (("direct alignment", d.R[0].T @ d.R[-1]), ("gyroscope", R_gyro),
                    ("ground truth", gt.R[k0].T @ gt.R[k1])):
        print(f"rotation last vs first frame, {what:16s}: {np.round(np.degrees(Log(R)), 3).tolist()} deg")
    rest = (gt.t >= t0) & (gt.t <= t1)
    gz = np.einsum("kji,j->ki", gt.R[rest], [0.0, 0.0, 1.0])
    m = gz.mean(axis=0) / np.linalg.norm(gz.mean(axis=0))
    blocks = [gz[(gt.t[rest] >= a) & (gt.t[rest] < a + 0.5)].mean(axis=0) for a in np.arange(t0, t1, 0.5)]
    dev = [np.degrees(np.arccos(np.clip(b @ m / np.linalg.norm(b), -1, 1))) for b in blocks]
    print(f"ground truth's gravity direction at rest ({rest.sum()} samples): 0.5 s block means within "
          f"{max(dev):.2f} deg of their mean (rms {np.sqrt(np.mean(np.square(dev))):.2f} deg)")


if __name__ == "__main__":
    main()
