"""Direct VINS speed (issue 15 benchmark).

1. Alignment time per frame against a keyframe for pyramid settings (levels, finest level aligned)
   on rendered EuRoC-resolution pairs (motions up to 3 deg / 5 cm, an IMU-like initial guess), with
   the pixels used at the finest level and the keyframe (SGBM) time.
2. iSAM2 update time vs number of keyframes, and the real-time factor, from one
   :func:`~vinkit.estimation.direct.pipeline.run_direct` over a rendered recording (default: 60 s of
   the V1_01 path in its room, rendered into a temporary folder unless ``--dataset`` names one).

Usage: ``.venv/bin/python benchmarks/direct_bench.py [--dataset DIR] [--model cpi2] [--pairs 10]``
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "vision"))
from _direct_scene import make_renderer, models, stereo_images  # noqa: E402

from vinkit.estimation.direct.pipeline import DirectConfig, load_direct_input, run_direct  # noqa: E402
from vinkit.geometry import Exp, T_inv, make_T  # noqa: E402
from vinkit.vision.direct import (  # noqa: E402
    AlignConfig,
    DepthConfig,
    QueryFrame,
    StereoRig,
    align,
    make_keyframe,
)
from vinkit.vision.direct.alignment import _evaluate, _evaluate_numpy  # noqa: E402


def alignment_table(n_pairs: int) -> None:
    renderer = make_renderer(full=True)
    rig = StereoRig(*models(renderer))
    rng = np.random.default_rng(0)
    pairs = []
    for _ in range(n_pairs):
        yaw = rng.uniform(-np.pi, np.pi)
        R_WB = Exp(np.array([0.0, 0.0, yaw])) @ np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]).T
        p_WB = np.array([rng.uniform(0, 2), rng.uniform(0, 1), 1.2])
        R2, p2 = R_WB @ Exp(rng.normal(0, np.radians(3) / np.sqrt(3), 3)), p_WB + rng.normal(0, 0.05 / np.sqrt(3), 3)
        L, R = stereo_images(renderer, R_WB, p_WB, rng)
        Q, _ = stereo_images(renderer, R2, p2, rng)
        T = T_inv(make_T(R_WB, p_WB) @ rig.T_BR) @ make_T(R2, p2) @ rig.T_BR
        pairs.append((rig.rectify(L, R), rig.rectify(Q)[0], T))
    (L, R), Q, T = pairs[0]
    kf0, q0 = make_keyframe(L, R, rig.intrinsics, rig.baseline, DepthConfig()), QueryFrame(Q, 4)
    align(kf0, q0, T[:3, :3], T[:3, 3])  # warm-up: loads (or compiles) the numba kernel
    for name, fn in (("compiled kernel", _evaluate), ("numpy reference", _evaluate_numpy)):
        t0 = time.perf_counter()
        for _ in range(50):
            fn(kf0.levels[0], q0.levels[0], T[:3, :3], T[:3, 3], AlignConfig(), True)
        print(f"one evaluation of eq. 112-121 at level 0 ({len(kf0.levels[0].points)} px), {name}: "
              f"{1000 * (time.perf_counter() - t0) / 50:.2f} ms")
    print("alignment per frame (752x480 EuRoC rig, rendered, IMU-like initial guess 0.5 deg / 1 cm)")
    print(f"{'levels':>6} {'finest':>6} {'pixels':>7} {'keyframe ms':>11} {'align ms':>9} {'iters':>6} {'rot err deg':>11} "
          f"{'trans err mm':>12}")
    for levels, finest in ((3, 0), (4, 0), (4, 1), (5, 1), (4, 2)):
        dcfg = DepthConfig(levels=levels, first_level=finest)
        acfg = AlignConfig(finest_level=finest, rotation_first=False, step_tol=1e-5, max_iterations=15)
        tk, ta, it, npx, er, et = [], [], [], [], [], []
        for (L, R), Q, T in pairs:
            t0 = time.perf_counter()
            kf = make_keyframe(L, R, rig.intrinsics, rig.baseline, dcfg)
            t1 = time.perf_counter()
            q = QueryFrame(Q, levels)
            R0 = T[:3, :3] @ Exp(rng.normal(0, np.radians(0.5) / np.sqrt(3), 3))
            a = align(kf, q, R0, T[:3, 3] + rng.normal(0, 0.01 / np.sqrt(3), 3), acfg)
            t2 = time.perf_counter()
            tk.append(t1 - t0)
            ta.append(t2 - t1)
            it.append(a.iterations)
            npx.append(a.n_pixels)
            er.append(np.degrees(np.arccos(np.clip((np.trace(T[:3, :3].T @ a.R_KQ) - 1) / 2, -1, 1))))
            et.append(1000 * np.linalg.norm(a.p_KQ - T[:3, 3]))
        print(f"{levels:>6} {finest:>6} {np.mean(npx):>7.0f} {1000 * np.mean(tk):>11.1f} {1000 * np.mean(ta):>9.1f} "
              f"{np.mean(it):>6.1f} {np.median(er):>11.4f} {np.median(et):>12.2f}")


def pipeline_table(dataset: Path | None, model: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        if dataset is None:
            from vinkit.render.sequence import RenderConfig, render_dataset

            dataset = Path(tmp) / "v101_60s"
            t0 = time.perf_counter()
            render_dataset(RenderConfig(trajectory="euroc_V1_01_easy", duration=60.0), dataset)
            print(f"rendered 60 s of V1_01 in {time.perf_counter() - t0:.0f} s")
        inp = load_direct_input(dataset)
        cfg = DirectConfig(model=model, init="groundtruth")
        res = run_direct(inp, cfg)
    s = res.summary()
    kf = np.asarray(res.keyframes)
    n_kf = np.searchsorted(np.sort(kf), np.arange(1, len(res.isam2_update_s) + 1), side="right")
    print(f"\n{dataset}: {s['frames_processed']} frames ({cfg.frame_stride}x stride), {s['keyframes']} keyframes, "
          f"loop closures {s['loop_closures']['accepted']} accepted / {s['loop_closures']['rejected']} rejected")
    print(f"real-time factor {s['real_time_factor']:.2f} ({s['duration_s']:.1f} s of data in {s['wall_s']:.1f} s)")
    print("time split [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in s["time_split_s"].items()))
    print("iSAM2 update time vs keyframes so far")
    print(f"{'keyframes':>9} {'frames':>7} {'median ms':>9} {'max ms':>7}")
    for lo in range(1, int(n_kf.max()) + 1, max(1, int(n_kf.max()) // 6)):
        m = (n_kf >= lo) & (n_kf < lo + max(1, int(n_kf.max()) // 6))
        if m.any():
            print(f"{lo:>9} {m.sum():>7} {1000 * np.median(res.isam2_update_s[m]):>9.1f} "
                  f"{1000 * res.isam2_update_s[m].max():>7.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", type=Path, help="rendered (or real) stereo EuRoC folder with ground truth")
    ap.add_argument("--model", default="cpi2", choices=["cpi1", "cpi2", "discrete"])
    ap.add_argument("--pairs", type=int, default=10)
    args = ap.parse_args()
    alignment_table(args.pairs)
    pipeline_table(args.dataset, args.model)


if __name__ == "__main__":
    main()
