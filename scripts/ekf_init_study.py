"""FnT 2013 Sec. 3.4 (Fig. 3.2) over many trials: closed-form vs perturbed EKF initialization.

Usage: ``.venv/bin/python scripts/ekf_init_study.py [--trials 100] [--out DIR]``

Runs ``vinkit.estimation.ekf.studies.init_study`` with the papers' thresholds (20 % scale,
4 deg attitude) and beyond, for the closed-form window of the paper (7 images, [0, 0.6] s) and a
longer one, and prints the divergence rates and the closed-form start errors.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

from vinkit.estimation.ekf.plots import plot_init_study
from vinkit.estimation.ekf.studies import init_study


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--windows", default="7,21", help="closed-form windows [images]")
    parser.add_argument("--out", type=Path, default=Path("/tmp"))
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    for window in (int(w) for w in args.windows.split(",")):
        t0 = time.perf_counter()
        summary, runs, info = init_study([0.1, 0.2, 0.3], [1.0, 4.0, 6.0], args.trials, 0, args.duration, window)
        print(f"\n== closed-form window {window} images, {info['trials']} trials of {args.duration:g} s, "
              f"{time.perf_counter() - t0:.0f} s")
        print(json.dumps(summary | {"info": info}, indent=1))
        png = args.out / f"ekf_init_study_w{window}.png"
        plot_init_study(runs, summary, png)
        print(f"figure: {png}")


if __name__ == "__main__":
    main()
