"""Closed form on real EuRoC V1_01_easy IMU data (issue 5 "Real IMU" check).

Study A (``euroc_v101_start``): the real 200 Hz ADIS16448 IMU and the ground truth of the moving
part (after 5 s); bearings of random landmarks simulated from the ground-truth poses through the
real cam0 calibration (radial-tangential distortion, 1 px noise, undistorted back with OpenCV).
Windows of 1 s and 2 s every 2.5 s; the solver estimates the gyro bias.

Study B (``euroc_v101_tracks30s``): the real monocular tracks and IMU; windows in the moving part,
ground truth from ``groundtruth_200hz.txt`` (velocity by differentiating a cubic spline).

Usage: ``.venv/bin/python scripts/closed_form_euroc.py [--quick] [--json OUT]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

# One BLAS thread per process: the problems are small and threads only contend (10x slower here).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

from vinkit.datasets import load_euroc, load_tracks_csv, read_tum, shared_dir  # noqa: E402
from vinkit.errors import VinkitError  # noqa: E402
from vinkit.init import ClosedFormSolver, roll_pitch_from_rotation  # noqa: E402
from vinkit.init.windows import track_window  # noqa: E402
from vinkit.sim.camera import project, undistort  # noqa: E402

#: Solver variants: name -> (solver options, use the ground-truth accelerometer bias).
VARIANTS = {
    "plain": ({}, False),
    "bg": ({"estimate_gyro_bias": True}, False),
    "bg+ba": ({"estimate_gyro_bias": True, "estimate_accel_bias": True}, False),
    "bg+ba prior": ({"estimate_gyro_bias": True, "estimate_accel_bias": True, "accel_bias_sigma": 0.2}, False),
    "bg, ba=gt": ({"estimate_gyro_bias": True}, True),
}


def _wrap_deg(a: float) -> float:
    return abs(float(np.degrees((a + np.pi) % (2.0 * np.pi) - np.pi)))


def _errors(res, R0, v0_W) -> dict:
    v_true = R0.T @ v0_W
    roll, pitch = roll_pitch_from_rotation(R0)
    s = np.linalg.norm(v_true)
    return {
        "speed": float(s),
        "E_v_pct": 100.0 * float(np.linalg.norm(res.V - v_true)) / s,
        "E_speed_pct": 100.0 * abs(float(np.linalg.norm(res.V)) - s) / s,
        # Angle between estimated and true gravity directions: EuRoC's IMU sits at pitch ~ -70 deg
        # where ZYX roll is ill-conditioned (d roll ~ d tilt / cos(pitch)), so report both.
        "E_tilt_deg": float(np.degrees(np.arccos(np.clip(
            res.G @ (R0.T @ np.array([0.0, 0.0, -1.0])) / np.linalg.norm(res.G), -1.0, 1.0)))),
        "E_roll_deg": _wrap_deg(res.roll - roll),
        "E_pitch_deg": _wrap_deg(res.pitch - pitch),
    }


def _landmarks(rng, calib, R_WC, p_WC, n, depth=(2.0, 6.0)):
    """Points in the first camera's view, returned in W."""
    w, h = calib.resolution
    uv = rng.uniform([0, 0], [w - 1, h - 1], (n, 2))
    xy = undistort(calib, uv)
    z = rng.uniform(*depth, n)
    P_C = np.column_stack([xy * z[:, None], z])
    return p_WC + P_C @ R_WC.T


def imu_consistency(data) -> dict:
    """How well the real IMU, integrated from the ground-truth state and biases, reproduces the
    ground-truth positions after 1 s and 2 s: the floor below which no IMU-based estimate can agree
    with this ground truth."""
    from vinkit.init import imu_terms

    gt, imu = data.ground_truth, data.imu
    g = np.array([0.0, 0.0, -9.81])
    err = {1: [], 2: []}
    for t0 in np.arange(8.0, 130.0, 2.0):
        k0 = int(np.searchsorted(gt.t, gt.t[0] + t0))
        ks = np.array([k0, k0 + 20, k0 + 40])
        terms = imu_terms(imu.t, imu.gyro, imu.accel, gt.t[ks], bg=gt.bg[k0], ba=gt.ba[k0])
        for j in (1, 2):
            t = gt.t[ks[j]] - gt.t[k0]
            pred = gt.p[k0] + gt.v[k0] * t + 0.5 * g * t * t + gt.R[k0] @ terms.alpha[j]
            err[j].append(float(np.linalg.norm(pred - gt.p[ks[j]])))
    return {f"pos_err_{j}s_m": {"median": float(np.median(e)), "p90": float(np.percentile(e, 90))}
            for j, e in err.items()}


