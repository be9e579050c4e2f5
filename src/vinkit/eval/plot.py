"""Figures for trajectory evaluation (matplotlib, Agg backend, PNG)."""

from __future__ import annotations

from pathlib import Path

from vinkit.datasets.types import PoseTrajectory
from vinkit.eval.metrics import AteResult

_VIEWS = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}


def plot_ate(ests: list[PoseTrajectory], gt: PoseTrajectory, results: list[AteResult], path: str | Path,
             labels: list[str] | None = None, view: str = "xy", title: str = "") -> None:
    """Aligned estimates vs the reference (``view`` ``xy``, ``xz``, ``yz`` or ``3d``) and their
    position errors over time. Each estimate is drawn exactly as it was evaluated
    (``AteResult.p_aligned``), so the curves' distance is the reported error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = labels or [f"estimate {i}" for i in range(len(ests))]
    fig = plt.figure(figsize=(11, 4.5))
    ax0 = fig.add_subplot(1, 2, 1, projection="3d" if view == "3d" else None)
    ax1 = fig.add_subplot(1, 2, 2)
    if view == "3d":
        ax0.plot(*gt.p.T, "k-", lw=1.5, label="reference")
    else:
        i, j = _VIEWS[view]
        ax0.plot(gt.p[:, i], gt.p[:, j], "k-", lw=1.5, label="reference")
        ax0.set_xlabel(f"{view[0]} [m]")
        ax0.set_ylabel(f"{view[1]} [m]")
        ax0.axis("equal")
    for k, (est, res, label) in enumerate(zip(ests, results, labels, strict=True)):
        p = res.p_aligned
        if view == "3d":
            ax0.plot(*p.T, f"C{k + 1}-", lw=1.2, label=f"{label} ({res.alignment})")
        else:
            ax0.plot(p[:, i], p[:, j], f"C{k + 1}-", lw=1.2, label=f"{label} ({res.alignment})")
        ax1.plot(est.t - est.t[0], res.errors_m, f"C{k + 1}-",
                 label=f"{label}: RMSE {res.rmse_m:.3f} m, {res.rot_rmse_deg:.2f} deg")
    ax0.legend()
    ax0.set_title(title or ("trajectory" if view == "3d" else f"trajectory ({view} view)"))
    ax1.set_xlabel("time [s]")
    ax1.set_ylabel("position error [m]")
    ax1.set_title("ATE")
    ax1.legend(fontsize=8)
    ax1.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
