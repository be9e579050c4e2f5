"""The input options shared by every command that reads a recording (kept free of heavy imports,
since the parsers are built at start-up)."""

from __future__ import annotations

import argparse


def add_recording_arguments(p: argparse.ArgumentParser, topics: bool = True) -> None:
    """The input options every command that reads a recording shares: Kalibr files and (unless
    ``topics`` is False, for a command that needs ``features.csv``) a ROS bag's topics."""
    p.add_argument("--calib", metavar="CAMCHAIN.yaml",
                   help="Kalibr camchain.yaml: replaces the cameras' sensor.yaml (needed for a ROS bag); "
                   "its timeshift_cam_imu moves the camera times onto the IMU clock")
    p.add_argument("--imu-calib", metavar="IMU.yaml", help="Kalibr imu.yaml: its noise densities replace "
                   "the recording's")
    if topics:
        p.add_argument("--imu-topic", help="a ROS bag's sensor_msgs/Imu topic (default: the only one)")
        p.add_argument("--cam-topic", action="append", metavar="TOPIC",
                       help="a ROS bag's image topic, once per camera, cam0 first (default: all image "
                       "topics in name order)")


def recording_options(args: argparse.Namespace):
    """:class:`vinkit.datasets.recording.RecordingOptions` from :func:`add_recording_arguments`."""
    from vinkit.datasets.kalibr import read_camchain, read_kalibr_imu
    from vinkit.datasets.recording import RecordingOptions

    calibs, shifts = (read_camchain(args.calib) if args.calib else (None, [0.0]))
    noise = read_kalibr_imu(args.imu_calib)[0] if args.imu_calib else None
    return RecordingOptions(calibs, shifts[0], noise, getattr(args, "imu_topic", None),
                            getattr(args, "cam_topic", None))
