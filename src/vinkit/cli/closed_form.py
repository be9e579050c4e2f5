"""``vinkit closed-form``: Martinelli's closed-form VI-SfM on a dataset window, and the papers' Monte Carlo.

* ``vinkit closed-form solve DIR --t0 SEC --duration SEC [--json]``: solve one window of an
  EuRoC-layout folder with ``mav0/features.csv`` (the simulator's layout).
* ``vinkit closed-form mc --protocol fnt|icra --features 1,2,5 --trials N [--json]``: FnT Table 3.2
  / ICRA Sec. VI.B protocols (:mod:`vinkit.studies.closed_form_protocols`) through
  :mod:`vinkit.sim.montecarlo`, with a figure like FnT Fig. 3.1 (:mod:`vinkit.studies.closed_form_mc`).
"""

from __future__ import annotations

import argparse

from vinkit.cli._inputs import add_recording_arguments


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "closed-form",
        help="closed-form VI-SfM (Martinelli): solve a window, or run the papers' Monte Carlo",
        description="Closed-form visual-inertial structure from motion (Martinelli ICRA 2011, FnT "
        "2013): speed and gravity in the IMU frame, roll, pitch and feature positions from a "
        "short window of IMU samples and bearing tracks, with no initial guess.",
    )
    cmds = p.add_subparsers(dest="closed_form_command", metavar="SUBCOMMAND")

    s = cmds.add_parser("solve", help="solve one window of a dataset with feature tracks",
                        description="Solve one window of an EuRoC-layout folder that has "
                        "mav0/features.csv (e.g. written by 'vinkit simulate').")
    s.add_argument("dataset", help="dataset folder (mav0/imu0, mav0/cam0/sensor.yaml, mav0/features.csv)")
    add_recording_arguments(s, topics=False)
    s.add_argument("--t0", required=True, help="window start [s]: from the first IMU sample, or absolute (as in "
                   "the CSV / 1e9) when at least the first timestamp")
    s.add_argument("--duration", type=float, required=True, help="window length [s]")
    s.add_argument("--max-images", type=int, default=None, help="use at most this many frames, evenly spread")
    s.add_argument("--max-features", type=int, default=None, help="use at most this many (longest) tracks")
    s.add_argument("--model", choices=("cpi1", "cpi2", "discrete"), default="cpi1", help="preintegration model")
    s.add_argument("--gyro-bias", action=argparse.BooleanOptionalAction, default=True,
                   help="estimate the gyroscope bias in the refinement (default on: on the real EuRoC IMU it "
                   "takes the median speed error from 100 %% to 28 %% and the tilt error from 2.9 to 1.0 deg, "
                   "scripts/closed_form_results.md; --no-gyro-bias gives the papers' method)")
    s.add_argument("--accel-bias", action="store_true", help="add the accelerometer bias as unknowns")
    s.add_argument("--accel-bias-sigma", type=float, default=None,
                   help="with --accel-bias: zero-mean prior std [m/s^2], estimated in the refinement "
                   "only (short windows; needs --bearing-sigma-deg)")
    s.add_argument("--no-refine", action="store_true", help="return the papers' closed form without refinement")
    s.add_argument("--reject-outliers", action="store_true",
                   help="drop tracks whose bearing error exceeds 3 sigma (needs --bearing-sigma-deg to be absolute)")
    s.add_argument("--bearing-sigma-deg", type=float, default=None,
                   help="bearing noise [deg] (rank tolerance, covariance scale)")
    s.add_argument("--json", action="store_true", help="print JSON")
    s.set_defaults(func=run_solve)

    m = cmds.add_parser("mc", help="Monte Carlo of FnT Table 3.2 / ICRA Sec. VI.B",
                        description="Run the papers' Monte Carlo protocols "
                        "(vinkit.studies.closed_form_protocols) and print the mean errors per number of features.")
    m.add_argument("--protocol", choices=("fnt", "icra"), default="fnt")
    m.add_argument("--features", default="1,2,5", help="comma-separated numbers of features (default 1,2,5)")
    m.add_argument("--trials", type=int, default=100, help="trials per number of features")
    m.add_argument("--seed", type=int, default=0, help="first seed (trials use seed, seed+1, ...)")
    m.add_argument("--workers", type=int, default=2, help="local worker processes")
    m.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://host:port)")
    m.add_argument("--no-refine", action="store_true", help="plain closed form (no bearing refinement)")
    m.add_argument("--images", type=int, default=None,
                   help="images per trial (default: the protocol's, FnT 31 at 10 Hz, ICRA 5 at 5 Hz)")
    m.add_argument("--bound", action="store_true",
                   help="also the Cramer-Rao bound of the same trials (exact IMU and extrinsics: the "
                   "best any estimator can do), as 'cramer_rao_bound' in the JSON")
    m.add_argument("--figure", default=None, help="write the error plot (like FnT Fig. 3.1) to this file")
    m.add_argument("--json", action="store_true", help="print JSON")
    m.set_defaults(func=run_mc)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _solution_dict(sol) -> dict:
    import numpy as np

    out = {
        "v_body": sol.V,
        "gravity_body": sol.G,
        "roll_deg": float(np.degrees(sol.roll)),
        "pitch_deg": float(np.degrees(sol.pitch)),
        "features": sol.features,
        "cost_rad2": sol.cost,
    }
    if sol.bg is not None:
        out["bias_gyro"] = sol.bg
    if sol.ba is not None:
        out["bias_accel"] = sol.ba
    return out


