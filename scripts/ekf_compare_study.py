"""ICRA 2011 Sec. VI.C (Fig. 5-6) over many trials: drift of the full-state vs observable-mode EKF.

Usage: ``.venv/bin/python scripts/ekf_compare_study.py [--trials 100] [--out DIR]``

Prints, per protocol and start, the mean over trials of the error slopes of ``|F|``, ``|V|`` and
roll/pitch, the final ``|F|`` error, and the NEES consistency (fraction of camera times at which
the Monte Carlo mean NEES lies in the chi-square 95 % band), and writes the figures.
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.stats import chi2

from vinkit.studies.ekf_plots import plot_compare
from vinkit.studies.ekf_studies import compare


def nees_band_fraction(tracks, dim: int) -> tuple[float, float]:
    """Mean NEES and the fraction of times its Monte Carlo average is inside the 95 % band."""
    nees = np.array([t.nees for t in tracks])
    ok = np.all(np.isfinite(nees), axis=0)
    mean_t = np.mean(nees[:, ok], axis=0)
    n = len(tracks)
    lo, hi = chi2.ppf([0.025, 0.975], n * dim) / n
    return float(np.mean(mean_t)), float(np.mean((mean_t > lo) & (mean_t < hi)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--closed-form-trials", type=int, default=20)
    parser.add_argument("--out", type=Path, default=Path("/tmp"))
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    runs_cfg = [("icra", "prior", args.trials), ("fnt", "prior", args.trials),
                ("icra", "closed-form", args.closed_form_trials)]
    for protocol, init, trials in runs_cfg:
        if trials < 1:
            continue
        t0 = time.perf_counter()
        summary, runs, info = compare(protocol, trials, 0, None, init)
        n = len(runs[0].scenario.features)
        dims = {"full": 9 + 2 * (n >= 2) + 3 * max(n - 2, 0), "observable": 3 * n + 5}
        print(f"\n== {protocol}, start {init}: {info['trials']} trials ({info['closed_form_failed']} closed-form "
              f"failures), {time.perf_counter() - t0:.0f} s")
        print(f"{'filter':<16}{'|F| slope m/s':>14}{'%/s':>8}{'final |F| m':>12}{'|V| slope':>11}"
              f"{'rp slope deg/s':>16}{'NEES':>8}{'dim':>5}{'in band':>9}{'stopped':>9}")
        for name, attr in (("observable_ekf", "observable"), ("full_ekf", "full")):
            s, i = summary[name], info[name]
            mean_nees, frac = nees_band_fraction([getattr(r, attr) for r in runs], dims[attr])
            print(f"{name:<16}{s['dist_err_slope_m_per_s']:>14.4g}{i['rel_dist_err_slope_pct_per_s']:>8.3g}"
                  f"{s['final_dist_err_m']:>12.4g}"
                  f"{i['speed_err_slope_m_per_s']:>11.3g}{s['roll_pitch_err_slope_deg_per_s']:>16.3g}"
                  f"{mean_nees:>8.2f}{dims[attr]:>5d}{frac:>9.2f}{i['stopped']:>9d}")
        png = args.out / f"ekf_compare_{protocol}_{init}.png"
        plot_compare(runs, png)
        print(f"figure: {png}")


if __name__ == "__main__":
    main()
