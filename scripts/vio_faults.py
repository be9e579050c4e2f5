"""VIO fault matrix (issue 17): what the VIO does, and says, when the data go wrong.

Simulated stereo and mono along the V1_01 and udel_gore paths (``--duration`` s, 10 Hz camera,
200 Hz IMU with the EuRoC VI-Sensor noise and bias random walks, 100 features, 1 px), each run
with one fault at a time; the VIO starts on its own (no ground truth), except on the two analytic
motions, which no VI-SfM method can start from (a rig that only rotates or hovers: the closed form
reports the window as degenerate), so those start from the true state. For each case: the ATE
(position+yaw alignment; none for the two analytic motions) next to the clean run's, and what the VIO reported (warnings, restarts,
an error). A case passes when it produces no NaN and no exception, and its ATE is not more than
10x the clean one without a warning.

Faults: 10 % of the frames dropped at random; one 2 s gap in the frames; IMU gaps of 50 ms and
0.5 s; 20 % and 40 % outlier observations (wrong associations); a 5 ms camera-IMU time offset; an
accelerometer bias step of 0.2 m/s^2 (and 0.01 rad/s gyro) in the middle; a 10 s hover (1 cm,
1 deg of motion) and a pure rotation in place (+-60 deg of yaw at 0.2 Hz).

    .venv/bin/python scripts/vio_faults.py [--duration 30] [--cases ...] [--config name=value,...] [--json out.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np
from vio_diagnosis import parse_overrides

from vinkit.datasets import groundtruth_to_tum, shared_dir
from vinkit.errors import VinkitError
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.pipeline import VioInput, run_vio
from vinkit.estimation.vio.window import NavState
from vinkit.eval import associate, ate
from vinkit.sensors import EUROC_IMU_NOISE
from vinkit.sim import SimConfig, simulate_dataset
from vinkit.sim.analytic import AnalyticTrajectory, _polynomial, _sinusoids
from vinkit.threads import limit_threads

PATHS = {"euroc_V1_01_easy": 20.0, "udel_gore": 2.1}
CASES = ("clean", "drop 10 %", "frame gap 2 s", "IMU gap 50 ms", "IMU gap 0.5 s", "outliers 20 %",
         "outliers 40 %", "time offset 5 ms", "bias step", "hover 10 s", "pure rotation")


def _analytic(case: str, duration: float) -> AnalyticTrajectory:
    p0 = np.array([0.0, 0.0, 1.5])
    if case == "hover 10 s":
        pos = _sinusoids(p0, np.array([0.01, 0.01, 0.005]), np.array([0.9, 1.3, 1.7]), np.zeros(3))
        ang = _sinusoids(np.zeros(3), np.radians([1.0, 1.0, 1.0]), np.array([0.7, 1.1, 1.5]), np.zeros(3))
    else:
        pos = _polynomial(p0, np.zeros(3), np.zeros(3))
        ang = _sinusoids(np.zeros(3), np.radians([60.0, 5.0, 5.0]), 2 * np.pi * np.array([0.2, 0.3, 0.25]),
                         np.zeros(3))
    return AnalyticTrajectory(pos, ang, duration)


def _data(case: str, path: str, t_offset: float, duration: float, mono: bool, seed: int):
    outliers = {"outliers 20 %": 0.2, "outliers 40 %": 0.4}.get(case, 0.0)
    cfg = SimConfig(trajectory=str(shared_dir() / "data" / "trajectories" / f"{path}.txt"), t_offset=t_offset,
                    duration=duration, cam_rate=10.0, n_features=100, stereo=not mono, outlier_rate=outliers,
                    seed=seed)
    traj = _analytic(case, 10.0 if case == "hover 10 s" else duration) if case in ("hover 10 s", "pure rotation") else None
    return simulate_dataset(cfg, trajectory=traj)


def _faulty(case: str, d) -> tuple:
    """The IMU and tracks of ``d`` with the fault of ``case`` applied."""
    imu, tr = d.imu, d.tracks
    rng = np.random.default_rng(1)
    frames = np.unique(tr.t_ns)
    t_rel = (frames - d.trajectory.t_origin_ns) * 1e-9
    mid = 0.5 * (d.imu.t[0] + d.imu.t[-1])
    if case == "drop 10 %":
        drop = frames[1:][rng.random(len(frames) - 1) < 0.1]
        tr = tr.select(~np.isin(tr.t_ns, drop))
    elif case == "frame gap 2 s":
        tr = tr.select(~np.isin(tr.t_ns, frames[(t_rel > mid) & (t_rel < mid + 2.0)]))
    elif case.startswith("IMU gap"):
        width = 0.05 if "50 ms" in case else 0.5
        keep = (imu.t < mid) | (imu.t > mid + width)
        imu = dataclasses.replace(imu, t=imu.t[keep], gyro=imu.gyro[keep], accel=imu.accel[keep])
    elif case == "time offset 5 ms":
        tr = dataclasses.replace(tr, t_ns=tr.t_ns + 5_000_000)
    elif case == "bias step":
        step = imu.t > mid
        imu = dataclasses.replace(imu, accel=imu.accel + step[:, None] * np.array([0.2, 0.0, 0.0]),
                                  gyro=imu.gyro + step[:, None] * np.array([0.0, 0.01, 0.0]))
    return imu, tr


def run_case(case: str, path: str, t_offset: float, duration: float, mono: bool, seed: int = 0,
             config: str = "") -> dict:
    """One run of the matrix; never raises (an exception is a result). ``config``: ``VioConfig``
    fields to set, ``"name=value,..."``."""
    d = _data(case, path, t_offset, duration, mono, seed)
    imu, tr = _faulty(case, d)
    inp = VioInput(imu, EUROC_IMU_NOISE, tr, d.calibs, d.trajectory.t_origin_ns, case)
    gt = d.ground_truth
    given = case in ("hover 10 s", "pure rotation")
    out: dict = {"case": case, "path": path, "mode": "mono" if mono else "stereo", "start": "true state" if given
                 else "own"}
    try:
        kwargs = {"init": "given", "initial_state": NavState(gt.R[0], gt.p[0], gt.v[0], gt.bg[0], gt.ba[0])} if given else {}
        res = run_vio(inp, VioConfig(**parse_overrides(config)), **kwargs)
    except VinkitError as exc:
        return {**out, "error": f"{type(exc).__name__}: {exc}"[:300], "nan": False}
    except Exception as exc:  # noqa: BLE001 - an unexpected exception is exactly what the matrix looks for
        return {**out, "error": f"UNEXPECTED {type(exc).__name__}: {exc}"[:300], "nan": False}
    est, ref = associate(res.trajectory(), groundtruth_to_tum(gt))
    # A rig that stays in place cannot determine a position+yaw alignment; started from the true
    # state, the estimate is in the true frame already.
    a = ate(est, ref, "none" if given else "posyaw")
    return {**out, "ate_m": a.rmse_m, "rot_deg": a.rot_rmse_deg, "frames": len(res.t),
            "processed_fraction": res.summary()["processed_fraction"],
            "nan": bool(not np.all(np.isfinite(res.p))), "restarts": len(res.init.get("restarts", [])),
            "warnings": res.warnings}


def verdict(row: dict, clean_ate: float) -> str:
    """``ok``, ``reported`` (a clean stop or a warning), or ``FAIL`` (NaN, unexpected exception,
    or a silent ATE above 10x the clean run's)."""
    if row.get("nan") or "UNEXPECTED" in row.get("error", ""):
        return "FAIL"
    if "error" in row:
        return "reported (error)"
    silent = not row["warnings"] and not row["restarts"]
    if row["ate_m"] > 10 * clean_ate:
        return "FAIL (silent)" if silent else "reported"
    return "ok" if silent else "ok, warned"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="seconds per run (default 30)")
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    ap.add_argument("--config", default="", help="VioConfig fields, e.g. cauchy_k=4,slam_gate_sigma=3")
    ap.add_argument("--json", help="write every row here")
    args = ap.parse_args()
    limit_threads(1)
    rows = []
    for path, t_offset in PATHS.items():
        for mono in (False, True):
            clean = None
            for case in args.cases:
                row = run_case(case, path, t_offset, args.duration, mono, config=args.config)
                if case == "clean":
                    clean = row.get("ate_m", float("nan"))
                row["verdict"] = verdict(row, clean if clean is not None else float("inf"))
                rows.append(row)
                what = row.get("error") or "; ".join(row["warnings"])[:160] or "-"
                ate_txt = f"{row['ate_m']:.4f} m" if "ate_m" in row else "-"
                print(f"{path:17s} {row['mode']:6s} {case:17s} ATE {ate_txt:>9s} (clean {clean:.4f}) "
                      f"{row['verdict']:16s} {what}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2, default=str))


if __name__ == "__main__":
    main()