def run_solve(args: argparse.Namespace) -> int:
    import sys
    from decimal import Decimal

    import numpy as np

    from vinkit.cli._common import emit_json, parse_time
    from vinkit.cli._inputs import recording_options
    from vinkit.datasets.inspect import check_imu_holes
    from vinkit.datasets.recording import open_recording
    from vinkit.errors import VinkitError
    from vinkit.init import ClosedFormSolver, InfiniteSolutionsError, roll_pitch_from_rotation
    from vinkit.init.windows import track_window

    data = open_recording(args.dataset, recording_options(args))
    if data.features is None:
        raise VinkitError("no mav0/features.csv: 'solve' needs feature tracks", source=args.dataset)
    if not data.cameras:
        raise VinkitError("no camera folder (mav0/cam0)", source=args.dataset)
    t0_rel, t0_abs = parse_time(args.t0, int(data.imu.t_ns[0]), "--t0")
    t0 = float(data.imu.t[0]) + t0_rel
    win = track_window(data.features, data.t_origin_ns, t0, args.duration, args.max_images, args.max_features)
    check_imu_holes(data.imu, float(win.t_images[0]), float(win.t_images[-1]), data.root / "imu0" / "data.csv")
    sigma = None if args.bearing_sigma_deg is None else np.deg2rad(args.bearing_sigma_deg)
    solver = ClosedFormSolver(
        T_BS=data.cameras[0].calib.T_BS, model=args.model, refine=not args.no_refine,
        estimate_gyro_bias=args.gyro_bias, estimate_accel_bias=args.accel_bias,
        accel_bias_sigma=args.accel_bias_sigma,
        bearing_sigma=sigma, noise=data.imu_noise, reject_outliers=args.reject_outliers,
    )
    report: dict = {
        "options": {"model": args.model, "refine": not args.no_refine, "gyro_bias": args.gyro_bias,
                    "accel_bias": args.accel_bias, "accel_bias_sigma": args.accel_bias_sigma,
                    "reject_outliers": args.reject_outliers, "bearing_sigma_deg": args.bearing_sigma_deg},
        "dataset": str(args.dataset), "t0": float(win.t_images[0] - data.imu.t[0]),
        "t0_abs": str(Decimal(int(data.imu.t_ns[0])) / Decimal(10**9) + Decimal(repr(float(win.t_images[0] - data.imu.t[0])))),
        "t_end": float(win.t_images[-1] - data.imu.t[0]), "n_images": int(win.t_images.size),
        "n_features": int(win.feature_ids.size), "feature_ids": win.feature_ids,
    }
    try:
        res = solver.solve(data.imu.t, data.imu.gyro, data.imu.accel, win.t_images, win.xy)
    except InfiniteSolutionsError as exc:
        report |= {"solvability": "infinite", "explanation": exc.solvability.explanation, "solutions": []}
        if args.json:
            emit_json(report)
        else:
            print(f"infinitely many solutions: {exc.solvability.explanation}")
        return 1
    report |= _solution_dict(res.solutions[0])
    report |= {
        "solvability": res.solvability, "explanation": res.explanation,
        "solutions": [_solution_dict(s) for s in res.solutions],
        "residual_rms_deg": float(np.degrees(res.residual_rms)),
    }
    if res.inliers is not None:
        report["inlier_feature_ids"] = win.feature_ids[res.inliers]
    # Quality gate: the fit against the bearing noise (given, else 1 px of cam0).
    noise = sigma if sigma is not None else 1.0 / float(data.cameras[0].calib.intrinsics[0])
    test = res.chi_square(noise)
    report["quality"] = {"chi2": test.stat, "dof": test.dof, "p_value": test.p_value,
                         "bearing_sigma_deg": float(np.degrees(noise)),
                         "bearing_sigma_from": "--bearing-sigma-deg" if sigma is not None else "1 px of cam0"}
    report["status"] = "ok" if test.passes() else "unreliable"
    gt = data.ground_truth
    if gt is not None and gt.t[0] <= win.t_images[0] <= gt.t[-1]:
        k = int(np.argmin(np.abs(gt.t - win.t_images[0])))
        R = gt.R[k]
        roll, pitch = roll_pitch_from_rotation(R)
        report["ground_truth"] = {
            "t_offset_s": float(gt.t[k] - win.t_images[0]), "v_body": R.T @ gt.v[k],
            "roll_deg": float(np.degrees(roll)), "pitch_deg": float(np.degrees(pitch)), "bias_gyro": gt.bg[k],
        }
    if report["status"] != "ok":
        print(f"vinkit closed-form solve: warning: the solution fails its chi-square test (chi2 {test.stat:.0f} "
              f"for {test.dof} dof, p = {test.p_value:.1e}, bearing noise {np.degrees(noise):.4f} deg from "
              f"{report['quality']['bearing_sigma_from']}): it explains the bearings much worse than their "
              "noise; do not trust it (try another window or --reject-outliers)", file=sys.stderr)
    if args.json:
        emit_json(report)
        return 0
    used = ", ".join(f"{k}={v}" for k, v in report["options"].items() if v not in (None, False))
    print(f"options      {used}")
    print(f"window       {report['t0']:.3f} - {report['t_end']:.3f} s, {report['n_images']} images, "
          f"{report['n_features']} features")
    print(f"solvability  {res.solvability}: {res.explanation}")
    for k, s in enumerate(report["solutions"]):
        v = np.asarray(s["v_body"])
        print(f"solution {k}   v_body [{v[0]:+.4f} {v[1]:+.4f} {v[2]:+.4f}] m/s  |v| {np.linalg.norm(v):.4f}  "
              f"roll {s['roll_deg']:+.3f} deg  pitch {s['pitch_deg']:+.3f} deg")
    if res.bias_gyro is not None:
        print(f"bias_gyro    {np.array2string(res.bias_gyro, precision=5)} rad/s")
    print(f"residual     {report['residual_rms_deg']:.4f} deg RMS; chi2 {test.stat:.0f} for {test.dof} dof "
          f"(p = {test.p_value:.2g}): {report['status']}")
    if "ground_truth" in report:
        g = report["ground_truth"]
        print(f"truth        |v| {np.linalg.norm(g['v_body']):.4f} m/s  roll {g['roll_deg']:+.3f}  pitch {g['pitch_deg']:+.3f} deg")
    return 0


