"""TUM trajectory files (``timestamp tx ty tz qx qy qz qw``), as evo reads and writes them.

Timestamps are absolute seconds; the quaternion is Hamilton, stored x y z w, giving ``R_WB``.
Extra columns after the eighth (e.g. covariances in some published files) are ignored.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vinkit.datasets.table import read_numeric_table
from vinkit.datasets.types import GroundTruth, PoseTrajectory
from vinkit.errors import VinkitError
from vinkit.geometry.quaternion import quat_to_rot, rot_to_quat

_WHAT = "timestamp [s], tx ty tz [m], qx qy qz qw"


def read_tum(path: str | Path, min_poses: int = 1) -> PoseTrajectory:
    """Read a TUM trajectory; errors name the file and line (see :func:`read_numeric_table`)."""
    table = read_numeric_table(path, (8, 64), _WHAT, delimiter=None)
    table.check_increasing("timestamp")
    if len(table.first) < min_poses:
        raise VinkitError(f"{len(table.first)} poses, expected at least {min_poses}", source=path)
    q_xyzw = table.values[:, 3:7]
    norms = np.linalg.norm(q_xyzw, axis=1)
    bad = np.flatnonzero(~(norms > 1e-9) | ~np.isfinite(norms))
    if bad.size:
        raise VinkitError(f"quaternion {q_xyzw[bad[0]].tolist()} (qx qy qz qw) has zero or non-finite norm; "
                          "expected a rotation", path, int(table.lines[bad[0]]))
    R = np.stack([quat_to_rot(q[[3, 0, 1, 2]]) for q in q_xyzw])
    return PoseTrajectory(table.first.astype(float), table.values[:, 0:3].copy(), R)


def write_tum(path: str | Path, traj: PoseTrajectory) -> None:
    """Write ``traj`` in TUM format (absolute seconds, 9 decimals; quaternion x y z w)."""
    with Path(path).open("w") as fh:
        fh.write("# timestamp tx ty tz qx qy qz qw\n")
        for t, p, R in zip(traj.t, traj.p, traj.R, strict=True):
            w, x, y, z = rot_to_quat(R)
            fh.write(f"{t:.9f} {p[0]:.9f} {p[1]:.9f} {p[2]:.9f} {x:.9f} {y:.9f} {z:.9f} {w:.9f}\n")


def groundtruth_to_tum(gt: GroundTruth) -> PoseTrajectory:
    """EuRoC ground truth as a TUM trajectory with absolute-second timestamps."""
    t_abs = gt.t_origin_ns * 1e-9 + gt.t
    return PoseTrajectory(t_abs, gt.p.copy(), gt.R.copy())


_COV_WHAT = "timestamp [s], the 36 entries of the 6x6 pose covariance (row-major; [dtheta, dp], rad and m)"


def write_pose_covariance(path: str | Path, t: np.ndarray, cov: np.ndarray) -> None:
    """Write per-pose 6x6 covariances next to a TUM trajectory: one line per pose, its absolute
    time [s] then the 36 entries row-major, error state ``[dtheta, dp]`` (right perturbation
    ``R_true = R Exp(dtheta)``, ``p_true = p + dp``; rad, m; ``CONVENTIONS.md``)."""
    cov = np.asarray(cov, float)
    if cov.shape != (len(t), 6, 6):
        raise VinkitError(f"expected ({len(t)}, 6, 6) covariances, got {cov.shape}", source=path)
    with Path(path).open("w") as fh:
        fh.write("# timestamp c00 c01 ... c55 (6x6 covariance of [dtheta, dp], row-major)\n")
        for ti, C in zip(t, cov, strict=True):
            fh.write(f"{ti:.9f} " + " ".join(f"{c:.9e}" for c in C.ravel()) + "\n")


def read_pose_covariance(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read :func:`write_pose_covariance`'s file: times (N,) [s] and covariances (N, 6, 6); errors
    name the file and line (wrong column count, a matrix that is not symmetric positive definite)."""
    table = read_numeric_table(path, 37, _COV_WHAT, delimiter=None)
    table.check_increasing("timestamp")
    cov = table.values.reshape(-1, 6, 6)
    for i, C in enumerate(cov):
        if not np.allclose(C, C.T, rtol=1e-6, atol=1e-15) or np.linalg.eigvalsh(0.5 * (C + C.T))[0] <= 0:
            raise VinkitError("covariance is not symmetric positive definite", path, int(table.lines[i]))
    return table.first.astype(float), cov
