"""``vinkit ekf``: the EKF experiments of ICRA 2011 Sec. VI.C and FnT 2013 Sec. 3.4.

* ``vinkit ekf compare --protocol icra|fnt [--trials N] [--seed S] [--json] [--plot out.png]``:
  full-state EKF vs EKF on the observable modes (ICRA Fig. 5-6), drift slopes of the errors, and
  (``--init prior``) the same slopes of the posterior Cramer-Rao bound (``cramer_rao_bound``).
* ``vinkit ekf init-study --scale-error 0.1,0.2 --attitude-error 1,4 [--trials N] [--json]
  [--plot out.png]``: closed-form vs perturbed initialization of the biased full EKF (FnT Fig. 3.2).
"""

from __future__ import annotations

import argparse
import sys

from vinkit.errors import VinkitError


def _float_list(text: str, name: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise VinkitError(f"expected comma-separated numbers, got {text!r}", source=name) from None
    if not values or any(not (v >= 0.0 and v < 1e6) for v in values):
        raise VinkitError(f"expected non-negative finite numbers, got {text!r}", source=name)
    return values


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _compare(args: argparse.Namespace) -> int:
    import warnings

    from vinkit.cli._common import emit_json
    from vinkit.estimation.ekf import EkfInputWarning
    from vinkit.studies.ekf_studies import compare

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EkfInputWarning)  # counted in the summary instead
        summary, runs, info = compare(args.protocol, args.trials, args.seed, args.duration, args.init,
                                      quiet=args.json or args.quiet)
    if args.plot:
        from vinkit.studies.ekf_plots import plot_compare

        plot_compare(runs, args.plot)
    if args.json:
        emit_json(summary)
        return 0
    print(f"ekf compare, protocol {args.protocol}, {info['trials']} trials "
          f"(closed form failed in {info['closed_form_failed']}), start: {args.init}")
    print(f"{'filter':<16}{'|F| slope m/s':>15}{'final |F| err m':>17}{'|V| slope m/s^2':>17}"
          f"{'roll/pitch deg/s':>18}{'mean NEES':>11}{'stopped':>9}")
    for name in ("observable_ekf", "full_ekf"):
        s, i = summary[name], info[name]
        print(f"{name:<16}{s['dist_err_slope_m_per_s']:>15.4g}{s['final_dist_err_m']:>17.4g}"
              f"{i['speed_err_slope_m_per_s']:>17.4g}{s['roll_pitch_err_slope_deg_per_s']:>18.4g}"
              f"{i['mean_nees']:>11.3g}{i['stopped']:>9d}")
    if "cramer_rao_bound" in summary:
        b = summary["cramer_rao_bound"]
        print(f"{'Cramer-Rao bound':<16}{b['dist_err_slope_m_per_s']:>15.4g}{b['final_dist_err_m']:>17.4g}"
              f"{b['speed_err_slope_m_per_s']:>17.4g}{b['roll_pitch_err_slope_deg_per_s']:>18.4g}")
    if args.plot:
        print(f"figure: {args.plot}")
    return 0


