"""Consistency of the direct VINS' covariances against the truth of a rendered recording (issue 15).

Runs :func:`~vinkit.estimation.direct.pipeline.run_direct` from the ground-truth start and records,
for every tracking factor and every loop-closure candidate that reaches the chi-square test, the
error against the exact relative pose of the rendering:

* tracking factors: NEES of the measured relative pose with its covariance (keyframe share plus
  own part), 6 dof (median 5.35, mean 6);
* loop-closure candidates: NEES of the measurement, NEES of the graph's prediction (estimated
  relative pose against the truth, with iSAM2's joint marginal ``H P H^T``), and the test's
  chi-square (measurement against prediction, with every covariance the test uses);
* the least-squares systematic translation error ``A`` of the tracking factors
  (``p_m - p = A p``), and the prediction's position error per metre of path between candidates.

Usage: ``.venv/bin/python scripts/direct_covariance_check.py DATASET [--imu-sampling hold]
[--loop-systematic-sigma 0] [--model cpi2]`` (e.g. a folder of ``scripts/direct_loop_closures.sh``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gtsam
import numpy as np

from vinkit.estimation.direct.factor import relative_pose_residual
from vinkit.estimation.direct.graph import DirectGraph, X
from vinkit.estimation.direct.pipeline import DirectConfig, load_direct_input, run_direct


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", type=Path)
    ap.add_argument("--model", default="cpi2")
    ap.add_argument("--imu-sampling", default="linear", choices=["linear", "hold"])
    ap.add_argument("--loop-systematic-sigma", type=float, default=DirectConfig.loop_systematic_sigma)
    ap.add_argument("--finest-level", type=int, default=0)
    args = ap.parse_args()
    cfg = DirectConfig(model=args.model, init="groundtruth", imu_sampling=args.imu_sampling,
                       loop_systematic_sigma=args.loop_systematic_sigma, finest_level=args.finest_level)
    inp = load_direct_input(args.dataset)
    gt = inp.ds.ground_truth
    t_all = (inp.t_ns - inp.ds.t_origin_ns) * 1e-9
    sel = np.flatnonzero((t_all >= inp.ds.imu.t[0]) & (t_all <= inp.ds.imu.t[-1]))[:: cfg.frame_stride]
    gi = np.array([int(np.argmin(np.abs(gt.t - t_all[f]))) for f in sel])  # node -> ground-truth sample
    path = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(gt.p, axis=0), axis=1))]

    def truth(k: int, j: int):
        a, b = gi[k], gi[j]
        return gt.R[a].T @ gt.R[b], gt.R[a].T @ (gt.p[b] - gt.p[a])

    def error(k: int, j: int, R_m, p_m):
        """``[dtheta, dp]`` of the truth in the measurement's parameterization (eq. 124)."""
        return relative_pose_residual(np.eye(3), np.zeros(3), *truth(k, j), R_m, p_m)[0]

    track, cand = [], []
    add_relative, relative_chi2 = DirectGraph.add_relative, DirectGraph.relative_chi2

    def add(self, k, j, R_kj, p_kj, cov, cov_keyframe=None):
        if cov_keyframe is not None:
            e = error(k, j, R_kj, p_kj)
            track.append((e, cov + cov_keyframe, truth(k, j)[1], -e[3:]))
        return add_relative(self, k, j, R_kj, p_kj, cov, cov_keyframe)

    def chi2(self, k, j, R_kj, p_kj, cov, cov_prediction=None):
        c = relative_chi2(self, k, j, R_kj, p_kj, cov, cov_prediction)
        Tk, Tj = self.isam.calculateEstimatePose3(X(k)), self.isam.calculateEstimatePose3(X(j))
        Rk, Rj = Tk.rotation().matrix(), Tj.rotation().matrix()
        e, J = relative_pose_residual(Rk, Tk.translation(), Rj, Tj.translation(), *truth(k, j))
        H = np.hstack([J["theta_k"], J["p_k"] @ Rk, J["theta_j"], J["p_j"] @ Rj])
        keys = gtsam.KeyVector()
        keys.append(X(k))
        keys.append(X(j))
        S = H @ self.isam.jointMarginalCovariance(keys).fullMatrix() @ H.T
        em = error(k, j, R_kj, p_kj)
        cand.append({"chi2": c, "nees_meas": em @ np.linalg.solve(cov, em), "nees_pred": e @ np.linalg.solve(S, e),
                     "err_deg": np.degrees(np.linalg.norm(em[:3])), "err_m": np.linalg.norm(em[3:]),
                     "dist": np.linalg.norm(truth(k, j)[1]), "path": path[gi[j]] - path[gi[k]],
                     "pred_err_m": np.linalg.norm(e[3:])})
        return c

    DirectGraph.add_relative, DirectGraph.relative_chi2 = add, chi2
    try:
        res = run_direct(inp, cfg)
    finally:
        DirectGraph.add_relative, DirectGraph.relative_chi2 = add_relative, relative_chi2
    s = res.summary()
    print(f"{args.dataset}: {s['keyframes']} keyframes, {res.tracking_failures} frames on the IMU alone, loop closures "
          f"{s['loop_closures']['accepted']} accepted, rejected {s['loop_closures']['rejected_by']}")
    nees = np.array([e @ np.linalg.solve(C, e) for e, C, _, _ in track])
    print(f"tracking factors: {len(nees)}, NEES median {np.median(nees):.2f} mean {nees.mean():.2f} (6 dof: 5.35 / 6)")
    P = np.array([p for _, _, p, _ in track])
    D = np.array([d for _, _, _, d in track])
    A = np.linalg.lstsq(P, D, rcond=None)[0].T
    print("least-squares systematic translation error A (p_m - p = A p) x 1e3, IMU frame:")
    print(np.array2string(1e3 * A, precision=2, suppress_small=True))
    print(f"  rms entry {1e3 * np.sqrt(np.mean(A ** 2)):.2f}e-3")
    if cand:
        get = {k: np.array([c[k] for c in cand]) for k in cand[0]}
        limit = res.config.loop_chi2_prob
        from scipy.stats import chi2 as chi2_dist

        passed = get["chi2"] < chi2_dist.ppf(limit, 6)
        print(f"loop-closure candidates at the chi-square test: {len(cand)}, passed {passed.sum()}; NEES of the "
              f"measurement median {np.median(get['nees_meas']):.1f}, of the graph's prediction median "
              f"{np.median(get['nees_pred']):.1f}; chi-square median {np.median(get['chi2']):.1f}")
        print(f"  errors against the truth: at most {get['err_deg'].max():.3f} deg, {1e3 * get['err_m'].max():.1f} mm "
              f"({100 * (get['err_m'] / get['dist']).max():.2f} % of the distance, {get['dist'].min():.1f}-"
              f"{get['dist'].max():.1f} m); prediction's position error per metre of path, median "
              f"{1e3 * np.median(get['pred_err_m'] / get['path']):.2f} mm/m")


if __name__ == "__main__":
    main()
