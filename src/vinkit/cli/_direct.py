"""``vinkit run DATASET --direct``: the loosely-coupled direct VINS (CPI Sec. 5.2, 7.2) on a stereo
EuRoC-layout folder; the same outputs as the sliding-window VIO (TUM trajectory, summary, timing
CSV, Rerun recording)."""

from __future__ import annotations

import argparse
from pathlib import Path

#: ``vinkit run`` options of the sliding-window VIO that mean nothing to the direct VINS.
_VIO_ONLY = ("config", "mono", "inertial_window", "pose_window", "sigma_px", "calibrate", "calib_out")


def run_direct_command(args: argparse.Namespace) -> int:
    """Run the direct VINS for ``vinkit run --direct`` (``args`` of :mod:`vinkit.cli.run`)."""
    import numpy as np
    from tqdm import tqdm

    from vinkit.cli._common import finish_run, write_timing_csv
    from vinkit.cli._inputs import recording_options
    from vinkit.datasets import write_tum
    from vinkit.errors import VinkitError
    from vinkit.estimation.direct.pipeline import (
        TIMING_KEYS,
        DirectConfig,
        load_direct_input,
        run_direct,
    )

    given = [f"--{name.replace('_', '-')}" for name in _VIO_ONLY if getattr(args, name, None) not in (None, False)]
    if given:
        raise VinkitError(f"{', '.join(given)}: not an option of the direct VINS (--direct)")
    if args.init == "dynamic":
        raise VinkitError("--init dynamic: the direct VINS starts at rest (static) or from the recording's ground "
                          "truth (auto falls back to it)")
    if args.rerun:
        from vinkit.eval.recording import require_rerun

        require_rerun()
    if args.dataset is None or args.out is None:
        raise VinkitError("the DATASET argument and --out are required")
    cfg = DirectConfig(model=args.model or "cpi2", loop_closure=not args.no_loop_closure,
                       imu_noise_scale=args.imu_noise_scale or 1.0, init=args.init,
                       accel_bias=None if args.accel_bias is None else tuple(float(b) for b in args.accel_bias))
    inp = load_direct_input(args.dataset, recording_options(args))
    bar = tqdm(total=len(inp.t_ns[::cfg.frame_stride]), disable=args.quiet or None, desc="direct", unit="frame")
    res = run_direct(inp, cfg, on_frame=lambda i, n: bar.update(1))
    bar.close()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_tum(out, res.trajectory())
    summary = res.summary()
    summary.update({"out": str(out), "model": cfg.model, "system": "direct"})
    if args.timing:
        write_timing_csv(args.timing, res.t_ns, res.timing, TIMING_KEYS)
        summary["timing"] = args.timing
    if args.rerun:
        from vinkit.eval.recording import write_rerun

        summary["rerun"] = str(write_rerun(args.rerun, res.t_ns * 1e-9, res.R, res.p, name="vinkit-direct",
                                           keyframes=res.p[np.asarray(res.keyframes, dtype=int)],
                                           edges=res.graph_edges()))
    lc = summary["loop_closures"]
    return finish_run(summary, args.json,
                      f"{summary['frames_processed']} frames ({summary['keyframes']} keyframes, {lc['accepted']} "
                      f"loop closures accepted, {lc['rejected']} rejected), {summary['duration_s']:.1f} s of data in "
                      f"{summary['wall_s']:.1f} s (real-time factor {summary['real_time_factor']:.2f}), trajectory "
                      f"-> {out}")
