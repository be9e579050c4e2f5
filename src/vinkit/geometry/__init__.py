"""Geometry: the one place where vinkit's frame, rotation and quaternion conventions live.

* ``R_AB`` (3x3) maps coordinates in frame B to frame A: ``p_A = R_AB @ p_B``; ``T_AB`` (4x4) the
  same for poses; ``p_AB`` is the origin of B expressed in A.
* World frame ``W`` (the papers' ``G``) has z up; gravity ``g_W = [0, 0, -g]``, ``g = 9.81`` m/s^2
  unless a dataset or user says otherwise.
* Internally orientations are rotation matrices. Quaternions only at the edges: Hamilton
  ``[w, x, y, z]`` (EuRoC ``q_RS`` gives ``R_WB``; TUM files store ``qx qy qz qw``).
* The CPI/ICRA papers' JPL ``q_GtoI`` is ``R_IG = R_GI^T``. A JPL left error
  ``q = dq (x) q_hat`` equals the right perturbation ``R_GI = R_GI_hat @ Exp(dtheta)``; vinkit uses
  right perturbations of body-to-reference rotations for every orientation error, covariance and
  Jacobian.
* Error-state order of the 15x15 preintegration covariance (CPI eq. 64):
  ``[dtheta, db_g, dbeta, db_a, dalpha]``.
"""

from vinkit.geometry.quaternion import (
    jpl_multiply,
    jpl_to_rot,
    quat_multiply,
    quat_to_rot,
    rot_to_jpl,
    rot_to_quat,
)
from vinkit.geometry.se3 import T_inv, compose, interpolate_poses, make_T, slerp, transform_points
from vinkit.geometry.so3 import (
    Exp,
    Jl,
    Jl_inv,
    Jr,
    Jr_inv,
    Log,
    is_rotation,
    orthonormalize,
    skew,
    unskew,
)

GRAVITY = 9.81
"""Default gravity magnitude [m/s^2]; ``g_W = [0, 0, -GRAVITY]``."""


def gravity_vector(g: float = GRAVITY):
    """Gravity in the world frame, ``[0, 0, -g]`` [m/s^2] (z up)."""
    import numpy as np

    return np.array([0.0, 0.0, -float(g)])


__all__ = [
    "GRAVITY",
    "Exp",
    "Jl",
    "Jl_inv",
    "Jr",
    "Jr_inv",
    "Log",
    "T_inv",
    "compose",
    "gravity_vector",
    "interpolate_poses",
    "is_rotation",
    "jpl_multiply",
    "jpl_to_rot",
    "make_T",
    "orthonormalize",
    "quat_multiply",
    "quat_to_rot",
    "rot_to_jpl",
    "rot_to_quat",
    "skew",
    "slerp",
    "transform_points",
    "unskew",
]
