"""vinkit's VIO next to the OpenVINS figures of issue 19, on the issue's simulated settings.

Each row: ``vinkit simulate`` along the real path (10 Hz camera, 200 Hz IMU, EuRoC VI-Sensor noise
with bias random walks, 250 features per camera, 1 px; ``--seed S``), then ``vinkit run`` with its
own initialization (no ground truth) and ``vinkit eval --align posyaw`` against the simulator's
ground truth (:func:`vio_diagnosis.trial`, variant ``default``). Paths: udel_gore (169.8 s from
2.1 s), euroc_V1_01_easy (134.1 s from 10.3 s), tum_corridor1_512_16_okvis (hand-held, fast turns
on the spot; ``--corridor-s`` seconds); stereo and mono; ``--seeds`` seeds (>= 3).

    .venv/bin/python scripts/vio_peers.py [--seeds 3] [--workers 2] [--paths ...] [--json out.json]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from vio_diagnosis import trial

#: Issue 19: (path, mode, seed) -> (OpenVINS own simulator ATE m, rot deg, ms/frame;
#: OpenVINS fed vinkit's recording ATE m, rot deg).
OPENVINS = {
    ("udel_gore", "stereo", 0): (0.024, 0.14, 16, 0.051, 0.09),
    ("udel_gore", "stereo", 1): (0.027, 0.15, 14, 0.047, 0.10),
    ("euroc_V1_01_easy", "stereo", 0): (0.0107, 0.15, 13, 0.016, 0.14),
    ("euroc_V1_01_easy", "stereo", 1): (0.0106, 0.12, 15, 0.0093, 0.08),
    ("euroc_V1_01_easy", "mono", 0): (0.024, 0.18, 11, 0.026, 0.24),
    ("euroc_V1_01_easy", "mono", 1): (0.027, 0.36, 8, 0.017, 0.13),
}
PATHS = ("udel_gore", "euroc_V1_01_easy", "tum_corridor1_512_16_okvis")


def _run(seed: int, path: str, mono: bool, duration: float | None, features: int, config: str = "") -> dict:
    return trial(seed, path, duration, mono, "default", features, config=config)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", nargs="+", default=list(PATHS), choices=PATHS)
    ap.add_argument("--modes", nargs="+", default=["stereo", "mono"], choices=["stereo", "mono"])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--features", type=int, default=250)
    ap.add_argument("--corridor-s", type=float, default=120.0, help="seconds of the corridor path (default 120)")
    ap.add_argument("--config", default="", help="VioConfig fields, e.g. slam_landmarks=0 (default: the defaults)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", help="write the rows here")
    args = ap.parse_args()
    from vinkit.sim.montecarlo import run_trials

    params = [{"path": p, "mono": m == "mono", "features": args.features, "config": args.config,
               "duration": args.corridor_s if p.startswith("tum") else None}
              for p in args.paths for m in args.modes]
    tic = time.perf_counter()
    table = run_trials(_run, params, seeds=args.seeds, workers=args.workers).table
    if args.json:
        table.to_json(args.json, orient="records", indent=1)
    print(f"{len(table)} runs in {time.perf_counter() - tic:.0f} s; ATE after position+yaw alignment"
          + (f"; {args.config}" if args.config else ""))
    print(f"{'path':<28}{'mode':<7}{'seed':>4}  {'OpenVINS own':>20}  {'OpenVINS same data':>18}  "
          f"{'vinkit':>24}  {'ratio':>5}")
    rows = []
    for _, r in table.sort_values(["path", "mono", "seed"]).iterrows():
        mode = "mono" if r["mono"] else "stereo"
        peer = OPENVINS.get((r["path"], mode, int(r["seed"])))
        own = f"{peer[0]:.4f} m/{peer[1]:.2f}°, {peer[2]} ms" if peer else "-"
        same = f"{peer[3]:.4f} m/{peer[4]:.2f}°" if peer else "-"
        if isinstance(r.get("error"), str):
            ours, ratio = f"FAILED: {r['error'][:40]}", "-"
        else:
            ours = f"{r['ate_m']:.4f} m/{r['rot_deg']:.2f}°, {r['ms_per_frame']:.0f} ms"
            ratio = f"{r['ate_m'] / peer[3]:.2f}" if peer else "-"
        print(f"{r['path']:<28}{mode:<7}{int(r['seed']):>4}  {own:>20}  {same:>18}  {ours:>24}  {ratio:>5}")
        rows.append((r["path"], mode, r.get("ate_m"), peer))
    for path in dict.fromkeys(p for p, *_ in rows):
        for mode in ("stereo", "mono"):
            sel = [(a, peer) for p, m, a, peer in rows if p == path and m == mode and a == a and a is not None]
            if sel:
                print(f"{path} {mode}: mean ATE {np.mean([a for a, _ in sel]):.4f} m over {len(sel)} seeds"
                      + ("; rows with an OpenVINS figure: vinkit/OpenVINS(same data) "
                         + ", ".join(f"{a / peer[3]:.2f}" for a, peer in sel if peer) if any(pe for _, pe in sel) else ""))


if __name__ == "__main__":
    main()