def _start_windows(data, durations, step, quick):
    """Study A windows: ``(dur, t0, ks, f_W, keep, xy)`` with 10 Hz images on ground-truth stamps and
    up to 25 random landmarks 2-6 m in front of the first camera that stay in view."""
    gt, calib = data.ground_truth, data.cameras[0].calib
    T_BS = calib.T_BS
    rng = np.random.default_rng(0)
    t_end = gt.t[-1] - max(durations) - 0.1
    starts = np.arange(gt.t[0] + 6.0, min(t_end, gt.t[0] + (40.0 if quick else 140.0)), step)
    for dur in durations:
        for t0 in starts:
            k0 = int(np.searchsorted(gt.t, t0))
            ks = np.arange(k0, k0 + int(round(dur * 20)) + 1, 2)
            R_WC = gt.R[ks] @ T_BS[:3, :3]
            p_WC = gt.p[ks] + gt.R[ks] @ T_BS[:3, 3]
            f_W = _landmarks(rng, calib, R_WC[0], p_WC[0], 200)
            P_C = np.einsum("jba,jib->jia", R_WC, f_W[None] - p_WC[:, None])
            w, h = calib.resolution
            ok = np.all(P_C[..., 2] > 0.5, axis=0)
            uv = np.stack([project(calib, P) for P in P_C])
            ok &= np.all((uv[..., 0] >= 0) & (uv[..., 0] < w) & (uv[..., 1] >= 0) & (uv[..., 1] < h), axis=0)
            keep = np.flatnonzero(ok)[:25]
            if keep.size < 5:
                continue
            uv = uv[:, keep] + rng.standard_normal((len(ks), keep.size, 2))
            xy = np.stack([undistort(calib, u) for u in uv])
            yield dur, t0, ks, f_W[keep], xy


def study_start(data, durations, step, quick) -> list[dict]:
    gt, imu, calib = data.ground_truth, data.imu, data.cameras[0].calib
    f = float(np.mean(calib.intrinsics[:2]))
    out = []
    for dur, t0, ks, _, xy in _start_windows(data, durations, step, quick):
        for name, (opts, use_gt_ba) in VARIANTS.items():
            solver = ClosedFormSolver(T_BS=calib.T_BS, bearing_sigma=1.0 / f, noise=data.imu_noise, **opts)
            rec = {"study": "start", "duration": dur, "t0": float(t0 - gt.t[0]), "variant": name,
                   "n_images": len(ks), "n_features": int(xy.shape[1]), "failed": ""}
            ba = gt.ba[ks[0]] if use_gt_ba else None
            try:
                res = solver.solve(imu.t, imu.gyro, imu.accel, gt.t[ks], xy, ba=ba)
            except VinkitError as exc:
                out.append(rec | {"failed": str(exc)[:120]})
                continue
            rec |= _errors(res, gt.R[ks[0]], gt.v[ks[0]])
            if res.bias_gyro is not None:
                rec["E_bg"] = float(np.linalg.norm(res.bias_gyro - gt.bg[ks[0]]))
            out.append(rec)
    return out


def study_bound(data, durations, step, quick) -> list[dict]:
    """Cramer-Rao bounds of the study A windows (``vinkit.init.bounds``): the IMU terms from the
    real IMU with the ground-truth biases, the true state from the ground truth, 1 px bearings;
    with the accelerometer bias known, and with it as three more unknowns of the window."""
    from vinkit.init import imu_terms
    from vinkit.init.bounds import cramer_rao

    gt, imu, calib = data.ground_truth, data.imu, data.cameras[0].calib
    f = float(np.mean(calib.intrinsics[:2]))
    out = []
    for dur, t0, ks, f_B0, _ in _start_windows(data, durations, step, quick):
        R0, p0 = gt.R[ks[0]], gt.p[ks[0]]
        terms = imu_terms(imu.t, imu.gyro, imu.accel, gt.t[ks], bg=gt.bg[ks[0]], ba=gt.ba[ks[0]])
        G, V, F = R0.T @ np.array([0.0, 0.0, -9.81]), R0.T @ gt.v[ks[0]], (f_B0 - p0) @ R0
        speed = float(np.linalg.norm(V))
        for name, with_ba in (("CRLB", False), ("CRLB b_a unknown", True)):
            b = cramer_rao(terms, calib.T_BS, G, V, F, 1.0 / f, accel_bias=with_ba)
            out.append({"study": "start", "duration": dur, "t0": float(t0 - gt.t[0]), "variant": name,
                        "failed": "", "E_v_pct": 100.0 * b.E_v / speed, "E_tilt_deg": b.E_tilt_deg,
                        "E_roll_deg": b.E_roll_deg, "E_pitch_deg": b.E_pitch_deg})
    return out


