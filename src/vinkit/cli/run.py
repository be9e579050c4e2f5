"""``vinkit run DATASET --out traj.txt``: the sliding-window VIO on a recording."""

from __future__ import annotations

import argparse
from pathlib import Path

from vinkit.cli._inputs import add_recording_arguments


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run", help="run the sliding-window VIO and write a TUM trajectory",
        description="Tightly-coupled sliding-window VIO (CPI factors, inverse-depth features, "
        "marginalization) on an EuRoC folder (its mav0/features.csv, else the stereo front end on its "
        "images; stereo unless --mono), a ROS1 .bag or ROS2 bag (with --calib), or a feature-track "
        "CSV such as eqvio_processed_30s.csv. Initializes from the rest interval at the start, or in "
        "motion from the closed-form VI-SfM solution (--init); ground truth in the dataset is never used. "
        "Wrong associations are gated, and the summary's warnings say when the tracks or the IMU do "
        "not fit the estimate.")
    p.add_argument("dataset", nargs="?", help="EuRoC folder, ROS bag (.bag, ROS2 folder) or a tracks CSV file")
    p.add_argument("--out", help="output TUM trajectory (IMU/body frame, absolute s); required unless "
                   "--dump-config")
    p.add_argument("--config", metavar="VIO.yaml",
                   help="estimator file: any VioConfig fields (see --dump-config); the options below "
                   "override it when given")
    p.add_argument("--dump-config", action="store_true",
                   help="print the estimator settings in effect as YAML (every VioConfig field) and exit")
    p.add_argument("--model", choices=["cpi1", "cpi2", "discrete"], help="preintegration model (default cpi2)")
    p.add_argument("--mono", action="store_true", help="use camera 0 only")
    p.add_argument("--init", default="auto", choices=["auto", "static", "dynamic"],
                   help="initialization: static (rest interval at the start), dynamic (closed-form "
                   "solver in motion) or auto (static if at rest, else dynamic; default)")
    p.add_argument("--inertial-window", type=int, help="full-state frames (default 6)")
    p.add_argument("--pose-window", type=int, help="pose-only clones (default 8)")
    p.add_argument("--sigma-px", type=float, help="feature noise [px] (default 1)")
    p.add_argument("--imu-noise-scale", type=float,
                   help="factor on the IMU noise densities (default 1; ~3 suits real MAV data)")
    p.add_argument("--accel-bias", metavar="BX,BY,BZ", type=_vector3,
                   help="known accelerometer bias [m/s^2, IMU frame], e.g. final_bias of a run with "
                   "motion on the same IMU (at rest it is indistinguishable from tilt)")
    p.add_argument("--calibrate", metavar="GROUPS",
                   help="estimate the calibration online as window states, any of: extrinsics (every "
                   "camera's T_BS), time-offset (camera-IMU t_d), intrinsics (focal lengths, principal point, "
                   "distortion; raw pixel residuals), comma separated; the file's values are the "
                   "prior (VioConfig calib_sigma_*). The summary reports the estimate, its sigma and its "
                   "change from the file; a Kalibr camchain.yaml of it is written (--calib-out)")
    p.add_argument("--calib-passes", type=int, metavar="N",
                   help="with --calibrate: run the recording N times, each pass from the calibration the "
                   "previous one ended with (default 1; 2 removes most of what the first seconds' wrong "
                   "calibration leaves in the window's prior, at twice the cost)")
    p.add_argument("--calib-plot", metavar="FILE.png",
                   help="with --calibrate: a figure of how the calibration moved from the file's, frame by frame")
    p.add_argument("--calib-out", metavar="FILE",
                   help="with --calibrate: where the estimated Kalibr camchain.yaml goes (default: next to "
                   "--out, OUT_STEM.camchain.yaml); timeshift_cam_imu is the input's shift plus t_d")
    add_recording_arguments(p)
    p.add_argument("--timing", help="write per-frame timing CSV here")
    p.add_argument("--covariance", metavar="FILE",
                   help="also write each pose's 6x6 marginal covariance ([dtheta, dp], one line per pose of --out; "
                        "costs one more elimination per frame): the input of `vinkit eval --covariance`")
    p.add_argument("--rerun", metavar="FILE.rrd",
                   help="also write a Rerun recording of the poses and landmarks (needs vinkit[viz])")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.add_argument("--direct", action="store_true",
                   help="run the loosely-coupled direct VINS instead (CPI Sec. 5.2/7.2: stereo keyframes, direct "
                   "image alignment, CPI factors in iSAM2, loop closures); needs a stereo EuRoC folder with images")
    p.add_argument("--no-loop-closure", action="store_true", help="with --direct: no loop closures")
    p.set_defaults(func=run)


def _vector3(text: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"expected three comma-separated numbers, got {text!r}")
    return values


