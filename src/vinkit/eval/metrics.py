"""Trajectory error metrics: absolute trajectory error after alignment, relative error on segments.

Estimated and reference trajectories are associated by timestamp with evo's nearest-time
association; the relative (odometric) error uses evo's RPE over travelled-distance segments, as in
the CPI paper's Table 3 (7, 14, 21, 28, 35 m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vinkit.datasets.types import PoseTrajectory
from vinkit.errors import VinkitError
from vinkit.eval.align import align
from vinkit.geometry.quaternion import rot_to_quat
from vinkit.geometry.so3 import Log

SEGMENTS_M = (7.0, 14.0, 21.0, 28.0, 35.0)


def _to_evo(traj: PoseTrajectory):
    from evo.core.trajectory import PoseTrajectory3D

    q = np.stack([rot_to_quat(R) for R in traj.R])
    return PoseTrajectory3D(positions_xyz=traj.p, orientations_quat_wxyz=q, timestamps=traj.t)


def _from_evo(traj) -> PoseTrajectory:
    se3 = np.stack(traj.poses_se3)
    return PoseTrajectory(np.asarray(traj.timestamps, dtype=float), se3[:, :3, 3], se3[:, :3, :3])


def associate(est: PoseTrajectory, gt: PoseTrajectory, max_diff: float = 0.01
              ) -> tuple[PoseTrajectory, PoseTrajectory]:
    """Pairs of poses with timestamps closer than ``max_diff`` [s] (evo nearest-time association)."""
    from evo.core.sync import SyncException, associate_trajectories

    if len(est) == 0 or len(gt) == 0:
        raise VinkitError("cannot associate an empty trajectory")
    try:
        ref, es = associate_trajectories(_to_evo(gt), _to_evo(est), max_diff=max_diff)
        n_matched = ref.num_poses
    except SyncException:
        n_matched = 0
    if n_matched < 2:
        raise VinkitError(
            f"fewer than 2 poses matched within {max_diff} s: estimate covers "
            f"[{est.t[0]:.3f}, {est.t[-1]:.3f}] s, reference [{gt.t[0]:.3f}, {gt.t[-1]:.3f}] s "
            "(timestamps must be absolute seconds in both)"
        )
    return _from_evo(es), _from_evo(ref)


def path_length(traj: PoseTrajectory) -> float:
    """Travelled distance [m]: sum of the distances between consecutive positions."""
    return float(np.linalg.norm(np.diff(traj.p, axis=0), axis=1).sum())


@dataclass
class AteResult:
    """Absolute trajectory error after alignment (positions [m], orientations [deg])."""

    alignment: str
    n: int
    rmse_m: float
    mean_m: float
    median_m: float
    max_m: float
    rot_rmse_deg: float
    scale: float
    R: np.ndarray
    t: np.ndarray
    errors_m: np.ndarray
    p_aligned: np.ndarray  # (N, 3) the estimate after the alignment: what the errors are of

    def to_dict(self) -> dict:
        return {"alignment": self.alignment, "n": self.n, "rmse_m": self.rmse_m,
                "mean_m": self.mean_m, "median_m": self.median_m, "max_m": self.max_m,
                "rot_rmse_deg": self.rot_rmse_deg, "scale": self.scale,
                "scale_error_pct": abs(self.scale - 1.0) * 100.0}


def ate(est: PoseTrajectory, gt: PoseTrajectory, alignment: str = "posyaw",
        scale_from_sim3: bool = True, align_first: int | None = None) -> AteResult:
    """ATE of ``est`` against ``gt`` (already associated, same length) after ``alignment``.

    ``scale`` is the Sim(3) scale that best maps the estimate onto the reference (reported for
    every alignment when ``scale_from_sim3``, since scale error is what a monocular user asks;
    NaN when the path cannot determine it); the alignment itself uses a scale only for ``sim3``,
    and ``p_aligned`` is exactly what the errors are measured on. ``align_first``: fit the
    alignment on the first N poses only (evo's ``--n_to_align``: the drift at the end shows).
    Raises :class:`VinkitError` when the path cannot determine ``alignment``
    (:func:`vinkit.eval.align.check_determined`).
    """
    n = len(est) if align_first is None else int(align_first)
    if not 1 <= n <= len(est):
        raise VinkitError(f"--align-first must be between 1 and the {len(est)} matched poses, got {align_first}")
    R, t, s = align(est.p[:n], gt.p[:n], alignment)
    p_aligned = s * est.p @ R.T + t
    err = np.linalg.norm(p_aligned - gt.p, axis=1)
    rot_err = np.array([np.linalg.norm(Log(Rg.T @ (R @ Re))) for Re, Rg in zip(est.R, gt.R, strict=True)])
    scale = s
    if scale_from_sim3 and len(est) >= 3:
        try:
            scale = align(est.p, gt.p, "sim3")[2]
        except VinkitError:  # the path does not determine a scale (static, a line): not reported
            scale = float("nan")
    return AteResult(alignment, len(err), float(np.sqrt(np.mean(err**2))), float(err.mean()),
                     float(np.median(err)), float(err.max()),
                     float(np.degrees(np.sqrt(np.mean(rot_err**2)))), float(scale), R, t, err, p_aligned)


def rpe_segments(est: PoseTrajectory, gt: PoseTrajectory, lengths=SEGMENTS_M, progress: bool = False
                 ) -> dict[str, dict]:
    """Relative error over segments of travelled distance (evo RPE, all pairs, 10 % tolerance).

    Returns ``{"7": {"trans_mean_m", "trans_rmse_m", "rot_mean_deg", "n"}, ...}``; segments longer
    than the path are reported with ``n = 0`` and a ``note`` saying so. ``progress``: a tqdm bar
    over the segment lengths (evo's RPE costs seconds per length on long paths).
    """
    from evo.core import metrics
    from evo.core.filters import FilterException
    from evo.core.units import Unit
    from tqdm import tqdm

    out: dict[str, dict] = {}
    pair = (_to_evo(gt), _to_evo(est))
    total = path_length(gt)
    for length in tqdm(lengths, desc="RPE", unit="length", disable=not progress or None):
        entry = {"trans_mean_m": float("nan"), "trans_rmse_m": float("nan"),
                 "rot_mean_deg": float("nan"), "n": 0}
        for relation, keys in ((metrics.PoseRelation.translation_part, ("trans_mean_m", "trans_rmse_m")),
                               (metrics.PoseRelation.rotation_angle_deg, ("rot_mean_deg", None))):
            rpe = metrics.RPE(relation, delta=length, delta_unit=Unit.meters, all_pairs=True)
            try:
                rpe.process_data(pair)
            except (metrics.MetricsException, FilterException):
                break
            stats = rpe.get_all_statistics()
            entry[keys[0]] = float(stats["mean"])
            if keys[1]:
                entry[keys[1]] = float(stats["rmse"])
            entry["n"] = int(len(rpe.error))
        if entry["n"] == 0:
            entry["note"] = (f"the path ({total:.2f} m) is shorter than the segment" if length > total
                             else "no pose pair this far apart along the path")
        out[f"{length:g}"] = entry
    return out


@dataclass(frozen=True)
class NeesResult:
    """Per-frame normalized estimation error squared of 6-DoF poses (:func:`pose_nees`).

    ``nees`` (F,) of the whole pose (expected 6); ``tilt`` (F,) of roll/pitch about the world's
    x, y axes (expected 2), ``yaw`` (F,) about world z (1), ``pos`` (F,) of the position (3): each
    the marginal NEES of its block, so the unobservable yaw and position of a VIO stand apart
    from the observable tilt. ``ref_index`` (F,): the reference sample each frame was compared with.
    """

    nees: np.ndarray
    tilt: np.ndarray
    yaw: np.ndarray
    pos: np.ndarray
    ref_index: np.ndarray

    def in_band(self, p: float = 0.95) -> float:
        """Fraction of frames whose ``nees`` lies in the two-sided ``p`` band of chi-square(6)."""
        from scipy.stats import chi2

        lo, hi = chi2.ppf([(1 - p) / 2, (1 + p) / 2], 6)
        return float(np.mean((self.nees > lo) & (self.nees < hi)))


def nearest_index(ref_t: np.ndarray, t: np.ndarray, max_diff: float = 0.01) -> np.ndarray:
    """Index of the sample of ``ref_t`` (sorted) nearest to each of ``t`` [s].

    Why not ``searchsorted`` alone: a frame stamped on an IMU sample time matches it only up to
    rounding, and the first sample at or after it is then a whole period late.

    Raises:
        VinkitError: when a time lies more than ``max_diff`` [s] from every reference sample.
    """
    ref_t, t = np.asarray(ref_t, float), np.asarray(t, float)
    if len(ref_t) == 0:
        raise VinkitError("the reference has no samples")
    k = np.clip(np.searchsorted(ref_t, t), 0, len(ref_t) - 1)
    prev = np.maximum(k - 1, 0)
    k = np.where(np.abs(ref_t[prev] - t) <= np.abs(ref_t[k] - t), prev, k)
    gap = np.abs(ref_t[k] - t)
    if len(t) and gap.max() > max_diff:
        i = int(np.argmax(gap))
        raise VinkitError(f"time {t[i]:.6f} s is {gap[i]:.4f} s from the nearest reference sample "
                          f"(more than max_diff = {max_diff} s)")
    return k


def pose_nees(t: np.ndarray, R: np.ndarray, p: np.ndarray, cov: np.ndarray, ref_t: np.ndarray,
              ref_R: np.ndarray, ref_p: np.ndarray, max_diff: float = 0.01) -> NeesResult:
    """NEES of estimated poses against a reference in the same world frame (no alignment).

    Args:
        t: (F,) estimate times [s]; ``R`` (F, 3, 3) ``R_WB``, ``p`` (F, 3) ``p_WB`` [m].
        cov: (F, 6, 6) covariance of the right-perturbation error ``[dtheta, dp]``
            (``R_true = R Exp(dtheta)``, ``p_true = p + dp``; ``CONVENTIONS.md``).
        ref_t, ref_R, ref_p: the reference (e.g. a simulation's ground truth), matched to each
            frame by :func:`nearest_index`.

    The rotation error ``Log(R_ref^T R)`` is moved to world axes (``R_ref e``, covariance
    ``R_ref S R_ref^T``) for the tilt/yaw split.
    """
    n = len(t)
    for name, a, shape in (("R", R, (n, 3, 3)), ("p", p, (n, 3)), ("cov", cov, (n, 6, 6))):
        if np.shape(a) != shape:
            raise VinkitError(f"pose_nees: {name} must have shape {shape} (one per time of t), got {np.shape(a)}")
    k = nearest_index(ref_t, t, max_diff)
    Rr = np.asarray(ref_R)[k]
    e = np.column_stack([np.array([Log(a.T @ b) for a, b in zip(Rr, R, strict=True)]).reshape(-1, 3),
                         np.asarray(p) - np.asarray(ref_p)[k]])
    T = np.zeros((len(e), 6, 6))
    T[:, :3, :3] = Rr
    T[:, 3:, 3:] = np.eye(3)
    e_w = np.einsum("nij,nj->ni", T, e)
    S_w = T @ np.asarray(cov) @ T.transpose(0, 2, 1)

    def block(sl: slice) -> np.ndarray:
        d = e_w[:, sl]
        return np.einsum("ni,ni->n", d, np.linalg.solve(S_w[:, sl, sl], d[..., None])[..., 0])

    return NeesResult(block(slice(0, 6)), block(slice(0, 2)), block(slice(2, 3)), block(slice(3, 6)), k)
