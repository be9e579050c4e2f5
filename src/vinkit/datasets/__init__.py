"""Readers and writers of recordings: EuRoC ASL folders, TUM trajectories, feature tracks.

Every reader validates its input and raises :class:`vinkit.errors.VinkitError` naming the file,
the line and what was expected. Times inside are float seconds relative to ``t_origin_ns``.
"""

from vinkit.datasets.euroc import (
    CameraStream,
    EurocDataset,
    load_euroc,
    read_camera_yaml,
    read_groundtruth_csv,
    read_imu_csv,
    read_imu_yaml,
    read_sensor_yaml,
    write_camera_yaml,
    write_groundtruth_csv,
    write_imu_csv,
    write_imu_yaml,
)
from vinkit.datasets.features import (
    read_features_csv,
    read_landmarks_csv,
    write_features_csv,
    write_landmarks_csv,
)
from vinkit.datasets.shared import shared_dir
from vinkit.datasets.tracks_csv import TracksRecording, load_tracks_csv
from vinkit.datasets.tum import (
    groundtruth_to_tum,
    read_pose_covariance,
    read_tum,
    write_pose_covariance,
    write_tum,
)
from vinkit.datasets.types import (
    FeatureTracks,
    GroundTruth,
    ImuData,
    PoseTrajectory,
    ns_to_s,
    s_to_ns,
)

__all__ = [
    "CameraStream",
    "EurocDataset",
    "FeatureTracks",
    "GroundTruth",
    "ImuData",
    "PoseTrajectory",
    "TracksRecording",
    "groundtruth_to_tum",
    "load_euroc",
    "load_tracks_csv",
    "ns_to_s",
    "read_camera_yaml",
    "read_features_csv",
    "read_groundtruth_csv",
    "read_imu_csv",
    "read_imu_yaml",
    "read_landmarks_csv",
    "read_sensor_yaml",
    "read_pose_covariance",
    "read_tum",
    "s_to_ns",
    "shared_dir",
    "write_camera_yaml",
    "write_features_csv",
    "write_groundtruth_csv",
    "write_imu_csv",
    "write_imu_yaml",
    "write_landmarks_csv",
    "write_pose_covariance",
    "write_tum",
]
