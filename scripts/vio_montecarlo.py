"""CPI paper Table 1 Monte Carlo with the sliding-window VIO (Sec. 6; closed-form vs true init).

Setting of the paper: a MAV-like trajectory (here the real EuRoC V1_01 path, fitted by the
simulator's spline), VI-Sensor IMU noise (``euroc`` preset), 80 stereo features per frame at 10 Hz
with 1 px noise, IMU at 100/200/400/800 Hz, CPI Model 1 / Model 2 / discrete; the estimator starts
from the true state, so position/orientation RMSE are computed without alignment. Each run is
repeated with the closed-form (in-motion, no ground truth) initialization and the posyaw ATE of
both is reported (the issue's "within 20 %" check).

    .venv/bin/python scripts/vio_montecarlo.py --runs 50 --rates 100 200 400 800   # full study
    .venv/bin/python scripts/vio_montecarlo.py --runs 2 --rates 100 800 --duration 20  # quick

Paper (Table 1, 100 Hz): 0.096 / 0.093 / 0.107 m (Model 1 / Model 2 / discrete); 800 Hz: 0.030 m.
Output: one line per setting (mean over runs) and a CSV of every trial (``--csv``).
"""

from __future__ import annotations

import argparse

import numpy as np

#: Paper Table 1 position RMSE [m] (Model 1, Model 2, discrete) where quoted by the issue.
PAPER = {100: (0.096, 0.093, 0.107), 800: (0.030, None, None)}
MODELS = ("cpi1", "cpi2", "discrete")


def trial(seed: int, rate: int, model: str, duration: float, t_offset: float, closed_form: bool = True,
          trajectory: str = "euroc_V1_01_easy", imu_sampling: str = "linear") -> dict:
    """One simulated run; returns RMSEs for the true-state and the closed-form initialization."""
    from vinkit.datasets import groundtruth_to_tum, shared_dir
    from vinkit.estimation.vio.config import VioConfig
    from vinkit.estimation.vio.estimator import NavState
    from vinkit.estimation.vio.pipeline import VioInput, run_vio
    from vinkit.eval import associate, ate
    from vinkit.sensors import EUROC_IMU_NOISE
    from vinkit.sim import SimConfig, simulate_dataset

    traj = shared_dir() / "data" / "trajectories" / f"{trajectory}.txt"
    data = simulate_dataset(SimConfig(trajectory=str(traj), duration=duration, t_offset=t_offset,
                                      imu_rate=float(rate), cam_rate=10.0, n_features=80, stereo=True,
                                      pixel_noise=1.0, noise="euroc", seed=seed))
    inp = VioInput(data.imu, EUROC_IMU_NOISE, data.tracks, data.calibs, data.trajectory.t_origin_ns, "sim")
    gt = data.ground_truth
    ref = groundtruth_to_tum(gt)
    cfg = VioConfig(model=model, imu_sampling=imu_sampling)
    k = 0
    s0 = NavState(gt.R[k], gt.p[k], gt.v[k], gt.bg[k], gt.ba[k])
    res = run_vio(inp, cfg, init="given", initial_state=s0)
    est, r = associate(res.trajectory(), ref)
    a_none, a_py = ate(est, r, "none"), ate(est, r, "posyaw")
    out = {"pos_rmse_m": a_none.rmse_m, "ori_rmse_deg": a_none.rot_rmse_deg, "ate_posyaw_true_init": a_py.rmse_m,
           "rtf_cpu": res.summary()["real_time_factor_cpu"]}
    if not closed_form:
        return out
    try:
        dyn = run_vio(inp, cfg, init="dynamic")
        est, r = associate(dyn.trajectory(), ref)
        out["ate_posyaw_closed_form"] = ate(est, r, "posyaw").rmse_m
    except Exception as exc:  # reported as NaN + counted, never replaced by the true-init value
        out["ate_posyaw_closed_form"] = np.nan
        out["closed_form_error"] = str(exc)[:200]
    return out


def main() -> None:
    from vinkit.sim.montecarlo import run_trials

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs per setting (paper: 50)")
    ap.add_argument("--rates", type=int, nargs="+", default=[100, 200, 400, 800], help="IMU rates [Hz]")
    ap.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
    ap.add_argument("--duration", type=float, default=40.0, help="simulated seconds (default 40)")
    ap.add_argument("--t-offset", type=float, default=20.0, help="start into the trajectory [s]")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--csv", help="write every trial here")
    ap.add_argument("--trajectory", default="euroc_V1_01_easy",
                    help="name of a path in ../shared/data/trajectories (default the MAV's euroc_V1_01_easy)")
    ap.add_argument("--imu-sampling", default="linear", choices=["linear", "hold"],
                    help="VioConfig.imu_sampling (the issue-8 tables were measured with hold)")
    ap.add_argument("--no-closed-form", action="store_true",
                    help="only the true-state runs (the model-ordering study; half the time)")
    args = ap.parse_args()
    res = run_trials(trial, {"rate": args.rates, "model": args.models, "duration": args.duration,
                             "t_offset": args.t_offset, "closed_form": not args.no_closed_form,
                             "trajectory": args.trajectory, "imu_sampling": args.imu_sampling},
                     seeds=args.runs, workers=args.workers)
    t = res.table
    if args.csv:
        t.to_csv(args.csv, index=False)
    print(f"{'rate':>5} {'model':>9} {'pos RMSE [m]':>13} {'ori RMSE [deg]':>15} {'paper [m]':>10} "
          f"{'ATE true init':>14} {'ATE closed form':>16} {'ratio':>6} {'fails':>6}")
    for (rate, model), g in t.groupby(["rate", "model"], sort=False):
        ok = g[g["error"].isna()]
        paper = PAPER.get(int(rate), (None, None, None))[MODELS.index(model)]
        cf = (ok["ate_posyaw_closed_form"].to_numpy(float) if "ate_posyaw_closed_form" in ok
              else np.full(max(len(ok), 1), np.nan))
        tr = ok["ate_posyaw_true_init"].to_numpy(float)
        ratio = np.nanmean(cf) / np.mean(tr) if len(tr) and not args.no_closed_form else np.nan
        print(f"{rate:>5} {model:>9} {ok['pos_rmse_m'].mean():>13.4f} {ok['ori_rmse_deg'].mean():>15.3f} "
              f"{paper if paper is not None else '-':>10} {np.mean(tr):>14.4f} {np.nanmean(cf):>16.4f} "
              f"{ratio:>6.2f} {len(g) - len(ok) + (0 if args.no_closed_form else int(np.isnan(cf).sum())):>6}")
    paired_differences(t)


def paired_differences(t) -> None:
    """Model 2 and discrete minus Model 1 on the same seeds (same simulated data): the ordering
    of the paper's Table 1 is a statement about these differences, far smaller than the spread
    of the RMSE over seeds."""
    ok = t[t["error"].isna()]
    for rate, g in ok.groupby("rate", sort=False):
        wide = g.pivot(index="seed", columns="model", values="pos_rmse_m").dropna()
        if "cpi1" not in wide:
            continue
        for other in ("cpi2", "discrete"):
            if other in wide:
                d = (wide[other] - wide["cpi1"]).to_numpy()
                se = d.std(ddof=1) / np.sqrt(len(d)) if len(d) > 1 else np.nan
                print(f"{rate:>5} {other} - cpi1: {d.mean() * 1000:+.2f} mm +- {se * 1000:.2f} (1 s.e., "
                      f"{len(d)} paired runs, {other} lower in {int(np.sum(d < 0))})")


if __name__ == "__main__":
    main()
