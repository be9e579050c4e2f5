"""Trajectory evaluation: alignment (SE3, Sim3, position+yaw), ATE and segment RPE (evo), pose NEES."""

from vinkit.eval.align import ALIGNMENTS, align, align_posyaw, align_umeyama
from vinkit.eval.metrics import (
    SEGMENTS_M,
    AteResult,
    NeesResult,
    associate,
    ate,
    nearest_index,
    path_length,
    pose_nees,
    rpe_segments,
)

__all__ = ["ALIGNMENTS", "SEGMENTS_M", "AteResult", "NeesResult", "align", "align_posyaw", "align_umeyama",
           "associate", "ate", "nearest_index", "path_length", "pose_nees", "rpe_segments"]
