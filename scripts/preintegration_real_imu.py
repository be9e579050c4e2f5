"""Real-IMU study: predict EuRoC V1_01 ground-truth relative motion with each preintegration model.

Reads ``../shared/data/euroc_v101_start`` (200 Hz ADIS16448 IMU, 20 Hz ground truth with
velocity and biases). Windows start at ground-truth samples in the moving part (t > 6 s) and
span 1, 2, 4 or 10 ground-truth steps (0.05-0.5 s). Each model integrates with the ground-truth
biases at ``t0`` (and, for cpi2, ``R_lin = R_WB(t0)``); the prediction of the end state from the
true start state is compared with the ground truth:
orientation ``|Log(R1_pred^T R1)|`` [rad], position and velocity errors [m, m/s] (median over
windows). The ground truth is itself a resampled Vicon/filter estimate whose errors exceed the
IMU-noise covariance by an order of magnitude, so it sets the floor of these errors;
differences between the models are the interesting part. Writes
``real_imu_errors.png`` and prints the table.

Usage: ``python scripts/preintegration_real_imu.py OUT_DIR [--stride K]``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from vinkit.datasets import read_groundtruth_csv, read_imu_csv, shared_dir
from vinkit.geometry import Log, gravity_vector
from vinkit.imu import MODELS, preintegrate
from vinkit.sensors import EUROC_IMU_NOISE

STEPS = (1, 2, 4, 10)  # ground-truth steps of 0.05 s
G_W = gravity_vector()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", type=Path)
    parser.add_argument("--stride", type=int, default=3, help="use every K-th ground-truth sample as a start")
    args = parser.parse_args()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    root = (shared_dir() or Path("../shared")) / "data" / "euroc_v101_start" / "mav0"
    imu = read_imu_csv(root / "imu0" / "data.csv")
    gt = read_groundtruth_csv(root / "state_groundtruth_estimate0" / "data.csv", imu.t_origin_ns)
    last = min(len(gt.t) - 1 - max(STEPS), int(np.searchsorted(gt.t, imu.t[-1] - 1.0)))
    starts = np.flatnonzero(gt.t > 6.0)[:: args.stride]
    starts = starts[starts < last]
    table = {}
    print(f"{len(starts)} windows per length; median errors (rot [rad], pos [m], vel [m/s])")
    for steps in STEPS:
        errs = {m: [] for m in MODELS}
        for k in starts:
            k1 = k + steps
            t0, t1 = gt.t[k], gt.t[k1]
            T = t1 - t0
            R0, R1 = gt.R[k], gt.R[k1]
            for m in MODELS:
                pim = preintegrate(imu.t, imu.gyro, imu.accel, t0, t1, m, gt.bg[k], gt.ba[k],
                                   EUROC_IMU_NOISE, R_lin=R0)
                grav = 0.0 if m == "cpi2" else 1.0
                alpha = R0.T @ (gt.p[k1] - gt.p[k] - gt.v[k] * T - grav * 0.5 * G_W * T * T)
                beta = R0.T @ (gt.v[k1] - gt.v[k] - grav * G_W * T)
                errs[m].append([np.linalg.norm(Log(pim.dR.T @ (R0.T @ R1))),
                                np.linalg.norm(alpha - pim.alpha), np.linalg.norm(beta - pim.beta)])
        table[steps] = {m: np.array(v) for m, v in errs.items()}
        for m in MODELS:
            v = table[steps][m]
            med = np.median(v, axis=0)
            print(f"  {steps * 0.05:4.2f} s  {m:<9s} rot {med[0]:.2e}  pos {med[1]:.2e}  vel {med[2]:.2e}")
    plot(table, args.out_dir / "real_imu_errors.png")


def plot(table: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    T = [s * 0.05 for s in STEPS]
    for q, label in enumerate(["orientation [rad]", "position [m]", "velocity [m/s]"]):
        for m in MODELS:
            axes[q].loglog(T, [np.median(table[s][m][:, q]) for s in STEPS], "o-", label=m)
        axes[q].set_xlabel("window [s]")
        axes[q].set_ylabel(f"median {label} error")
        axes[q].grid(True, which="both", alpha=0.3)
    axes[0].legend()
    fig.suptitle("EuRoC V1_01_easy: preintegrated prediction vs ground truth")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
