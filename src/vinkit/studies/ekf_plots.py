"""Figures of the EKF studies: ICRA 2011 Fig. 5-6 and FnT 2013 Fig. 3.2 (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vinkit.studies.ekf_studies import CompareTrial, InitTrial, errors, slope


def _figure(size: tuple[float, float]):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, plt.figure(figsize=size)


def plot_compare(runs: list[CompareTrial], path: str | Path) -> None:
    """Fig. 5 (3-D trajectory, truth vs full EKF), Fig. 6 (distance to the feature over time for
    the truth, the full EKF and the observable-mode EKF) on the first trial, and the mean errors of
    ``|F|``, ``|V|`` and roll/pitch over all trials with their fitted slopes."""
    plt, fig = _figure((16, 9))
    first = runs[0]
    sc = first.scenario
    ax = fig.add_subplot(2, 3, 1, projection="3d")
    ax.plot(*sc.p_W.T, "b.", ms=3, label="truth")
    ax.plot(*first.full.r.T, "o", mfc="none", color="g", ms=4, label="full-state EKF")
    ax.set_title("Fig. 5: trajectory (first trial)")
    ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    ax = fig.add_subplot(2, 3, 2)
    d_true = np.linalg.norm(sc.p_W - sc.features[0], axis=1)
    ax.plot(sc.frame_t, d_true, "b.", ms=4, label="truth")
    ax.plot(first.full.t, np.linalg.norm(first.full.F0, axis=1), "o", mfc="none", color="g", ms=5,
            label="from the full-state EKF")
    ax.plot(first.observable.t, np.linalg.norm(first.observable.F0, axis=1), "kx", ms=4,
            label="observable-mode EKF")
    ax.set_title("Fig. 6: distance to the feature (first trial)")
    ax.set_xlabel("t [s]"), ax.set_ylabel("distance [m]")
    ax.legend(fontsize=8)
    panels = (("dist", "|F| error [m]", "m/s"), ("speed", "|V| error [m/s]", "m/s^2"),
              ("roll_pitch_deg", "roll/pitch error [deg]", "deg/s"))
    for k, (key, label, unit) in enumerate(panels):
        ax = fig.add_subplot(2, 3, 4 + k)
        for attr, style, name in (("full", "g-", "full-state EKF"), ("observable", "k--", "observable-mode EKF")):
            e = np.array([errors(getattr(r, attr), r.scenario)[key] for r in runs])
            mean = np.nanmean(e, axis=0)
            t = runs[0].scenario.frame_t
            slopes = [slope(t, x) for x in e]
            ax.plot(t, mean, style, label=f"{name}: slope {np.nanmean(slopes):.3g} {unit}")
        bounds = np.array([r.bound[key] for r in runs if r.bound is not None])
        if len(bounds):
            ax.plot(t, bounds.mean(axis=0), "r:", lw=2,
                    label=f"Cramer-Rao bound: slope {np.nanmean([slope(t, b) for b in bounds]):.3g} {unit}")
        ax.set_xlabel("t [s]"), ax.set_ylabel(label)
        ax.set_title(f"mean over {len(runs)} trials")
        ax.legend(fontsize=8)
    ax = fig.add_subplot(2, 3, 3)
    for attr, style, name in (("full", "g-", "full-state EKF"), ("observable", "k--", "observable-mode EKF")):
        nees = np.array([getattr(r, attr).nees for r in runs])
        ax.plot(runs[0].scenario.frame_t, np.nanmean(nees, axis=0), style, label=name)
    ax.set_xlabel("t [s]"), ax.set_ylabel("mean NEES")
    ax.set_title("consistency (dimension 9 vs 8 for one feature)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_init_study(runs: list[InitTrial], summary: dict, path: str | Path) -> None:
    """FnT Fig. 3.2 on the first trial (x-y view of truth, IMU-only, perturbed starts, closed-form
    start) and the fraction of diverged runs per case over all trials."""
    plt, fig = _figure((14, 6))
    first = runs[0]
    sc = first.scenario
    ax = fig.add_subplot(1, 2, 1)
    ax.plot(sc.p_W[:, 0], sc.p_W[:, 1], "b-", lw=3, label="truth", zorder=5)
    for key, tr in first.tracks.items():
        if key == "imu_only":
            ax.plot(tr.r[:, 0], tr.r[:, 1], "k-", label="IMU only (true start)")
        elif key == "closed_form":
            ax.plot(tr.r[:, 0], tr.r[:, 1], "g-", lw=2, label="EKF, closed-form start")
        else:
            ax.plot(tr.r[:, 0], tr.r[:, 1], "-", alpha=0.7, label=f"EKF, {100 * key[0]:.0f} % scale, {key[1]:g} deg")
    ax.plot(sc.features[:, 0], sc.features[:, 1], "r*", ms=12, label="features")
    ax.set_aspect("equal", "datalim")
    ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]")
    ax.set_title("Fig. 3.2: trajectories (first trial)")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(1, 2, 2)
    cases = summary["cases"]
    labels = [f"{100 * c['scale_error']:.0f}%\n{c['attitude_error_deg']:g}deg" for c in cases]
    ax.bar(range(len(cases)), [c["diverged_fraction_full"] for c in cases], color="tab:red",
           label="perturbed start: diverged")
    ax.axhline(1.0 - cases[0]["converged_fraction_closed_form"], color="g", ls="--",
               label="closed-form start: not converged")
    ax.set_xticks(range(len(cases)), labels, fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("fraction of trials")
    ax.set_title(f"{len(runs)} trials")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