def _init_study(args: argparse.Namespace) -> int:
    import warnings

    from vinkit.cli._common import emit_json
    from vinkit.estimation.ekf import EkfInputWarning
    from vinkit.studies.ekf_studies import CONVERGED_REL, DIVERGED_REL, init_study

    scales = _float_list(args.scale_error, "--scale-error")
    attitudes = _float_list(args.attitude_error, "--attitude-error")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EkfInputWarning)
        summary, runs, info = init_study(scales, attitudes, args.trials, args.seed, args.duration,
                                         args.window, quiet=args.json or args.quiet)
    if args.plot:
        from vinkit.studies.ekf_plots import plot_init_study

        plot_init_study(runs, summary, args.plot)
    if args.json:
        emit_json(summary)
        return 0
    cf = summary["closed_form_initial_error"]
    print(f"ekf init-study (FnT Sec. 3.4), {info['trials']} trials, {args.duration:g} s each "
          f"(closed form failed in {info['closed_form_failed']})")
    print(f"e = position error / distance to feature 1; diverged: stopped or e(end) > {DIVERGED_REL}; "
          f"converged: e(end) < {CONVERGED_REL}")
    print(f"closed-form start ({args.window or 7} images): no usable start in {info['closed_form_failed']} "
          f"trials; scale error median {info['closed_form_scale_pct_median']:.3g} %, max "
          f"{cf['scale_pct_max']:.3g} %; attitude error median {info['closed_form_attitude_deg_median']:.3g} deg, "
          f"max {cf['attitude_deg_max']:.3g} deg; converged in "
          f"{100 * summary['cases'][0]['converged_fraction_closed_form']:.0f} % "
          f"(median e(end) {info['closed_form_median_final_rel_error']:.3g})")
    print(f"{'scale err':>10}{'attitude deg':>14}{'diverged %':>12}{'converged %':>13}{'median e(end)':>15}")
    for c in summary["cases"]:
        key = f"{c['scale_error']},{c['attitude_error_deg']}"
        print(f"{c['scale_error']:>10.3g}{c['attitude_error_deg']:>14.3g}"
              f"{100 * c['diverged_fraction_full']:>12.1f}{100 * info['converged_fraction_full'][key]:>13.1f}"
              f"{info['median_final_rel_error'][key]:>15.3g}")
    if args.plot:
        print(f"figure: {args.plot}")
    return 0


def register(subparsers) -> None:
    """Add ``vinkit ekf`` with the ``compare`` and ``init-study`` sub-commands."""
    parser = subparsers.add_parser("ekf", help="EKF experiments: observable modes vs full state, initialization",
                                   description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="ekf_command", metavar="SUBCOMMAND")
    parser.set_defaults(func=lambda args: (parser.print_help(sys.stderr), 2)[1])

    cmp_ = sub.add_parser("compare", help="full-state EKF vs observable-mode EKF (ICRA Fig. 5-6)")
    cmp_.add_argument("--protocol", choices=("icra", "fnt"), default="icra",
                      help="simulation protocol: ICRA Sec. VI.A (one feature) or FnT Sec. 3.3 (two)")
    cmp_.add_argument("--trials", type=_positive_int, default=10, help="Monte Carlo trials (default 10)")
    cmp_.add_argument("--seed", type=int, default=0, help="seed of the first trial (default 0)")
    cmp_.add_argument("--duration", type=_positive_float, default=None,
                      help="run length [s] (default 30 for icra, 10 for fnt)")
    cmp_.add_argument("--init", choices=("prior", "closed-form"), default="prior",
                      help="start: around the truth with ICRA Sec. VI.B closed-form accuracy (default) "
                      "or from vinkit.init's closed form")
    cmp_.add_argument("--json", action="store_true", help="print the summary as JSON")
    cmp_.add_argument("--plot", metavar="PNG", help="write the Fig. 5-6 figure here")
    cmp_.add_argument("--quiet", action="store_true", help="no progress bar")
    cmp_.set_defaults(func=_compare)

    ini = sub.add_parser("init-study", help="closed-form vs perturbed EKF initialization (FnT Fig. 3.2)")
    ini.add_argument("--scale-error", default="0.1,0.2",
                     help="relative scale errors of the perturbed starts, comma-separated (default 0.1,0.2)")
    ini.add_argument("--attitude-error", default="1,4",
                     help="attitude errors [deg] added to roll, pitch and yaw (default 1,4)")
    ini.add_argument("--trials", type=_positive_int, default=20, help="Monte Carlo trials (default 20)")
    ini.add_argument("--seed", type=int, default=0, help="seed of the first trial (default 0)")
    ini.add_argument("--duration", type=_positive_float, default=10.0, help="run length [s] (default 10)")
    ini.add_argument("--window", type=_positive_int, default=None,
                     help="images of the closed-form window (default 7: [0, 0.6] s as in FnT Sec. 3.4.1)")
    ini.add_argument("--json", action="store_true", help="print the summary as JSON")
    ini.add_argument("--plot", metavar="PNG", help="write the Fig. 3.2 figure here")
    ini.add_argument("--quiet", action="store_true", help="no progress bar")
    ini.set_defaults(func=_init_study)
