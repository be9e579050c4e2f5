"""Trajectory evaluation: alignment (SE3, Sim3, position+yaw), ATE and segment RPE (evo)."""

from vinkit.eval.align import ALIGNMENTS, align, align_posyaw, align_umeyama
from vinkit.eval.metrics import SEGMENTS_M, AteResult, associate, ate, path_length, rpe_segments

__all__ = ["ALIGNMENTS", "SEGMENTS_M", "AteResult", "align", "align_posyaw", "align_umeyama",
           "associate", "ate", "path_length", "rpe_segments"]
