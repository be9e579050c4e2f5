"""Figures for trajectory evaluation (matplotlib, Agg backend, PNG)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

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


def plot_calibration(t: np.ndarray, T_BS: np.ndarray, T_file: np.ndarray, path: str | Path,
                     td_s: np.ndarray | None = None, intrinsics: np.ndarray | None = None,
                     intrinsics_file: np.ndarray | None = None) -> None:
    """How an online calibration moved from the file's values, frame by frame (issue 16).

    ``t`` (F,) [s]; ``T_BS`` (F, C, 4, 4) the estimates, ``T_file`` (C, 4, 4) the file's; the
    panels show each camera's rotation change (angle of ``R_file^T R`` [deg]) and translation change
    [mm], and, when given, ``td_s`` (F,) [ms] and the focal lengths' change (``intrinsics`` (F, C,
    8) against ``intrinsics_file`` (C, 8)) [%]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vinkit.geometry import Log

    panels = 2 + (td_s is not None) + (intrinsics is not None)
    fig, axes = plt.subplots(1, panels, figsize=(4.2 * panels, 3.6))
    for j in range(T_BS.shape[1]):
        rot = [np.degrees(np.linalg.norm(Log(T_file[j, :3, :3].T @ T[:3, :3]))) for T in T_BS[:, j]]
        axes[0].plot(t, rot, f"C{j}-", label=f"cam{j}")
        axes[1].plot(t, 1e3 * np.linalg.norm(T_BS[:, j, :3, 3] - T_file[j, :3, 3], axis=1), f"C{j}-", label=f"cam{j}")
    axes[0].set_ylabel("rotation change [deg]")
    axes[1].set_ylabel("translation change [mm]")
    k = 2
    if td_s is not None:
        axes[k].plot(t, 1e3 * td_s, "C2-")
        axes[k].set_ylabel("time offset t_d [ms]")
        k += 1
    if intrinsics is not None:
        for j in range(intrinsics.shape[1]):
            for q, style in ((0, "-"), (1, "--")):
                axes[k].plot(t, 100 * (intrinsics[:, j, q] / intrinsics_file[j, q] - 1), f"C{j}{style}",
                             label=f"cam{j} {'fu' if q == 0 else 'fv'}")
        axes[k].set_ylabel("focal length change [%]")
    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.suptitle("online calibration: change from the calibration file")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
