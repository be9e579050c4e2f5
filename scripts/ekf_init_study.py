"""FnT 2013 Sec. 3.4 (Fig. 3.2) over many trials: closed-form vs perturbed EKF initialization.

Usage: ``.venv/bin/python scripts/ekf_init_study.py [--trials 100] [--windows 7,21] [--out DIR]``

Runs ``vinkit ekf init-study`` with the papers' thresholds (20 % scale, 4 deg attitude) and
beyond, for the closed-form window of the paper (7 images, [0, 0.6] s) and a longer one, and
prints the divergence / convergence rates and the closed-form start errors.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from vinkit.cli.main import main as vinkit


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--windows", default="7,21", help="closed-form windows [images]")
    parser.add_argument("--scale-error", default="0.1,0.2,0.3")
    parser.add_argument("--attitude-error", default="1,4,6")
    parser.add_argument("--out", type=Path, default=Path("/tmp"))
    args = parser.parse_args()
    for window in args.windows.split(","):
        t0 = time.perf_counter()
        vinkit(["ekf", "init-study", "--scale-error", args.scale_error, "--attitude-error", args.attitude_error,
                "--trials", str(args.trials), "--duration", str(args.duration), "--window", window, "--quiet",
                "--plot", str(args.out / f"ekf_init_study_w{window}.png")])
        print(f"({time.perf_counter() - t0:.0f} s)\n")


if __name__ == "__main__":
    main()