def run_mc(args: argparse.Namespace) -> int:
    from functools import partial

    from vinkit.cli._common import emit_json
    from vinkit.errors import VinkitError
    from vinkit.sim.montecarlo import run_trials
    from vinkit.studies.closed_form_mc import bound_means, mc_figure, mc_results
    from vinkit.studies.closed_form_protocols import run_trial

    try:
        counts = [int(v) for v in args.features.split(",")]
    except ValueError:
        raise VinkitError(f"--features expects comma-separated integers, got {args.features!r}") from None
    if not counts or min(counts) < 1:
        raise VinkitError(f"--features must list numbers >= 1, got {args.features!r}")
    if args.trials < 1:
        raise VinkitError(f"--trials must be >= 1, got {args.trials}")
    if args.images is not None and args.images < 2:
        raise VinkitError(f"--images must be >= 2, got {args.images}")
    grid = {"protocol": [args.protocol], "n_features": counts}
    seeds = range(args.seed, args.seed + args.trials)
    common = {"seeds": seeds, "workers": args.workers, "scheduler": args.scheduler, "progress": not args.json}
    result = run_trials(partial(run_trial, refine=not args.no_refine, n_images=args.images), params=grid, **common)
    doc = mc_results(result.table, counts)
    if args.bound:
        from vinkit.studies.closed_form_bounds import protocol_bound

        bound = run_trials(partial(protocol_bound, n_images=args.images), params=grid, **common)
        doc["cramer_rao_bound"] = bound_means(bound.table, counts)
    if args.figure:
        mc_figure(result.table, counts, args.figure)
    if args.json:
        emit_json(doc)
        return 0
    print(f"protocol {args.protocol}, {args.trials} trials per row, seeds {args.seed}..{args.seed + args.trials - 1}"
          f", {'refined' if not args.no_refine else 'plain closed form'}")
    print(f"{'N_f':>4} {'E_v [m/s]':>10} {'E_scale %':>10} {'E_roll deg':>11} {'E_pitch deg':>12} {'failed':>7}")
    for nf, e in doc["results"].items():
        def f(x, w, p):
            return f"{x:>{w}.{p}f}" if x is not None else f"{'-':>{w}}"
        print(f"{nf:>4} {f(e['E_v'], 10, 4)} {f(e['E_scale_pct'], 10, 3)} {f(e['E_roll_deg'], 11, 4)} "
              f"{f(e['E_pitch_deg'], 12, 4)} {e['failed']:>7}")
        if "cramer_rao_bound" in doc:
            b = doc["cramer_rao_bound"][nf]
            print(f"{'CRB':>4} {f(b['E_v'], 10, 4)} {f(b['E_scale_pct'], 10, 3)} {f(b['E_roll_deg'], 11, 4)} "
                  f"{f(b['E_pitch_deg'], 12, 4)} {b['unobservable']:>7}  (bound; last column: unobservable)")
    return 0
