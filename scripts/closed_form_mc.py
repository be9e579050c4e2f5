"""Long Monte Carlo studies of the closed form (issue 5): FnT Table 3.2, ICRA Sec. VI.B, FnT Table 4.1.

Usage (all print JSON lines; ``--out DIR`` also writes the tables and figures)::

    .venv/bin/python scripts/closed_form_mc.py table32  --trials 1000 --workers 2
    .venv/bin/python scripts/closed_form_mc.py icra     --trials 1000 --workers 2
    .venv/bin/python scripts/closed_form_mc.py outliers --trials 200  --workers 2
    .venv/bin/python scripts/closed_form_mc.py sweep    --trials 40   --workers 2   # window length
    .venv/bin/python scripts/closed_form_mc.py bound    --trials 200  --workers 2   # Cramer-Rao

Seeds are ``0 .. trials-1``; every trial depends only on its seed (``vinkit.studies.closed_form_protocols``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from functools import partial
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # small problems: BLAS threads only contend

import numpy as np  # noqa: E402

from vinkit.sim.montecarlo import run_trials  # noqa: E402
from vinkit.studies import closed_form_protocols as protocols  # noqa: E402
from vinkit.studies.closed_form_mc import mc_figure, mc_results  # noqa: E402

PAPER_TABLE32 = {
    "1": {"E_v": 0.0809, "E_scale_pct": 2.5482, "E_roll_deg": 0.4870, "E_pitch_deg": 0.4745},
    "2": {"E_v": 0.0083, "E_scale_pct": 0.6063, "E_roll_deg": 0.0948, "E_pitch_deg": 0.0950},
    "5": {"E_v": 0.0071, "E_scale_pct": 0.5418, "E_roll_deg": 0.0874, "E_pitch_deg": 0.0848},
}
PAPER_ICRA = {"E_dist_pct": 3.2, "E_speed_pct": 2.8, "E_roll_deg": 0.18, "E_pitch_deg": 0.22}
PAPER_TABLE41 = {
    "0.1": {"MI_V": 22, "MI_rp": 13, "MI_all": 29, "FI_V": 11, "FI_rp": 0.7, "FI_all": 0.07},
    "0.4": {"MI_V": 33, "MI_rp": 18, "MI_all": 42, "FI_V": 14, "FI_rp": 6.9, "FI_all": 0.09},
}


def table32(args) -> dict:
    out = {"paper": PAPER_TABLE32, "n_images": protocols.SPECS["fnt"].n_images}
    for refine in (True, False):
        trials = args.trials if refine else max(1, args.trials // 5)
        res = run_trials(partial(protocols.run_trial, refine=refine),
                         params={"protocol": ["fnt"], "n_features": [1, 2, 5]},
                         seeds=trials, workers=args.workers, progress=False)
        key = "refined" if refine else "plain_closed_form"
        out[key] = mc_results(res.table, [1, 2, 5])["results"]
        if args.out:
            res.table.to_csv(args.out / f"table32_{key}.csv", index=False)
            mc_figure(res.table, [1, 2, 5], str(args.out / f"table32_{key}.png"))
    return out


def icra(args) -> dict:
    out = {"paper": PAPER_ICRA}
    for n_images in (5, 16, 26):
        for refine in (True, False):
            res = run_trials(partial(protocols.run_trial, refine=refine, n_images=n_images),
                             params={"protocol": ["icra"], "n_features": [1]},
                             seeds=args.trials, workers=args.workers, progress=False)
            key = f"n_obs={n_images}, {'refined' if refine else 'plain_closed_form'}"
            entry = mc_results(res.table, [1], extra=("E_dist_pct", "E_speed_pct"))["results"]["1"]
            ok = res.table[(res.table["failed"] == 0) & res.table["error"].isna()]
            entry["median"] = {k: float(np.median(ok[k]))
                               for k in ("E_dist_pct", "E_speed_pct", "E_roll_deg", "E_pitch_deg")}
            out[key] = entry
    return out


def outliers(args) -> dict:
    out = {"paper": PAPER_TABLE41}
    for n_images in (8, 31):
        for fraction in (0.1, 0.4):
            res = run_trials(partial(protocols.outlier_trial, n_images=n_images),
                             params={"fraction": [fraction]}, seeds=args.trials,
                             workers=args.workers, progress=False)
            ok = res.table[res.table["error"].isna()]
            cols = [c for c in ok.columns if c.startswith(("MI_", "FI_"))]
            out[f"n_i={n_images}, P_o={fraction}"] = {c: float(np.nanmean(ok[c])) for c in cols} | {
                "trials": len(res.table), "failed": int(res.table["error"].notna().sum())}
    return out


def sweep(args) -> dict:
    out = {}
    for n_images in (11, 21, 31, 41, 51):
        res = run_trials(partial(protocols.run_trial, n_images=n_images),
                         params={"protocol": ["fnt"], "n_features": [1, 2, 5]}, seeds=args.trials,
                         workers=args.workers, progress=False)
        out[str(n_images)] = mc_results(res.table, [1, 2, 5])["results"]
    return out


def bound(args) -> dict:
    """Mean (and median) Cramer-Rao bounds over the same trials (exact IMU, exact extrinsics)."""
    from vinkit.studies.closed_form_bounds import protocol_bound

    keys = ("E_v", "E_scale_pct", "E_roll_deg", "E_pitch_deg")
    cases = [("fnt", n_f, n_i) for n_i in (6, 11, 21, 31, 51, 101) for n_f in (1, 2, 5)]
    cases += [("icra", 1, n_i) for n_i in (5, 16, 26)]
    out = {"paper_table32": PAPER_TABLE32, "paper_icra": PAPER_ICRA}
    for protocol, n_f, n_i in cases:
        res = run_trials(partial(protocol_bound, n_images=n_i),
                         params={"protocol": [protocol], "n_features": [n_f]},
                         seeds=args.trials, workers=args.workers, progress=False)
        ok = res.table[res.table["error"].isna()]
        finite = ok[np.isfinite(ok["E_scale_pct"])]
        out[f"{protocol} N_f={n_f} n_i={n_i}"] = {
            "mean": {k: float(finite[k].mean()) for k in keys},
            "median": {k: float(np.median(ok[k])) for k in keys},
            "trials": len(res.table), "unobservable": len(ok) - len(finite)}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", choices=("table32", "icra", "outliers", "sweep", "bound"))
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="folder for tables and figures")
    args = ap.parse_args()
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
    start = time.time()
    doc = {"study": args.study, "trials": args.trials, "seeds": f"0..{args.trials - 1}",
           "command": " ".join(sys.argv)}
    doc |= {"table32": table32, "icra": icra, "outliers": outliers, "sweep": sweep,
            "bound": bound}[args.study](args)
    doc["wall_s"] = round(time.time() - start, 1)
    text = json.dumps(doc, indent=1)
    print(text)
    if args.out:
        (args.out / f"{args.study}.json").write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
