"""``vinkit simulate``: write a simulated EuRoC-layout recording, or run a Monte Carlo of them.

Options left out take the values of ``--config FILE`` (a ``sim.yaml`` of an earlier run) or of
:class:`vinkit.sim.SimConfig`.
"""

from __future__ import annotations

import argparse

_TRAJ_HELP = ("a TUM-like pose file (t tx ty tz qx qy qz qw) or random-icra, random-fnt, circle, "
              "figure-eight, constant-velocity, constant-acceleration")

#: CLI option -> SimConfig field.
_FIELDS = {
    "trajectory": "trajectory", "duration": "duration", "t_offset": "t_offset", "imu_rate": "imu_rate",
    "cam_rate": "cam_rate", "noise": "noise", "seed": "seed", "stereo": "stereo",
    "features": "n_features", "track_length": "max_track_length", "track_loss": "track_loss_rate", "pixel_noise": "pixel_noise",
    "angular_noise": "angular_noise_deg", "outlier_rate": "outlier_rate", "landmarks": "landmarks",
    "n_landmarks": "n_landmarks", "cameras": "cameras", "extrinsic_error": "extrinsic_error", "gravity": "gravity",
    "random_walk": "random_walk", "calib_error": "calib_error",
}


#: ``vinkit.sim.calib_error.CALIB_ERROR_GRAMMAR``, spelled out so that ``--help`` does not import the
#: simulator (a test keeps the two equal).
CALIB_ERROR_GRAMMAR = (
    "comma-separated KEY=VALUE items, any subset of: rot=ANGLE (deg, rad or mrad), "
    "trans=LENGTH (m, cm or mm), focal=FRACTION (1% or 0.01: focal lengths scaled by 1 +/- it), "
    "center=PIXELS (px: principal point shift), td=TIME (s, ms or us, may be negative: "
    "t_true = t_written + td); e.g. 'rot=2deg,trans=3cm,focal=1%,td=8ms'")


def calib_error_help() -> str:
    """``--calib-error``'s help, shared by ``vinkit simulate`` and ``vinkit render``."""
    return ("generate the data with the true calibration but write a perturbed one (sensor.yaml, and "
            "camera timestamps t_written = t_true - td), drawn from --seed; the truth goes to "
            "mav0/calib_truth.yaml and mav0/camchain_truth.yaml. SPEC: " + CALIB_ERROR_GRAMMAR.replace("%", "%%"))


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate", help="simulate IMU + camera features along a trajectory (EuRoC layout)",
        description="Simulate a visual-inertial recording: exact IMU from a C2 spline through a real "
        "path (or the papers' random protocols / analytic paths), noisy feature tracks of EuRoC "
        "cameras, written as DIR/mav0/... with features.csv, landmarks.csv and sim.yaml. With "
        "--trials N, run N seeded simulations (locally or on Dask) and write results.csv and "
        "summary.json instead.")
    p.add_argument("--trajectory", help=_TRAJ_HELP)
    p.add_argument("--config", help="sim.yaml of an earlier run: its parameters are the defaults")
    p.add_argument("--duration", type=float, help="simulated time [s]")
    p.add_argument("--t-offset", type=float, help="skip this much of a trajectory file [s]")
    p.add_argument("--imu-rate", type=float, help="IMU rate [Hz]")
    p.add_argument("--cam-rate", type=float, help="camera rate [Hz]")
    p.add_argument("--noise", help="IMU noise preset: euroc, xsens or none")
    p.add_argument("--random-walk", action=argparse.BooleanOptionalAction, default=None,
                   help="bias random walk (default on)")
    p.add_argument("--gravity", type=float, help="gravity magnitude [m/s^2]")
    p.add_argument("--seed", type=int, help="root random seed")
    p.add_argument("--cameras", help="camera rig: euroc (VI-Sensor cam0/cam1), fisheye (equidistant 512x512 "
                   "cam0/cam1) or body (camera = IMU frame)")
    p.add_argument("--stereo", action=argparse.BooleanOptionalAction, default=None,
                   help="EuRoC cam0 + cam1 (default) or cam0 only (--no-stereo)")
    p.add_argument("--features", type=int, help="features per frame")
    p.add_argument("--track-length", type=int, help="maximum track length [frames]")
    p.add_argument("--track-loss", type=float, help="per-frame probability that a track is lost")
    p.add_argument("--pixel-noise", type=float, help="pixel noise std [px]")
    p.add_argument("--angular-noise", type=float, help="bearing noise std [deg] (instead of pixels)")
    p.add_argument("--outlier-rate", type=float, help="fraction of wrong associations")
    p.add_argument("--landmarks", help="landmark layout: walls, box or frustum")
    p.add_argument("--n-landmarks", type=int, help="landmarks of the walls/box layouts")
    p.add_argument("--extrinsic-error", action=argparse.BooleanOptionalAction, default=None,
                   help="simulate the FnT Sec. 3.3.2 camera-IMU calibration error")
    p.add_argument("--calib-error", metavar="SPEC", help=calib_error_help())
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--trials", type=int, help="run a Monte Carlo of this many seeds instead")
    p.add_argument("--workers", type=int, default=2, help="local processes for --trials")
    p.add_argument("--scheduler", help="Dask scheduler address (tcp://host:port) for --trials")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def _config(args: argparse.Namespace):
    from vinkit.sim import SimConfig

    base = SimConfig.from_yaml(args.config).to_dict() if args.config else SimConfig().to_dict()
    for option, field in _FIELDS.items():
        value = getattr(args, option)
        if value is not None:
            base[field] = value
    if args.angular_noise is not None and args.pixel_noise is None:
        base["pixel_noise"] = None
    return SimConfig.from_dict(base)


def run(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from vinkit.cli._common import emit_json
    from vinkit.errors import VinkitError

    config = _config(args)
    out = Path(args.out)
    start = time.perf_counter()
    if args.trials is not None:
        from vinkit.sim.montecarlo import run_trials, simulation_trial

        if args.trials < 1:
            raise VinkitError(f"expected a positive number of trials, got {args.trials}", source="--trials")
        params = config.to_dict()
        seed = params.pop("seed")
        result = run_trials(simulation_trial, [params], seeds=range(seed, seed + args.trials),
                            workers=args.workers, scheduler=args.scheduler, progress=not args.json)
        out.mkdir(parents=True, exist_ok=True)
        result.table.to_csv(out / "results.csv", index=False)
        (out / "summary.json").write_text(result.to_json(include_trials=False))
        report = {"out": str(out), "trials": args.trials, "failed": len(result.failures),
                  "wall_s": time.perf_counter() - start,
                  "summary": result.summary().to_dict(orient="records")}
        if args.json:
            emit_json(report)
        else:
            print(result.summary().to_string(index=False))
            print(f"{args.trials} trials ({report['failed']} failed) in {report['wall_s']:.1f} s -> {out}")
        return 0

    from vinkit.sim import simulate_dataset

    data = simulate_dataset(config, out)
    wall = time.perf_counter() - start
    report = {"out": str(out / "mav0"), "duration_s": data.trajectory.duration,
              "imu_samples": len(data.imu), "observations": len(data.tracks),
              "features": len(data.landmarks), "outliers": int(data.outliers.sum()),
              "wall_s": wall, "config": config.to_dict()}
    if args.json:
        emit_json(report)
    else:
        print(f"simulated {report['duration_s']:.2f} s: {report['imu_samples']} IMU samples, "
              f"{report['observations']} observations of {report['features']} features "
              f"in {wall:.2f} s -> {report['out']}")
    return 0
