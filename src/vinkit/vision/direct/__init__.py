"""Direct stereo front end of the loosely-coupled VINS (CPI Sec. 5.2): rectified stereo keyframes with
SGBM depth (:mod:`.stereo`, eq. 114-117) and photometric alignment of a frame against a keyframe
(:mod:`.alignment`, eq. 112-124)."""

from vinkit.vision.direct.alignment import (
    AlignConfig,
    Alignment,
    QueryFrame,
    align,
    camera_to_imu,
    predicted_overlap,
)
from vinkit.vision.direct.stereo import DepthConfig, Keyframe, Pinhole, StereoRig, make_keyframe

__all__ = ["AlignConfig", "Alignment", "DepthConfig", "Keyframe", "Pinhole", "QueryFrame", "StereoRig", "align",
           "camera_to_imu", "make_keyframe", "predicted_overlap"]
