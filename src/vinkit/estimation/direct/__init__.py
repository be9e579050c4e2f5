"""Loosely-coupled direct VINS (CPI Sec. 5.2, 7.2): relative-pose factors from direct alignment
(:mod:`.factor`, eq. 125 / App. D) with CPI factors in an iSAM2 graph."""

from vinkit.estimation.direct.factor import relative_pose_factor, relative_pose_residual

__all__ = ["relative_pose_factor", "relative_pose_residual"]
