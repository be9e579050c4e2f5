"""Figures for trajectory evaluation (matplotlib, Agg backend, PNG)."""

from __future__ import annotations

from pathlib import Path

from vinkit.datasets.types import PoseTrajectory
from vinkit.eval.metrics import AteResult


def plot_ate(est: PoseTrajectory, gt: PoseTrajectory, result: AteResult, path: str | Path,
             title: str = "") -> None:
    """Top view of aligned estimate vs reference, and position error over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = result.scale * est.p @ result.R.T + result.t if result.alignment != "none" else est.p
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4.5))
    ax0.plot(gt.p[:, 0], gt.p[:, 1], "k-", lw=1.5, label="reference")
    ax0.plot(p[:, 0], p[:, 1], "C1-", lw=1.2, label=f"estimate ({result.alignment})")
    ax0.set_xlabel("x [m]")
    ax0.set_ylabel("y [m]")
    ax0.axis("equal")
    ax0.legend()
    ax0.set_title(title or "trajectory (top view)")
    ax1.plot(est.t - est.t[0], result.errors_m, "C0-")
    ax1.set_xlabel("time [s]")
    ax1.set_ylabel("position error [m]")
    ax1.set_title(f"ATE RMSE {result.rmse_m:.3f} m, {result.rot_rmse_deg:.2f} deg")
    ax1.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
