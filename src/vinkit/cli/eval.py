"""``vinkit eval EST GT``: ATE after alignment and segment RPE of a trajectory against ground truth."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("eval", help="ATE / relative error of TUM trajectories against ground truth",
                       description="Evaluate estimated TUM trajectories (absolute seconds, body "
                       "frame) against one ground truth: a TUM file (.txt) or EuRoC "
                       "state_groundtruth_estimate0/data.csv (.csv). Several estimates give one "
                       "table and one figure (as evo_res).")
    p.add_argument("estimate", nargs="+", help="estimated trajectories, TUM format")
    p.add_argument("groundtruth", help="reference: TUM .txt or EuRoC ground-truth .csv")
    p.add_argument("--align", default="posyaw", choices=["se3", "sim3", "posyaw", "none"],
                   help="alignment before the ATE (default posyaw: yaw + translation, the VIO gauge)")
    p.add_argument("--max-diff", type=float, default=0.01,
                   help="max timestamp difference for association [s] (default 0.01)")
    p.add_argument("--align-first", type=int, default=None, metavar="N",
                   help="fit the alignment on the first N matched poses only (the drift at the end shows)")
    p.add_argument("--t-offset", type=float, default=0.0, metavar="S",
                   help="add S seconds to the estimates' timestamps before matching (a clock offset)")
    p.add_argument("--rpe-deltas", default=None, metavar="D1,D2,...",
                   help="RPE segment lengths [m] (default 7,14,21,28,35, the CPI paper's)")
    p.add_argument("--plot", help="write a PNG figure here")
    p.add_argument("--plot-view", choices=["xy", "xz", "yz", "3d"], default="xy",
                   help="projection of the trajectory plot (default xy)")
    p.add_argument("--covariance", metavar="FILE",
                   help="the estimate's pose covariances (`vinkit run --covariance`): also print the NEES of "
                        "the poses (6 DoF, and split into world tilt / yaw / position) after the alignment; one "
                        "estimate only. A run's covariance is relative to its own start, a fitted alignment is "
                        "not: after one, the yaw and position NEES do not measure consistency (a run with its own "
                        "start can show hundreds). Use --align none on a run started at the ground truth")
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


def _deltas(text: str | None) -> tuple[float, ...]:
    from vinkit.errors import VinkitError
    from vinkit.eval.metrics import SEGMENTS_M

    if text is None:
        return SEGMENTS_M
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if not values or not all(v > 0 and v < float("inf") for v in values):
        raise VinkitError(f"--rpe-deltas expects comma-separated lengths > 0 [m], got {text!r}")
    return values


def run(args: argparse.Namespace) -> int:
    import dataclasses

    from vinkit.cli._common import emit_json
    from vinkit.datasets import read_tum
    from vinkit.errors import VinkitError
    from vinkit.eval import associate, ate, path_length, rpe_segments

    deltas = _deltas(args.rpe_deltas)
    reference = load_reference(args.groundtruth)
    runs, pairs, results = [], [], []
    for name in args.estimate:
        traj = read_tum(name)
        if args.t_offset:
            traj = dataclasses.replace(traj, t=traj.t + args.t_offset)
        est, gt = associate(traj, reference, args.max_diff)
        result = ate(est, gt, args.align, align_first=args.align_first)
        runs.append({"estimate": name, "ate": result.to_dict(),
                     "rpe": rpe_segments(est, gt, deltas, progress=not args.json),
                     "path_length_m": path_length(gt)})
        pairs.append((est, gt))
        results.append(result)
    out = runs[0] if len(runs) == 1 else {"runs": runs}
    if args.covariance:
        if len(runs) > 1:
            raise VinkitError("--covariance goes with one estimate, got several")
        out["nees"] = _nees(args.covariance, *pairs[0], results[0], args.max_diff)
    if args.plot:
        from vinkit.eval.plot import plot_ate

        plot_ate([e for e, _ in pairs], pairs[0][1], results, args.plot,
                 labels=[Path(n).name for n in args.estimate], view=args.plot_view)
        out["plot"] = args.plot
    if args.json:
        emit_json(out)
        return 0
    for r in runs:
        a = r["ate"]
        if len(runs) > 1:
            print(f"== {r['estimate']}")
        print(f"matched poses  {a['n']}  (path {r['path_length_m']:.2f} m)")
        print(f"ATE ({a['alignment']})  rmse {a['rmse_m']:.4f} m  mean {a['mean_m']:.4f} m  "
              f"max {a['max_m']:.4f} m  rot {a['rot_rmse_deg']:.3f} deg  scale {a['scale']:.4f}")
        for length, e in r["rpe"].items():
            if e["n"]:
                print(f"RPE {length:>3} m    {e['trans_mean_m']:.4f} m  {e['rot_mean_deg']:.3f} deg  (n={e['n']})")
            else:
                print(f"RPE {length:>3} m    none: {e['note']}")
    if "nees" in out:
        n = out["nees"]
        print(f"NEES ({n['alignment']})  mean {n['mean']:.2f} (6 DoF; median {n['median']:.2f}), tilt {n['tilt']:.2f} "
              f"(2), yaw {n['yaw']:.2f} (1), position {n['pos']:.2f} (3); {100 * n['in_band_95']:.1f} % of "
              f"{n['n']} poses in the 95 % band" + (f" ({n['note']})" if "note" in n else ""))
    return 0


def _nees(path: str, est, gt, result, max_diff: float) -> dict:
    """NEES of the associated poses ``est`` against ``gt`` after ``result``'s alignment
    (:func:`vinkit.eval.pose_nees`): the aligned position is ``s R p + t``, so its covariance is
    ``s^2 R S_pp R^T`` (the right-perturbation rotation error is unchanged by a world rotation)."""
    import numpy as np

    from vinkit.datasets import read_pose_covariance
    from vinkit.errors import VinkitError
    from vinkit.eval import nearest_index, pose_nees

    t_cov, cov = read_pose_covariance(path)
    try:
        cov = cov[nearest_index(t_cov, est.t, min(max_diff, 1e-6))]
    except VinkitError as exc:
        raise VinkitError(f"no covariance for every matched pose of the estimate: {exc}", source=path) from None
    T = np.zeros((6, 6))
    T[:3, :3], T[3:, 3:] = np.eye(3), result.scale * result.R if result.alignment == "sim3" else result.R
    cov = T @ cov @ T.T
    R_al = np.einsum("ij,njk->nik", result.R, est.R)
    n = pose_nees(est.t, R_al, result.p_aligned, cov, gt.t, gt.R, gt.p, max_diff)
    note = ({} if result.alignment == "none" else
            {"note": "after a fitted alignment the yaw and position NEES are not a consistency measure"})
    return {"alignment": result.alignment, **note, "n": len(n.nees), "mean": float(n.nees.mean()),
            "median": float(np.median(n.nees)), "tilt": float(n.tilt.mean()), "yaw": float(n.yaw.mean()),
            "pos": float(n.pos.mean()), "in_band_95": n.in_band()}
