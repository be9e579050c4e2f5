"""Online calibration study (issue 16): the VIO started from a wrong calibration file.

Simulated along a real path (default udel_gore, 60 s from 2.1 s in, 10 Hz camera, 200 Hz IMU with
the EuRoC VI-Sensor noise and bias random walks, 250 features per camera, 1 px), the files
written with ``--calib-error`` (default ``rot=2deg,trans=3cm,focal=1%,td=8ms``: each camera's extrinsics
rotated and moved, focal lengths scaled, camera times shifted; ``vinkit.sim.calib_error``). Stereo and mono, the VIO on
its own start (no ground truth), every run on the same samples:

* ``exact``: the true calibration (true extrinsics, camera times corrected by the true ``td``);
* ``wrong``: the written calibration taken as exact (what a user without estimation gets);
* ``extrinsics``, ``time-offset``, ``both``, ``all``: the written calibration as the prior, those
  groups estimated online (``all``: intrinsics too); ``all-2-passes``: the same twice, the second
  pass from the first one's estimate (``VioConfig.calib_passes``); ``exact+all``: the exact
  calibration, all groups estimated all the same (what estimating costs when nothing is wrong).

For each: the ATE (position+yaw alignment), the final calibration error (rotation [deg],
translation [mm] per camera, ``td`` [ms]) with its 1-sigma from the window's covariance and the
error in sigmas (norm of the whitened error), and the per-frame cost [ms] (the benchmark of issue
16: each group on vs off, same run). ``all`` also estimates the intrinsics (raw
pixel residuals, CPI eq. 104); give ``focal=``/``center=`` in ``--calib-error`` to perturb them.

    .venv/bin/python scripts/vio_calibration.py [--path udel_gore] [--duration 60] [--seed 0] [--json out.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import numpy as np
from vio_diagnosis import parse_overrides

from vinkit.datasets import groundtruth_to_tum, shared_dir
from vinkit.errors import VinkitError
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.pipeline import VioInput, run_vio
from vinkit.eval import associate, ate
from vinkit.geometry import Log
from vinkit.sensors import EUROC_IMU_NOISE
from vinkit.sim import SimConfig, simulate_dataset
from vinkit.sim.dataset import true_tracks
from vinkit.threads import limit_threads

OFFSETS = {"euroc_V1_01_easy": 20.0, "udel_gore": 2.1, "tum_corridor1_512_16_okvis": 0.0}
ALL = "extrinsics,time-offset,intrinsics"
RUNS = {"exact": ("", 1), "wrong": ("", 1), "extrinsics": ("extrinsics", 1), "time-offset": ("time-offset", 1),
        "both": ("extrinsics,time-offset", 1), "all": (ALL, 1), "all-2-passes": (ALL, 2), "exact+all": (ALL, 1)}


def _one(data, mono: bool, name: str, config: str = "") -> dict:
    n_cams = 1 if mono else 2
    feats = data.tracks.select(data.tracks.cam_id < n_cams)
    calibs = data.calibs[:n_cams]
    td = data.calib_error.td_ns * 1e-9
    if name.startswith("exact"):
        calibs = data.true_calibs[:n_cams]
        feats = true_tracks(data).select(data.tracks.cam_id < n_cams)
    inp = VioInput(data.imu, EUROC_IMU_NOISE, feats, calibs, data.trajectory.t_origin_ns, "sim")
    tic = time.perf_counter()
    try:
        groups, passes = RUNS[name]
        res = run_vio(inp, VioConfig(calibrate=groups, calib_passes=passes, **parse_overrides(config)), init="auto")
    except VinkitError as exc:
        return {"run": name, "error": str(exc)}
    wall = time.perf_counter() - tic
    est, ref = associate(res.trajectory(), groundtruth_to_tum(data.ground_truth))
    out = {"run": name, "ate_m": ate(est, ref, "posyaw").rmse_m, "ms_per_frame": 1e3 * wall / len(res.t),
           "restarts": len(res.init.get("restarts", [])), "warnings": res.warnings}
    cal = res.calibration
    if cal is None:
        return out
    sig = cal["sigma"]
    if "rot_deg" in sig:
        for j in range(n_cams):
            T, T0 = cal["T_BS"][j], data.true_calibs[j].T_BS
            e_r = Log(T0[:3, :3].T @ T[:3, :3])  # right perturbation, the estimator's own coordinates
            e_t = T[:3, 3] - T0[:3, 3]
            out[f"cam{j}"] = {"rot_err_deg": float(np.degrees(np.linalg.norm(e_r))),
                              "trans_err_mm": float(1e3 * np.linalg.norm(e_t)),
                              "rot_sigma_deg": sig["rot_deg"][j], "trans_sigma_mm": [1e3 * s for s in sig["trans_m"][j]],
                              "rot_err_in_sigma": float(np.max(np.abs(np.degrees(e_r) / sig["rot_deg"][j]))),
                              "trans_err_in_sigma": float(np.max(np.abs(e_t / np.array(sig["trans_m"][j]))))}
    if "td_s" in sig:
        out["td_err_ms"] = 1e3 * (cal["td_s"] - td)
        out["td_sigma_ms"] = 1e3 * sig["td_s"]
    if "intrinsics" in sig:
        for j in range(n_cams):
            k, k0 = np.array(cal["intrinsics"][j]), np.array(data.true_calibs[j].intrinsics)
            sd = np.array(sig["intrinsics"][j])
            out[f"cam{j}"] = {**out.get(f"cam{j}", {}),
                              "focal_err_pct": (100 * (k[:2] - k0[:2]) / k0[:2]).tolist(),
                              "center_err_px": (k[2:4] - k0[2:]).tolist(),
                              "intr_err_in_sigma": float(np.max(np.abs(k[:4] - k0) / sd[:4])),
                              "distortion_err": (k[4:] - np.r_[data.true_calibs[j].distortion, np.zeros(4)][:4]).tolist()}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--path", default="udel_gore", choices=sorted(OFFSETS))
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--features", type=int, default=250)
    ap.add_argument("--calib-error", default="rot=2deg,trans=3cm,focal=1%,td=8ms")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--modes", nargs="+", default=["stereo", "mono"], choices=["stereo", "mono"])
    ap.add_argument("--runs", nargs="+", default=list(RUNS), choices=list(RUNS))
    ap.add_argument("--config", default="", help="other VioConfig fields, e.g. cauchy_k=2")
    ap.add_argument("--json")
    args = ap.parse_args()
    limit_threads(1)
    traj = shared_dir() / "data" / "trajectories" / f"{args.path}.txt"
    data = simulate_dataset(SimConfig(trajectory=str(traj), duration=args.duration, t_offset=OFFSETS[args.path],
                                      imu_rate=200, cam_rate=10, noise="euroc", n_features=args.features,
                                      pixel_noise=1.0, calib_error=args.calib_error, seed=args.seed))
    print(f"{args.path}, {args.duration:.0f} s, calib error {args.calib_error}, seed {args.seed}; errors per camera:",
          [dataclasses.asdict(e) for e in data.calib_error.cameras])
    rows = []
    for mode in args.modes:
        for name in args.runs:
            r = {"mode": mode, **_one(data, mode == "mono", name, args.config)}
            rows.append(r)
            print(json.dumps({k: v for k, v in r.items() if k != "warnings"}, default=float))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1, default=float)


if __name__ == "__main__":
    main()
