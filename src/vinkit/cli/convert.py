"""``vinkit convert``: EuRoC ground truth to a TUM trajectory file (evo-compatible)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("convert", help="convert EuRoC ground truth (folder or data.csv) to TUM",
                       description="Write the EuRoC ground truth (state_groundtruth_estimate0) of a "
                       "dataset folder, or a ground-truth data.csv, as a TUM trajectory with "
                       "absolute-second timestamps (IMU/body frame), readable by evo.")
    p.add_argument("source", help="EuRoC folder or state_groundtruth_estimate0/data.csv")
    p.add_argument("--out", required=True, help="TUM file to write")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from vinkit.cli._common import emit_json
    from vinkit.cli.eval import load_reference
    from vinkit.datasets import write_tum
    from vinkit.errors import VinkitError

    src = Path(args.source)
    if src.is_dir():
        candidates = [src / "mav0/state_groundtruth_estimate0/data.csv",
                      src / "state_groundtruth_estimate0/data.csv"]
        src = next((c for c in candidates if c.is_file()), None)
        if src is None:
            raise VinkitError("no state_groundtruth_estimate0/data.csv in this folder", args.source)
    traj = load_reference(src)
    write_tum(args.out, traj)
    summary = {"source": str(src), "out": args.out, "poses": len(traj),
               "t_first_s": float(traj.t[0]), "t_last_s": float(traj.t[-1])}
    if args.json:
        emit_json(summary)
    else:
        print(f"wrote {summary['poses']} poses to {args.out}")
    return 0
