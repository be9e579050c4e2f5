"""The VIO's cost per frame against an earlier commit's, on the same recording, in one run.

Issue 19's cost check is "within 1.5x of what the real-time issue reaches": the cost of the code
that closed issue 13 (546eccb, 16.6-16.9 ms/frame on udel_gore in its closing note), not of today's
code with a feature switched off. Machine speed drifts by up to 2x from day to day here, so the
two are timed back to back on one recording:

1. the recording is simulated once with the current code (udel_gore, 169.8 s from 2.1 s, 10 Hz
   stereo, 200 Hz IMU, EuRoC noise, 250 features per camera, 1 px: issue 13's settings) and
   written as an EuRoC folder, which every version reads;
2. ``--ref`` is checked out in a temporary ``git worktree``; each run is a subprocess of this
   interpreter with that tree's ``src`` first on ``PYTHONPATH`` (both trees use this
   environment's packages), one compute thread, default ``VioConfig``, its own start;
3. after a warm-up run of each tree (numba compiles into the tree), the runs alternate ref, head,
   head, ref, ... ``--pairs`` times; printed: each run's wall ms/frame and the ratio head/ref of
   the means and of each adjacent pair.

    .venv/bin/python benchmarks/vio_commit_bench.py [--ref 546eccb] [--duration 169.8] [--pairs 2] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ISSUE13_COMMIT = "546eccb"  # "results: issue-13 benchmark on an idle machine (udel_gore 16.6-16.9 ms/frame ...)"

# Runs inside each tree: only API that both versions have (load_input, run_vio, VioConfig).
_RUN = """
import json, sys, time
from vinkit.threads import limit_threads
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.pipeline import load_input, run_vio
limit_threads(1)
inp = load_input(sys.argv[1])
tic = time.perf_counter()
res = run_vio(inp, VioConfig())
wall = time.perf_counter() - tic
print(json.dumps({"frames": len(res.t), "ms_per_frame": 1e3 * wall / len(res.t)}))
"""


def _simulate(out: Path, duration: float, features: int, seed: int) -> Path:
    from vinkit.datasets import shared_dir
    from vinkit.sim import SimConfig, simulate_dataset
    from vinkit.sim.dataset import write_dataset

    data = simulate_dataset(SimConfig(trajectory=str(shared_dir() / "data" / "trajectories" / "udel_gore.txt"),
                                      t_offset=2.1, duration=duration, imu_rate=200.0, cam_rate=10.0, noise="euroc",
                                      n_features=features, pixel_noise=1.0, seed=seed))
    write_dataset(data, out)
    return out


def _run(tree: Path, recording: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    out = subprocess.run([sys.executable, "-c", _RUN, str(recording)], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"run in {tree} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", default=ISSUE13_COMMIT, help="commit to compare with (default: issue 13's final)")
    ap.add_argument("--duration", type=float, default=169.8)
    ap.add_argument("--features", type=int, default=250)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--pairs", type=int, default=2)
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="vinkit_commit_bench_") as tmp:
        tmp = Path(tmp)
        ref_tree = tmp / "ref"
        made = subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(ref_tree), args.ref],
                              capture_output=True, text=True)
        if made.returncode != 0:
            raise SystemExit(f"--ref {args.ref}: cannot check it out in {ROOT} ({made.stderr.strip()}); "
                             "a full clone of the repository is needed")
        try:
            rec = _simulate(tmp / "rec", args.duration, args.features, args.seed)
            short = _simulate(tmp / "warm", 5.0, args.features, args.seed)
            trees = {"ref": ref_tree, "head": ROOT}
            for tree in trees.values():
                _run(tree, short)  # compiles the tree's kernels
            order = [name for _ in range(args.pairs) for name in ("ref", "head", "head", "ref")][:2 * args.pairs]
            runs = []
            for name in order:
                r = _run(trees[name], rec)
                runs.append({"tree": name, **r})
                print(f"{name:4s} {r['ms_per_frame']:.2f} ms/frame ({r['frames']} frames)", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(ref_tree)], check=False)
    mean = {n: sum(r["ms_per_frame"] for r in runs if r["tree"] == n) / order.count(n) for n in ("ref", "head")}
    pairs = []
    for a, b in zip(runs[::2], runs[1::2], strict=True):  # each adjacent pair holds one run of each tree
        ms = {a["tree"]: a["ms_per_frame"], b["tree"]: b["ms_per_frame"]}
        pairs.append(ms["head"] / ms["ref"])
    ratio = mean["head"] / mean["ref"]
    print(f"{args.ref}: {mean['ref']:.2f} ms/frame, HEAD: {mean['head']:.2f} ms/frame, ratio {ratio:.2f} "
          f"(pairs {', '.join(f'{p:.2f}' for p in pairs)}; issue 19 asks <= 1.5)")
    if args.json:
        Path(args.json).write_text(json.dumps({"ref": args.ref, "runs": runs, "mean_ms": mean, "ratio": ratio,
                                               "pair_ratios": pairs}, indent=1))


if __name__ == "__main__":
    main()
