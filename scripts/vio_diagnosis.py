"""Where the VIO's error comes from (issue 19, step 1): the same simulated recording run with one
source of error removed or one window setting changed at a time.

Settings of the OpenVINS comparison: 10 Hz stereo (or mono), 200 Hz IMU with the EuRoC VI-Sensor
noise and bias random walks, 250 features per camera, 1 px. Variants (each on the same seed):

* ``default``: ``vinkit run`` as a user runs it (own initialization, no ground truth);
* ``gt_init``: started from the true state (also gives the NEES of the latest pose, 6 DoF);
* ``no_imu_noise`` / ``no_pixel_noise``: the same motion and landmarks with that noise off
  (ground-truth start, so that only the noise source differs from ``gt_init``);
* ``no_noise``: both off: what is left is the estimator's own model error;
* ``window_2x`` / ``window_4x``: inertial and pose windows 2x / 4x longer (ground-truth start).

``--sampling hold`` runs every variant with the preintegration holding each IMU sample (CPI Sec.
4.2.1, the default before this study) instead of ``linear`` (``VioConfig.imu_sampling``).

Reported: ATE after position+yaw alignment, rotation RMSE, relative error per travelled
distance (evo RPE, 7–35 m), the mean NEES, and the CPU cost per frame.

    .venv/bin/python scripts/vio_diagnosis.py [--path udel_gore] [--duration 169.8] [--mono]
        [--variants default gt_init ...] [--workers 2] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time

PATHS = {"udel_gore": ("udel_gore.txt", 2.1, 169.8), "euroc_V1_01_easy": ("euroc_V1_01_easy.txt", 10.3, 134.1),
         "tum_corridor1_512_16_okvis": ("tum_corridor1_512_16_okvis.txt", 0.0, None)}
VARIANTS = ("default", "gt_init", "no_imu_noise", "no_pixel_noise", "no_noise", "window_2x", "window_4x")


def trial(seed: int, path: str, duration: float | None, mono: bool, variant: str, features: int,
          sampling: str = "linear", config: str = "") -> dict:
    """One run; returns its errors and cost (a Monte Carlo trial of ``vinkit.sim.run_trials``).
    ``config``: ``VioConfig`` fields to set, ``"name=value,name=value"`` (YAML values)."""
    from vinkit.datasets import groundtruth_to_tum, shared_dir
    from vinkit.estimation.vio.config import VioConfig
    from vinkit.estimation.vio.pipeline import VioInput, run_vio
    from vinkit.estimation.vio.window import NavState
    from vinkit.eval import associate, ate, pose_nees
    from vinkit.eval.metrics import rpe_segments
    from vinkit.sensors import EUROC_IMU_NOISE
    from vinkit.sim import SimConfig, simulate_dataset

    name, t_offset, default_duration = PATHS[path]
    sim = SimConfig(trajectory=str(shared_dir() / "data" / "trajectories" / name), imu_rate=200.0, cam_rate=10.0,
                    t_offset=t_offset, duration=duration or default_duration or 60.0, noise="euroc",
                    n_features=features, pixel_noise=1.0, stereo=not mono, seed=seed)
    if variant in ("no_imu_noise", "no_noise"):
        sim.noise = "none"
    if variant in ("no_pixel_noise", "no_noise"):
        sim.pixel_noise = 0.0
    data = simulate_dataset(sim)
    gt = data.ground_truth
    # The estimator keeps the sensor's nominal densities in every variant (a noise-free IMU is
    # still weighted as the VI-Sensor: only the data change).
    inp = VioInput(data.imu, EUROC_IMU_NOISE, data.tracks, data.calibs, data.trajectory.t_origin_ns, name)
    scale = {"window_2x": 2, "window_4x": 4}.get(variant, 1)
    # ``config`` wins over the variant's settings (e.g. ``pose_window=6``).
    cfg = VioConfig(**{"inertial_window": 6 * scale, "pose_window": 8 * scale, "covariance": variant != "default",
                       "imu_sampling": sampling, **parse_overrides(config)})
    if variant == "default":
        res = run_vio(inp, cfg, init="auto")
    else:
        s0 = NavState(gt.R[0], gt.p[0], gt.v[0], gt.bg[0], gt.ba[0])
        res = run_vio(inp, cfg, init="given", initial_state=s0)
    gt_tum = groundtruth_to_tum(gt)
    est, ref = associate(res.trajectory(), gt_tum)
    a = ate(est, ref, "posyaw")
    out = {"ate_m": a.rmse_m, "rot_deg": a.rot_rmse_deg, "ms_per_frame": 1e3 * res.cpu_s / len(res.t),
           "frames": len(res.t), "init": res.init["method"]}
    for length, e in rpe_segments(est, ref, (7.0, 14.0, 21.0, 35.0)).items():
        out[f"rpe{length}_m"] = e["trans_mean_m"]
    if res.cov is not None:
        n = pose_nees(res.t, res.R, res.p, res.cov, gt.t, gt.R, gt.p)
        out["nees_mean"] = float(n.nees.mean())
        out["nees_in_band"] = n.in_band()  # chi2(6) 95 % band
        out.update({f"nees_{b}": float(getattr(n, b).mean()) for b in ("tilt", "yaw", "pos")})
    return out


def parse_overrides(text: str) -> dict:
    """``"name=value,..."`` -> ``{name: value}`` with YAML-typed values (``--config`` of the scripts)."""
    import yaml

    return {k.strip(): yaml.safe_load(v) for k, v in (kv.split("=", 1) for kv in text.split(",") if kv.strip())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--path", default="udel_gore", choices=sorted(PATHS))
    ap.add_argument("--duration", type=float, help="seconds (default: the issue's full path)")
    ap.add_argument("--mono", action="store_true")
    ap.add_argument("--features", type=int, default=250)
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS[:5]), choices=VARIANTS)
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--sampling", default="linear", choices=["linear", "hold"], help="VioConfig.imu_sampling")
    ap.add_argument("--config", nargs="+", default=[""],
                    help="VioConfig fields per setting, e.g. slam_landmarks=60 (each a separate setting)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", help="write the table here")
    args = ap.parse_args()
    from vinkit.sim.montecarlo import run_trials

    tic = time.perf_counter()
    res = run_trials(trial, {"path": [args.path], "duration": [args.duration], "mono": [args.mono],
                             "variant": args.variants, "features": [args.features],
                             "sampling": [args.sampling], "config": args.config},
                     seeds=args.seeds, workers=args.workers)
    table = res.table
    if table["error"].notna().any():
        print(table[table["error"].notna()][["variant", "seed", "error"]].to_string())
    cols = [c for c in ("variant", "config", "seed", "init", "ate_m", "rot_deg", "rpe7_m", "rpe14_m", "rpe21_m", "nees_mean",
                        "nees_tilt", "nees_yaw", "nees_pos", "nees_in_band", "ms_per_frame") if c in table]
    print(f"{args.path}, {'mono' if args.mono else 'stereo'}, {args.features} features, {args.sampling} sampling, "
          f"{time.perf_counter() - tic:.0f} s")
    print(table[cols].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(json.loads(table.to_json(orient="records")), fh, indent=1)


if __name__ == "__main__":
    main()
