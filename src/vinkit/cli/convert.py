"""``vinkit convert``: EuRoC ground truth to a TUM trajectory (evo), or a ROS bag to an EuRoC folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from vinkit.cli._inputs import add_recording_arguments


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("convert", help="EuRoC ground truth to TUM, or a ROS bag to an EuRoC folder",
                       description="Write the EuRoC ground truth (state_groundtruth_estimate0) of a "
                       "dataset folder, or a ground-truth data.csv, as a TUM trajectory with "
                       "absolute-second timestamps (IMU/body frame), readable by evo. Given a ROS1 "
                       ".bag or a ROS2 bag, write its IMU and image topics as the EuRoC folder --out "
                       "(mav0/imu0, mav0/camN with PNGs; sensor.yaml from --calib / --imu-calib).")
    p.add_argument("source", help="EuRoC folder, state_groundtruth_estimate0/data.csv, or ROS bag")
    p.add_argument("--out", required=True, help="TUM file to write (EuRoC folder for a bag)")
    add_recording_arguments(p)
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from vinkit.cli._common import emit_json
    from vinkit.datasets.rosbag import is_bag

    summary = _bag(args) if is_bag(args.source) else _groundtruth(args)
    message = summary.pop("message")
    if args.json:
        emit_json(summary)
        return 0
    print(message)
    for w in summary.get("warnings", []):
        print(f"warning: {w}")
    return 0


def _bag(args: argparse.Namespace) -> dict:
    from vinkit.cli._inputs import recording_options
    from vinkit.datasets.rosbag import bag_to_euroc
    from vinkit.errors import VinkitError

    out = Path(args.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise VinkitError("--out must be a new or empty folder for a bag's EuRoC copy", source=out)
    opts = recording_options(args)
    if opts.time_shift_s:
        raise VinkitError("the camchain's timeshift_cam_imu is applied when the folder is read (vinkit run "
                          "--calib), not written into it; convert without it", source=args.calib)
    conv = bag_to_euroc(args.source, out, opts.imu_topic, opts.cam_topics, opts.calibs, opts.imu_noise)
    summary = {"source": str(args.source), **conv.to_dict()}
    summary["message"] = (f"wrote {conv.imu_samples} IMU samples ({conv.imu_topic}) and "
                          f"{'/'.join(map(str, conv.frames))} frames ({', '.join(conv.cam_topics)}) to {out}/mav0")
    return summary


def _groundtruth(args: argparse.Namespace) -> dict:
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
    return {"source": str(src), "out": args.out, "poses": len(traj), "t_first_s": float(traj.t[0]),
            "t_last_s": float(traj.t[-1]), "message": f"wrote {len(traj)} poses to {args.out}"}
