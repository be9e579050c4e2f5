"""The whole pipeline from pixels (issue 14): rendered stereo -> front end -> VIO, no ground truth.

For each path and seed: ``vinkit render`` of ``--duration`` seconds (20 Hz stereo, 200 Hz IMU with
the EuRoC VI-Sensor noise and bias random walks, the default room scene, 1.8 DN image noise), then
what ``vinkit run DIR`` does (the front end on the images, the VIO with its own initialization),
evaluated with position+yaw alignment against the recording's ground truth. Next to it the
features-only simulation of the same path and noise (``vinkit simulate`` with the same trajectory,
rates and seed: the *same* IMU samples; 200 features per frame, as the front end's target, 1 px
pixel noise), run and evaluated the same way. The issue asks rendered ATE <= 1.5x features-only.

    .venv/bin/python scripts/render_pipeline.py [--duration 60] [--seeds 0 1] [--work /tmp/vinkit_render]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from render_frontend import PATHS

from vinkit.datasets import groundtruth_to_tum
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.pipeline import VioInput, load_input, run_vio
from vinkit.eval import associate, ate
from vinkit.render.sequence import RenderConfig, load_rendered, render_dataset
from vinkit.sim import simulate_dataset
from vinkit.sim.presets import imu_noise_preset
from vinkit.threads import limit_threads


def _errors(res, gt) -> dict:
    est, ref = associate(res.trajectory(), groundtruth_to_tum(gt))
    a = ate(est, ref, "posyaw")
    return {"ate_m": a.rmse_m, "rot_deg": a.rot_rmse_deg, "init": res.init["method"],
            "frames": len(res.t), "warnings": len(res.warnings)}


def one(path: str, t_offset: float, duration: float, seed: int, work: Path) -> dict:
    """Rendered and features-only runs of one path and seed."""
    config = RenderConfig(trajectory=path, t_offset=t_offset, duration=duration, seed=seed)
    folder = work / f"{path}_{t_offset:g}_{duration:g}_s{seed}"
    if not ((folder / "render.yaml").is_file() and RenderConfig.from_yaml(folder / "render.yaml") == config):
        render_dataset(config, folder)
    seq = load_rendered(folder)
    tic = time.perf_counter()
    pixels = run_vio(load_input(folder), VioConfig())
    out = {"rendered": {**_errors(pixels, seq.ground_truth), "wall_s": time.perf_counter() - tic}}
    sim_cfg = config.sim_config()
    sim_cfg.n_features = 200
    data = simulate_dataset(sim_cfg)
    inp = VioInput(data.imu, imu_noise_preset(config.noise), data.tracks, data.calibs,
                   data.trajectory.t_origin_ns, path)
    out["features_only"] = _errors(run_vio(inp, VioConfig()), data.ground_truth)
    out["ratio"] = out["rendered"]["ate_m"] / out["features_only"]["ate_m"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="seconds per run (default 60)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--work", default="/tmp/vinkit_render", help="folder for the rendered sequences")
    ap.add_argument("--json", help="write every figure here")
    args = ap.parse_args()
    limit_threads(1)
    report = {}
    for path, t_offset in PATHS.items():
        for seed in args.seeds:
            r = one(path, t_offset, args.duration, seed, Path(args.work))
            report[f"{path}/{seed}"] = r
            a, b = r["rendered"], r["features_only"]
            print(f"{path} seed {seed}: rendered ATE {a['ate_m']:.4f} m / {a['rot_deg']:.2f} deg "
                  f"(init {a['init']}, {a['frames']} frames, {a['wall_s']:.0f} s with the front end), "
                  f"features-only {b['ate_m']:.4f} m / {b['rot_deg']:.2f} deg: ratio {r['ratio']:.2f} "
                  f"(target <= 1.5)", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
