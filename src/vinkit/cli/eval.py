"""``vinkit eval EST GT``: ATE after alignment and segment RPE of a trajectory against ground truth."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("eval", help="ATE / relative error of a TUM trajectory against ground truth",
                       description="Evaluate an estimated TUM trajectory (absolute seconds, body "
                       "frame) against ground truth: a TUM file (.txt) or EuRoC "
                       "state_groundtruth_estimate0/data.csv (.csv).")
    p.add_argument("estimate", help="estimated trajectory, TUM format")
    p.add_argument("groundtruth", help="reference: TUM .txt or EuRoC ground-truth .csv")
    p.add_argument("--align", default="posyaw", choices=["se3", "sim3", "posyaw", "none"],
                   help="alignment before the ATE (default posyaw: yaw + translation, the VIO gauge)")
    p.add_argument("--max-diff", type=float, default=0.01,
                   help="max timestamp difference for association [s] (default 0.01)")
    p.add_argument("--plot", help="write a PNG figure here")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def load_reference(path: str | Path):
    """A ground-truth file as a :class:`PoseTrajectory` with absolute-second timestamps."""
    from vinkit.datasets import groundtruth_to_tum, read_groundtruth_csv, read_tum
    from vinkit.datasets.table import read_numeric_table

    path = Path(path)
    if path.suffix.lower() == ".csv":
        first = read_numeric_table(path, (8, 17), "timestamp [ns], p, q_wxyz, ...", int_first_column=True)
        return groundtruth_to_tum(read_groundtruth_csv(path, int(first.first[0])))
    return read_tum(path)


def run(args: argparse.Namespace) -> int:
    from vinkit.cli._common import emit_json
    from vinkit.datasets import read_tum
    from vinkit.eval import associate, ate, path_length, rpe_segments

    est, gt = associate(read_tum(args.estimate), load_reference(args.groundtruth), args.max_diff)
    result = ate(est, gt, args.align)
    out = {"ate": result.to_dict(), "rpe": rpe_segments(est, gt), "path_length_m": path_length(gt)}
    if args.plot:
        from vinkit.eval.plot import plot_ate

        plot_ate(est, gt, result, args.plot, title=Path(args.estimate).name)
        out["plot"] = args.plot
    if args.json:
        emit_json(out)
        return 0
    a = out["ate"]
    print(f"matched poses  {a['n']}  (path {out['path_length_m']:.2f} m)")
    print(f"ATE ({a['alignment']})  rmse {a['rmse_m']:.4f} m  mean {a['mean_m']:.4f} m  "
          f"max {a['max_m']:.4f} m  rot {a['rot_rmse_deg']:.3f} deg  scale {a['scale']:.4f}")
    for length, e in out["rpe"].items():
        if e["n"]:
            print(f"RPE {length:>3} m    {e['trans_mean_m']:.4f} m  {e['rot_mean_deg']:.3f} deg  (n={e['n']})")
    return 0
