"""``vinkit preintegrate IMU_CSV --t0 --t1 --model``: one preintegrated IMU measurement (CPI Sec. 4)."""

from __future__ import annotations

import argparse
from decimal import Decimal


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "preintegrate",
        help="preintegrate EuRoC IMU samples over a window (CPI Model 1/2, discrete)",
        description="Preintegrate the IMU samples of an EuRoC imu0/data.csv over [t0, t1] with CPI "
        "Model 1 (piecewise constant measurements), Model 2 (piecewise constant local acceleration) "
        "or the discrete on-manifold scheme. Prints dt, R = R_{k,k+1}, alpha, beta (frame k), the "
        "15x15 covariance of [dtheta, db_g, dbeta, db_a, dalpha] and the bias (and, for cpi2, "
        "orientation) Jacobians. Right perturbations, g_W = [0, 0, -g].",
    )
    p.add_argument("imu_csv", help="EuRoC imu0/data.csv (timestamp [ns], gyro xyz, accel xyz)")
    p.add_argument("--t0", required=True, help="window start [s]: absolute (as in the CSV / 1e9) or from the "
                   "first IMU sample (a value below the first timestamp)")
    p.add_argument("--t1", required=True, help="window end [s], the same convention")
    p.add_argument("--model", choices=("cpi1", "cpi2", "discrete"), default="cpi1")
    p.add_argument("--bg", default="0,0,0", help="gyro linearization bias x,y,z [rad/s]")
    p.add_argument("--ba", default="0,0,0", help="accelerometer linearization bias x,y,z [m/s^2]")
    p.add_argument("--q-lin", default=None,
                   help="cpi2 (required there): orientation of body k in the world, Hamilton w,x,y,z; "
                   "Model 2 integrates gravity in frame k, so its result depends on it")
    p.add_argument("--noise", default=None, help="IMU sensor.yaml with noise densities (default EuRoC)")
    p.add_argument("--gravity", type=float, default=9.81, help="gravity magnitude [m/s^2]")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from vinkit.cli._common import emit_json, parse_time, parse_vector
    from vinkit.datasets import read_imu_csv, read_imu_yaml
    from vinkit.datasets.inspect import check_imu_holes
    from vinkit.errors import VinkitError
    from vinkit.geometry import quat_to_rot
    from vinkit.imu import preintegrate
    from vinkit.sensors import EUROC_IMU_NOISE

    imu = read_imu_csv(args.imu_csv)
    first_ns = int(imu.t_ns[0])
    # Exact decimals: float seconds lose ~0.2 us at EuRoC's 1.4e9 s.
    (r0, a0), (r1, a1) = parse_time(args.t0, first_ns, "--t0"), parse_time(args.t1, first_ns, "--t1")
    shift = float((Decimal(first_ns) - Decimal(imu.t_origin_ns)) / Decimal(10**9))
    t0, t1 = r0 + shift, r1 + shift
    if t0 < imu.t[0] or t1 > imu.t[-1]:
        first, last = (Decimal(int(imu.t_ns[i])) / Decimal(10**9) for i in (0, -1))
        raise VinkitError(f"window [{a0}, {a1}] s lies outside the IMU data [{first}, {last}] s",
                          args.imu_csv)
    if not t1 > t0:
        raise VinkitError(f"--t1 ({a1} s) must be after --t0 ({a0} s)")
    check_imu_holes(imu, t0, t1, args.imu_csv)
    noise = read_imu_yaml(args.noise)[0] if args.noise else EUROC_IMU_NOISE
    R_lin = None
    if args.model == "cpi2" and not args.q_lin:
        raise VinkitError("--model cpi2 needs --q-lin W,X,Y,Z: CPI Model 2 integrates gravity in body frame k "
                          "(CPI eq. 79-80), so its Delta p, Delta v depend on that orientation; an identity "
                          "would be assumed silently otherwise")
    if args.q_lin and args.model != "cpi2":
        raise VinkitError(f"--q-lin is used by --model cpi2 only (got --model {args.model})")
    if args.q_lin:
        q = parse_vector(args.q_lin, 4, "--q-lin")
        try:
            R_lin = quat_to_rot(q)
        except ValueError:
            raise VinkitError(f"--q-lin must be a quaternion w,x,y,z of non-zero norm, got {args.q_lin!r}") from None
    pim = preintegrate(
        imu.t, imu.gyro, imu.accel, t0, t1, args.model,
        bg=parse_vector(args.bg, 3, "--bg"), ba=parse_vector(args.ba, 3, "--ba"),
        noise=noise, R_lin=R_lin, gravity=args.gravity,
    )  # fmt: skip
    # Model 2's position/velocity preintegrals keep gravity inside (CPI eq. 79-80): named so.
    p_name, v_name = ("delta_p", "delta_v") if pim.model == "cpi2" else ("alpha", "beta")
    out = {
        "model": pim.model, "t0": str(a0), "t1": str(a1), "t0_s": r0, "t1_s": r1,
        "samples": int(pim.segments[0].size),
        "dt": pim.dt, "R": pim.dR, p_name: pim.alpha, v_name: pim.beta, "cov": pim.cov,
        "J_q": pim.J_q, f"J_{p_name}": pim.J_alpha, f"J_{v_name}": pim.J_beta,
        f"H_{p_name}": pim.H_alpha, f"H_{v_name}": pim.H_beta,
        "gravity_inside": pim.model == "cpi2",
    }  # fmt: skip
    if pim.model == "cpi2":
        out.update(O_alpha=pim.O_alpha, O_beta=pim.O_beta, q_lin=[float(v) for v in args.q_lin.split(",")])
    if args.json:
        emit_json(out)
        return 0
    with np.printoptions(precision=6, suppress=False):
        print(f"model   {pim.model}, {out['samples']} intervals, dt {pim.dt:.6f} s")
        print(f"R       {pim.dR.tolist()}")
        gravity = " (gravity inside, CPI eq. 79)" if pim.model == "cpi2" else " (gravity-free, eq. 53)"
        print(f"{p_name:7s} {pim.alpha} m{gravity}")
        print(f"{v_name:7s} {pim.beta} m/s")
        print(f"sigma   theta {np.sqrt(np.diag(pim.cov)[0:3])} rad")
        print(f"        beta  {np.sqrt(np.diag(pim.cov)[6:9])} m/s")
        print(f"        alpha {np.sqrt(np.diag(pim.cov)[12:15])} m")
    return 0
