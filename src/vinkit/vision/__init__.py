"""Visual front end: camera models, KLT stereo tracker, IMU-aided 1-/2-point RANSAC.

* :mod:`vinkit.vision.camera`: pinhole + radial-tangential / equidistant models (Kalibr).
* :mod:`vinkit.vision.ransac`: FnT Sec. 4.3 (eq. 4.2-4.6) with a known rotation; OpenCV baselines.
* :mod:`vinkit.vision.tracker`: CPI Sec. 7.1 front end (grid FAST, KLT temporal and stereo).
"""

from vinkit.vision.camera import CameraModel, epipolar_distance, essential_matrix, relative_pose

__all__ = ["CameraModel", "epipolar_distance", "essential_matrix", "relative_pose"]
