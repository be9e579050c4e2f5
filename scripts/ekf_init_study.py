"""FnT 2013 Sec. 3.4 (Fig. 3.2) over many trials: closed-form vs perturbed EKF initialization.

Usage: ``.venv/bin/python scripts/ekf_init_study.py [--trials 100] [--windows 7,21] [--out DIR]``

Runs ``vinkit ekf init-study`` with the papers' thresholds (20 % scale, 4 deg attitude) and
beyond, for the closed-form window of the paper (7 images, [0, 0.6] s) and a longer one, and
prints the divergence / convergence rates and the closed-form start errors. ``--bound`` prints
instead the Cramer-Rao bound of the closed-form start (``vinkit.init.bounds``: exact IMU, exact
extrinsics, the scenario's 1 deg bearings) over the same trials, for each window.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from vinkit.cli.main import main as vinkit


def bound(trials: int, windows: list[int], duration: float) -> dict:
    """Median / max Cramer-Rao bounds of the closed-form start of FnT Sec. 3.4 (scale as the
    least-squares range ratio of ``vinkit.init.bounds``; attitude as the gravity-direction tilt)."""
    from vinkit.init import imu_terms
    from vinkit.init.bounds import cramer_rao
    from vinkit.studies.ekf_scenarios import scenario

    out = {}
    for n in windows:
        rows = []
        for seed in range(trials):
            sc = scenario("fnt", seed, duration)
            R0, p0 = sc.R_WB[0], sc.p_W[0]
            terms = imu_terms(sc.imu.t, sc.imu.gyro, sc.imu.accel, sc.frame_t[:n], bg=sc.bg, ba=sc.ba)
            G = R0.T @ np.array([0.0, 0.0, -sc.gravity])
            b = cramer_rao(terms, np.eye(4), G, R0.T @ sc.v_W[0], (sc.features - p0) @ R0, sc.sigma_bearing)
            rows.append((b.E_scale_pct, b.E_tilt_deg))
        x = np.array(rows)
        out[f"{n} images"] = {"E_scale_pct": {"median": float(np.median(x[:, 0])), "max": float(x[:, 0].max())},
                              "E_tilt_deg": {"median": float(np.median(x[:, 1])), "max": float(x[:, 1].max())}}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--windows", default="7,21", help="closed-form windows [images]")
    parser.add_argument("--scale-error", default="0.1,0.2,0.3")
    parser.add_argument("--attitude-error", default="1,4,6")
    parser.add_argument("--out", type=Path, default=Path("/tmp"))
    parser.add_argument("--bound", action="store_true", help="print the Cramer-Rao bound of the closed form")
    args = parser.parse_args()
    if args.bound:
        windows = [int(w) for w in args.windows.split(",")]
        print(json.dumps(bound(args.trials, windows, args.duration), indent=1))
        return
    for window in args.windows.split(","):
        t0 = time.perf_counter()
        vinkit(["ekf", "init-study", "--scale-error", args.scale_error, "--attitude-error", args.attitude_error,
                "--trials", str(args.trials), "--duration", str(args.duration), "--window", window, "--quiet",
                "--plot", str(args.out / f"ekf_init_study_w{window}.png")])
        print(f"({time.perf_counter() - t0:.0f} s)\n")


if __name__ == "__main__":
    main()
