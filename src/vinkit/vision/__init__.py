"""Visual front end: camera models, KLT stereo tracker, IMU-aided 1-/2-point RANSAC.

* :mod:`vinkit.vision.camera`: pinhole + radial-tangential / equidistant models (Kalibr).
* :mod:`vinkit.vision.ransac`: FnT Sec. 4.3 (eq. 4.2-4.6) with a known rotation; OpenCV baselines.
* :mod:`vinkit.vision.tracker`: CPI Sec. 7.1 front end (grid FAST, KLT temporal and stereo).
* :mod:`vinkit.vision.frontend`: the tracker over an EuRoC recording with gyro rotations.
"""

from vinkit.vision.camera import (
    CameraModel,
    epipolar_distance,
    essential_matrix,
    inverse_depth,
    relative_pose,
)
from vinkit.vision.frontend import TrackingRun, stereo_epipolar_errors, track_euroc, track_lengths
from vinkit.vision.ransac import (
    RansacResult,
    camera_rotation,
    ransac_1pt,
    ransac_2pt,
    ransac_5pt,
    ransac_8pt,
    required_iterations,
)
from vinkit.vision.tracker import FrameStats, StereoTracker, TrackerConfig

__all__ = [
    "CameraModel",
    "FrameStats",
    "RansacResult",
    "StereoTracker",
    "TrackerConfig",
    "TrackingRun",
    "camera_rotation",
    "epipolar_distance",
    "essential_matrix",
    "inverse_depth",
    "ransac_1pt",
    "ransac_2pt",
    "ransac_5pt",
    "ransac_8pt",
    "relative_pose",
    "required_iterations",
    "stereo_epipolar_errors",
    "track_euroc",
    "track_lengths",
]