def _config(args: argparse.Namespace):
    """The estimator file (if any), then every option given on the command line."""
    from vinkit.estimation.vio.config import VioConfig

    given = {name: value for name, value in (
        ("model", args.model), ("inertial_window", args.inertial_window), ("pose_window", args.pose_window),
        ("sigma_px", args.sigma_px), ("imu_noise_scale", args.imu_noise_scale),
        ("accel_bias", args.accel_bias), ("calibrate", args.calibrate), ("calib_passes", args.calib_passes)) if value is not None}
    if args.rerun:
        given["record_landmarks"] = True
    if args.covariance:
        given["covariance"] = True
    return VioConfig.from_yaml(args.config, **given) if args.config else VioConfig(**given)


def _write_camchain(args: argparse.Namespace, out: Path, calibs: list, calib: dict, shift_s: float) -> Path:
    """The estimated calibration as a Kalibr ``camchain.yaml`` (``--calib-out``, else next to ``out``)."""
    from vinkit.datasets.kalibr import write_camchain
    from vinkit.estimation.vio.pipeline import estimated_calibrations

    path = Path(args.calib_out) if args.calib_out else out.with_name(out.stem + ".camchain.yaml")
    path.parent.mkdir(parents=True, exist_ok=True)
    est = estimated_calibrations(calibs, calib)
    write_camchain(path, est, [shift_s + calib["td_s"]] * len(est))
    return path


def _plot_calibration(path: str, calibs: list, calib: dict) -> Path:
    """``--calib-plot``: the estimate's history against the file (:func:`vinkit.eval.plot.plot_calibration`)."""
    import numpy as np

    from vinkit.eval.plot import plot_calibration

    h = calib["history"]
    intr = h.get("intrinsics")
    file_k = np.array([list(c.intrinsics) + [0.0] * 4 for c in calibs]) if intr is not None else None
    plot_calibration(h["t"], h["T_BS"], np.array([c.T_BS for c in calibs]), path,
                     h["td_s"] if "time-offset" in calib["groups"] else None, intr, file_k)
    return Path(path)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from vinkit.cli._common import finish_run, write_timing_csv
    from vinkit.cli._inputs import recording_options
    from vinkit.datasets import write_pose_covariance, write_tum
    from vinkit.errors import VinkitError
    from vinkit.estimation.vio.pipeline import TIMING_KEYS, load_input, run_vio

    if args.direct:
        from vinkit.cli._direct import run_direct_command

        if args.covariance:
            raise VinkitError("--covariance is written by the sliding-window VIO only, not with --direct")

        return run_direct_command(args)
    if args.rerun:  # fail before the run, not after it
        from vinkit.eval.recording import require_rerun

        require_rerun()
    cfg = _config(args)
    if args.dump_config:
        print(cfg.to_yaml(), end="")
        return 0
    if args.dataset is None or args.out is None:
        raise VinkitError("the DATASET argument and --out are required (unless --dump-config)")
    for name in ("calib_out", "calib_plot"):
        if getattr(args, name) and not cfg.calibration_groups():
            raise VinkitError(f"--{name.replace('_', '-')} needs --calibrate (nothing is estimated otherwise)")
    opts = recording_options(args)
    inp = load_input(args.dataset, mono=args.mono, options=opts)
    passes = cfg.calib_passes if cfg.calibration_groups() else 1
    bar = tqdm(total=passes * len(inp.features.timestamps_ns), disable=args.quiet or None, desc="vio", unit="frame")
    res = run_vio(inp, cfg, on_frame=lambda i, n: bar.update(1), init=args.init)
    bar.close()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    traj = res.trajectory()
    write_tum(out, traj)
    summary = res.summary()
    if args.covariance:
        write_pose_covariance(args.covariance, traj.t, res.cov)
        summary["covariance"] = args.covariance
    summary.update({"out": str(out), "model": cfg.model, "cameras": len(inp.calibs), "config": cfg.to_dict()})
    if args.timing:
        write_timing_csv(args.timing, res.t_ns, res.timing, TIMING_KEYS)
        summary["timing"] = args.timing
    if res.calibration is not None:
        summary["calibration"]["camchain"] = str(_write_camchain(args, out, inp.calibs, res.calibration,
                                                                 opts.time_shift_s))
        if args.calib_plot:
            summary["calibration"]["plot"] = str(_plot_calibration(args.calib_plot, inp.calibs, res.calibration))
    if args.rerun:
        from vinkit.eval.recording import write_rerun

        summary["rerun"] = str(write_rerun(args.rerun, res.t, res.R, res.p, [p_W for _, p_W in res.landmarks]))
    return finish_run(summary, args.json,
                      f"{summary['frames_processed']}/{summary['frames_in_input']} frames, "
                      f"{summary['duration_s']:.1f} s of data in {summary['wall_s']:.1f} s "
                      f"(real-time factor {summary['real_time_factor']:.2f}), trajectory -> {out}")
