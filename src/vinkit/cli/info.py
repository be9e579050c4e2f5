"""``vinkit info DATASET``: sensors, rates, gaps, overlap, rest intervals and warnings."""

from __future__ import annotations

import argparse

from vinkit.cli._inputs import add_recording_arguments


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="summarize an EuRoC-layout dataset or ROS bag (rates, gaps, rest, warnings)",
                       description="Summarize an EuRoC-layout dataset or a ROS1/ROS2 bag: sensors found, rates "
                       "(median and worst gaps), duration, frames, IMU/camera overlap, ground truth, "
                       "static and moving intervals, and warnings.")
    p.add_argument("dataset", help="EuRoC folder (containing mav0/ or imu0/) or ROS bag (.bag, ROS2 folder)")
    add_recording_arguments(p)
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from vinkit.cli._common import emit_json
    from vinkit.cli._inputs import recording_options
    from vinkit.datasets.inspect import inspect_dataset
    from vinkit.datasets.recording import open_recording

    ds = open_recording(args.dataset, recording_options(args), require_calibration=False)
    report = inspect_dataset(ds).to_dict()
    if args.json:
        emit_json(report)
        return 0
    imu = report["imu"]
    print(f"dataset      {report['dataset']}")
    print(f"duration     {report['duration_s']:.2f} s")
    print(f"imu0         {imu['count']} samples, {imu['rate_hz']:.1f} Hz, "
          f"{imu['duration_s']:.2f} s, worst gap {imu['max_gap_s'] * 1e3:.1f} ms")
    for cam in report["cameras"]:
        print(f"{cam['name']:<12} {cam['count']} frames, {cam['rate_hz']:.2f} Hz, "
              f"{cam['duration_s']:.2f} s, worst gap {cam['max_gap_s'] * 1e3:.1f} ms")
    gt = report["ground_truth"]
    print("ground truth " + (f"{gt['count']} poses, {gt['rate_hz']:.1f} Hz" if gt["present"] else "absent"))
    print(f"overlap      {report['imu_camera_overlap_s']:.2f} s of IMU and all cameras")
    for iv in report["static_intervals"]:
        print(f"static       {iv['t0_s']:.2f} - {iv['t1_s']:.2f} s")
    for iv in report["moving"]:
        print(f"moving       {iv['t0_s']:.2f} - {iv['t1_s']:.2f} s")
    for w in report["warnings"]:
        print(f"warning      {w}")
    return 0