def study_tracks(root, eu, durations, quick) -> list[dict]:
    from scipy.interpolate import CubicSpline
    from scipy.spatial.transform import Rotation, Slerp

    base = root / "data" / "euroc_v101_tracks30s"
    rec = load_tracks_csv(base / "eqvio_processed_30s.csv")
    tum = read_tum(base / "groundtruth_200hz.txt")
    t_tum = tum.t - rec.t_origin_ns * 1e-9
    spline = CubicSpline(t_tum, tum.p)
    slerp = Slerp(t_tum, Rotation.from_matrix(tum.R))
    # The 200 Hz file's world frame is not gravity-aligned (it differs from EuRoC's
    # state_groundtruth_estimate0, same recording and time origin, by 2-3 deg in tilt), so tilt,
    # roll and pitch are scored against the EuRoC estimate; the body-frame velocity is invariant to
    # the world frame and is scored against both. The EuRoC estimate also gives b_a for "ba=gt".
    f = 458.0  # cam0 focal length [px]: tracks are normalised, 1 px ~ 1/458 rad
    out = []
    starts = np.arange(5.0, 28.0 - max(durations), 2.0 if quick else 1.0)
    for dur in durations:
        for t0 in starts:
            try:
                win = track_window(rec.features, rec.t_origin_ns, t0, dur, max_images=int(dur * 10) + 1,
                                   max_features=30)
            except VinkitError as exc:
                out.append({"study": "tracks", "duration": dur, "t0": float(t0), "variant": "all",
                            "failed": str(exc)[:120]})
                continue
            ti = win.t_images[0]
            k = int(np.argmin(np.abs(eu.t - ti)))
            R_tum = slerp([ti]).as_matrix()[0]
            v_body_tum = R_tum.T @ spline(ti, 1)
            for name, (opts, use_gt_ba) in VARIANTS.items():
                r = {"study": "tracks", "duration": dur, "t0": float(t0), "variant": name, "failed": "",
                     "n_images": int(win.t_images.size), "n_features": int(win.feature_ids.size)}
                # Real tracks carry wrong associations: drop the worst-fitting ones.
                solver = ClosedFormSolver(T_BS=rec.calib.T_BS, bearing_sigma=1.0 / f, reject_outliers=True, **opts)
                try:
                    res = solver.solve(rec.imu.t, rec.imu.gyro, rec.imu.accel, win.t_images, win.xy,
                                       ba=eu.ba[k] if use_gt_ba else None)
                except VinkitError as exc:
                    out.append(r | {"failed": str(exc)[:120]})
                    continue
                r["residual_deg"] = float(np.degrees(res.residual_rms))
                r["n_inliers"] = int(res.inliers.sum())
                r["gt_dt"] = float(eu.t[k] - ti)
                r |= _errors(res, eu.R[k], eu.v[k])
                r["E_v_pct_tum"] = 100.0 * float(np.linalg.norm(res.V - v_body_tum) / np.linalg.norm(v_body_tum))
                out.append(r)
    return out


def summarize(rows: list[dict]) -> list[dict]:
    import pandas as pd

    df = pd.DataFrame(rows)
    summary = []
    for (study, dur, variant), g in df.groupby(["study", "duration", "variant"], sort=False):
        ok = g[g["failed"] == ""]
        entry = {"study": study, "duration_s": dur, "variant": variant, "windows": len(g),
                 "failed": int((g["failed"] != "").sum())}
        for k in ("E_v_pct", "E_v_pct_tum", "E_speed_pct", "E_tilt_deg", "E_roll_deg", "E_pitch_deg"):
            if k not in ok:
                continue
            x = ok[k].to_numpy(dtype=float)
            entry[k] = {"median": float(np.median(x)), "p90": float(np.percentile(x, 90)),
                        "max": float(x.max()), "mean": float(x.mean())} if x.size else None
        if len(ok):
            entry["within_5pct_speed"] = float(np.mean(ok["E_v_pct"] < 5.0))
            entry["within_0.5deg_rp"] = float(np.mean((ok["E_roll_deg"] < 0.5) & (ok["E_pitch_deg"] < 0.5)))
            entry["within_0.5deg_tilt"] = float(np.mean(ok["E_tilt_deg"] < 0.5))
        summary.append(entry)
    return summary


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer windows")
    ap.add_argument("--json", default=None, help="write every window and the summary here")
    ap.add_argument("--only", choices=("start", "tracks", "bound"), default=None, help="run one study")
    args = ap.parse_args()
    root = shared_dir()
    if root is None:
        print("shared data folder not found", file=sys.stderr)
        return 2
    start = time.time()
    data = load_euroc(root / "data" / "euroc_v101_start", load_features=False)  # read once, shared by all
    rows = []
    if args.only in (None, "start"):
        rows += study_start(data, (1.0, 2.0), 2.5, args.quick)
    if args.only in (None, "bound"):
        rows += study_bound(data, (1.0, 2.0), 2.5, args.quick)
    if args.only in (None, "tracks"):
        rows += study_tracks(root, data.ground_truth, (1.0, 2.0), args.quick)
    summary = summarize(rows)
    consistency = imu_consistency(data)
    print(json.dumps({"imu_vs_ground_truth": consistency}))
    for s in summary:
        print(json.dumps(s))
    print(f"{len(rows)} windows in {time.time() - start:.0f} s", file=sys.stderr)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"imu_vs_ground_truth": consistency, "summary": summary, "windows": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
