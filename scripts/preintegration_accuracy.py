"""Accuracy vs IMU rate of the three preintegration models (the preintegration-level Table 1).

Noise-free IMU samples are drawn from simulated trajectories with exact derivatives
(:mod:`vinkit.sim`): splines through real recorded paths (``../shared/data/trajectories``), an
aggressive random motion, and a carousel (fast yaw spin with a constant centripetal
acceleration, CPI Fig. 3). For each rate (100/200/400/800 Hz) and window (0.1 s, 0.5 s) the
script preintegrates many windows with each model and compares the predicted end state with the
truth: orientation error ``|Log(dR_true^T dR)|`` [rad], position error ``|alpha - alpha_true|``
[m] and velocity error [m/s] (RMS over windows). Writes ``accuracy_vs_rate.png`` and prints the
table.

Why the ranking changes with the motion: with zero-order-held samples each model's error is driven
by how fast the quantity it holds constant changes -- Model 1 the body-frame specific force, Model
2 the body-frame true acceleration, the discrete scheme the world-frame acceleration. The script
prints the RMS rate of change of the three [m/s^3] per trajectory: for a multirotor the thrust
turns with the body, so the body-frame specific force changes least and Model 1 wins.

Usage: ``python scripts/preintegration_accuracy.py OUT_DIR [--windows N]``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from vinkit.datasets import shared_dir
from vinkit.geometry import Exp, Jr, Log, gravity_vector
from vinkit.imu import MODELS, preintegrate
from vinkit.sensors import ZERO_IMU_NOISE
from vinkit.sim import RandomMotionTrajectory, SplineTrajectory, TrajectoryState

RATES = (100, 200, 400, 800)
WINDOWS = (0.1, 0.5)
G_W = gravity_vector()


class Carousel:
    """Yaw spin ``spin`` [rad/s] on an arm of ``radius`` [m] with a small tilt wobble."""

    t_start, t_end = 0.0, 20.0

    def __init__(self, spin: float = 6.0, radius: float = 0.5):
        self.spin, self.radius = spin, radius

    def state(self, t: np.ndarray) -> TrajectoryState:
        t = np.asarray(t, dtype=float)
        om, r = self.spin, self.radius
        amp, freq = np.array([0.1, 0.08, 0.0]), np.array([3.0, 4.0, 1.0])
        phi = amp * np.sin(freq * t[:, None])
        phi_dot = amp * freq * np.cos(freq * t[:, None])
        R = np.stack([Exp([0, 0, om * ti]) @ Exp(p) for ti, p in zip(t, phi, strict=True)])
        # Body rate of Rz(om t) Exp(phi): Exp(phi)^T [0, 0, om] + Jr(phi) phi_dot.
        w = np.stack([Exp(p).T @ [0, 0, om] + Jr(p) @ pd for p, pd in zip(phi, phi_dot, strict=True)])
        c, s = np.cos(om * t), np.sin(om * t)
        p = r * np.stack([c, s, np.zeros_like(t)], 1)
        v = r * om * np.stack([-s, c, np.zeros_like(t)], 1)
        a = -r * om * om * np.stack([c, s, np.zeros_like(t)], 1)
        return TrajectoryState(t, R, p, v, a, w, np.zeros_like(w))


def trajectories(shared: Path) -> dict:
    trajs = {}
    for name in ("euroc_V1_01_easy", "udel_gore", "tum_corridor1_512_16_okvis"):
        path = shared / "data" / "trajectories" / f"{name}.txt"
        if path.exists():
            trajs[name] = SplineTrajectory.from_file(path, knot_dt=0.1, duration=40.0)
    rng = np.random.default_rng(0)
    k = 2000
    trajs["aggressive_random"] = RandomMotionTrajectory(
        accel=rng.normal(0.0, 5.0, (k, 3)), omega=np.zeros((k, 3)) + [2.0, -1.0, 1.5],
        alpha=rng.normal(0.0, 30.0, (k, 3)), rate_hz=100.0,
    )
    trajs["carousel"] = Carousel()
    return trajs


def window_errors(traj, rate: float, window: float, starts: np.ndarray) -> dict:
    """RMS ``(rot, pos, vel)`` errors per model over windows starting at ``starts``."""
    t = np.arange(traj.t_start, traj.t_end, 1.0 / rate)
    st = traj.state(t)
    gyro, accel = st.omega_B, st.specific_force_B()
    out = {m: [] for m in MODELS}
    for t0 in starts:
        t1 = t0 + window
        ends = traj.state(np.array([t0, t1]))
        R0, R1 = ends.R_WB
        p0, p1 = ends.p_W
        v0, v1 = ends.v_W
        for m in MODELS:
            pim = preintegrate(t, gyro, accel, t0, t1, m, noise=ZERO_IMU_NOISE, R_lin=R0)
            grav = 0.0 if m == "cpi2" else 1.0
            alpha = R0.T @ (p1 - p0 - v0 * window - grav * 0.5 * G_W * window**2)
            beta = R0.T @ (v1 - v0 - grav * G_W * window)
            out[m].append([np.linalg.norm(Log(pim.dR.T @ (R0.T @ R1))),
                           np.linalg.norm(pim.alpha - alpha), np.linalg.norm(pim.beta - beta)])
    return {m: np.sqrt(np.mean(np.square(v), axis=0)) for m, v in out.items()}


def held_quantity_rates(traj, dt: float = 1e-3) -> dict:
    """RMS time derivative [m/s^3] of what each model holds constant over a sample interval."""
    t = np.arange(traj.t_start + 0.05, traj.t_end - 0.05, dt)
    st = traj.state(t)
    f_B = st.specific_force_B()
    a_W = np.einsum("nij,nj->ni", st.R_WB, f_B) + G_W
    a_B = np.einsum("nji,nj->ni", st.R_WB, a_W)

    def rms_rate(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.sum(np.gradient(x, dt, axis=0) ** 2, axis=1))))

    return {"cpi1": rms_rate(f_B), "cpi2": rms_rate(a_B), "discrete": rms_rate(a_W)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", type=Path)
    parser.add_argument("--windows", type=int, default=40, help="windows per trajectory and setting")
    args = parser.parse_args()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    shared = shared_dir()
    trajs = trajectories(shared if shared is not None else Path("../shared"))
    results = {}
    rng = np.random.default_rng(1)
    print(f"{'trajectory':<28s} {'T[s]':>4s} {'Hz':>4s} " + " ".join(f"{m + ' rot/pos/vel':>34s}" for m in MODELS))
    for name, traj in trajs.items():
        for window in WINDOWS:
            starts = rng.uniform(traj.t_start + 0.05, traj.t_end - window - 0.05, args.windows)
            for rate in RATES:
                res = window_errors(traj, rate, window, starts)
                results[name, window, rate] = res
                cells = " ".join(f"{r[0]:10.2e} {r[1]:10.2e} {r[2]:10.2e} " for r in res.values())
                print(f"{name:<28s} {window:4.1f} {rate:4d} {cells}")
    print("\nRMS rate of change of the held quantity [m/s^3] (smaller: that model's hold is better):")
    for name, traj in trajs.items():
        rates = held_quantity_rates(traj)
        print(f"{name:<28s} " + "  ".join(f"{m} {v:8.3f}" for m, v in rates.items()))
    plot(results, trajs, args.out_dir / "accuracy_vs_rate.png")


def plot(results: dict, trajs: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(WINDOWS) * 2, len(trajs), figsize=(4 * len(trajs), 12), squeeze=False)
    for col, name in enumerate(trajs):
        for w_i, window in enumerate(WINDOWS):
            for q_i, (q, label) in enumerate([(1, "position error [m]"), (0, "orientation error [rad]")]):
                ax = axes[2 * w_i + q_i, col]
                for m in MODELS:
                    ax.loglog(RATES, [results[name, window, r][m][q] for r in RATES], "o-", label=m)
                ax.set_title(f"{name}, {window} s", fontsize=9)
                ax.set_xlabel("IMU rate [Hz]")
                ax.set_ylabel(label)
                ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
