"""``vinkit demo``: simulate a sequence along a real trajectory, run the VIO, evaluate, plot."""

from __future__ import annotations

import argparse
from pathlib import Path

DEFAULT_TRAJECTORY = "euroc_V1_01_easy.txt"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo", help="simulate, run the VIO, evaluate and plot (about 15 s)",
        description="Simulate a stereo camera+IMU recording along a real recorded trajectory "
        f"(../shared/data/trajectories/{DEFAULT_TRAJECTORY} unless --trajectory), run the "
        "sliding-window VIO on it from the closed-form (in-motion) initialization, evaluate "
        "against the simulator's ground truth and write traj.txt, plot.png, summary.json.")
    p.add_argument("--out-dir", default="vinkit_demo", help="output folder (default ./vinkit_demo)")
    p.add_argument("--trajectory", help="TUM-like trajectory file to follow")
    p.add_argument("--duration", type=float, default=20.0, help="simulated time [s] (default 20)")
    p.add_argument("--t-offset", type=float, default=20.0,
                   help="start this far into the trajectory [s] (default 20: in motion)")
    p.add_argument("--features", type=int, default=60, help="features per frame (default 60)")
    p.add_argument("--model", default="cpi2", choices=["cpi1", "cpi2", "discrete"])
    p.add_argument("--mono", action="store_true", help="camera 0 only")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json

    from tqdm import tqdm

    from vinkit.cli._common import emit_json, to_jsonable
    from vinkit.datasets import groundtruth_to_tum, shared_dir, write_tum
    from vinkit.errors import VinkitError
    from vinkit.estimation.vio.config import VioConfig
    from vinkit.estimation.vio.pipeline import load_input, run_vio
    from vinkit.eval import associate, ate, path_length
    from vinkit.eval.plot import plot_ate
    from vinkit.sim import SimConfig, simulate_dataset

    traj = args.trajectory
    if traj is None:
        shared = shared_dir()
        if shared is None:
            raise VinkitError("shared data folder not found: pass --trajectory FILE or set VINKIT_SHARED")
        traj = str(shared / "data" / "trajectories" / DEFAULT_TRAJECTORY)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sim = simulate_dataset(
        SimConfig(trajectory=traj, duration=args.duration, t_offset=args.t_offset,
                  n_features=args.features, stereo=not args.mono, seed=args.seed),
        out / "sim")
    inp = load_input(out / "sim", mono=args.mono)
    bar = tqdm(total=len(inp.features.timestamps_ns), disable=args.quiet or None, desc="vio", unit="frame")
    res = run_vio(inp, VioConfig(model=args.model), on_frame=lambda i, n: bar.update(1), init="auto")
    bar.close()
    write_tum(out / "traj.txt", res.trajectory())
    gt = groundtruth_to_tum(sim.ground_truth)
    est, ref = associate(res.trajectory(), gt)
    result = ate(est, ref, "posyaw")
    plot_ate([est], ref, [result], out / "plot.png", labels=["vinkit"],
             title=f"vinkit demo ({Path(traj).name}, {args.model})")
    summary = {"vio": res.summary(), "ate_posyaw": result.to_dict(), "path_length_m": path_length(ref),
               "outputs": {k: str(out / v) for k, v in
                           (("dataset", "sim"), ("trajectory", "traj.txt"), ("plot", "plot.png"),
                            ("summary", "summary.json"))}}
    (out / "summary.json").write_text(json.dumps(to_jsonable(summary), indent=2))
    if args.json:
        emit_json(summary)
        return 0
    v, a = summary["vio"], summary["ate_posyaw"]
    print(f"simulated {args.duration:.0f} s along {Path(traj).name} ({summary['path_length_m']:.1f} m), "
          f"{'mono' if args.mono else 'stereo'}, init {v['init']['method']}")
    print(f"VIO: {v['frames_processed']}/{v['frames_in_input']} frames, real-time factor "
          f"{v['real_time_factor']:.2f}")
    print(f"ATE (posyaw) {a['rmse_m']:.3f} m, {a['rot_rmse_deg']:.2f} deg, scale error "
          f"{a['scale_error_pct']:.2f} %  ->  {out / 'plot.png'}")
    return 0
