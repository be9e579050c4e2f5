"""Tables and figures of the closed-form Monte Carlo (FnT 2013 Table 3.2 / Fig. 3.1, ICRA 2011 Sec. VI.B).

Helpers on the trials table of :func:`vinkit.sim.montecarlo.run_trials` run over
:func:`vinkit.studies.closed_form_protocols.run_trial` or
:func:`vinkit.studies.closed_form_bounds.protocol_bound` (one row per trial, columns ``n_features``,
``seed``, ``error`` and the error measures), used by ``vinkit closed-form mc`` and
``scripts/closed_form_mc.py``.
"""

from __future__ import annotations

import numpy as np

ERROR_KEYS = ("E_v", "E_scale_pct", "E_roll_deg", "E_pitch_deg")


def mc_results(table, feature_counts: list[int], extra: tuple[str, ...] = ()) -> dict:
    """``{"results": {"N_f": {E_v, E_scale_pct, E_roll_deg, E_pitch_deg, trials, failed}}}`` (means
    over the successful trials) from a trials table; ``extra`` adds more mean columns."""
    out = {}
    for nf in feature_counts:
        rows = table[table["n_features"] == nf]
        failed = rows["error"].notna() | (rows["failed"] == 1)
        ok = rows[~failed]
        entry = {k: float(np.nanmean(ok[k])) if len(ok) else None for k in ERROR_KEYS + tuple(extra)}
        entry |= {"trials": int(len(rows)), "failed": int(failed.sum())}
        out[str(nf)] = entry
    return {"results": out}


def mc_figure(table, feature_counts: list[int], path: str) -> None:
    """Per-trial errors, one row of panels per number of features (like FnT Fig. 3.1)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(feature_counts), 4, figsize=(14, 2.6 * len(feature_counts)), squeeze=False)
    labels = ("E_v [m/s]", "E_scale [%]", "|E_roll| [deg]", "|E_pitch| [deg]")
    for r, nf in enumerate(feature_counts):
        rows = table[(table["n_features"] == nf) & table["error"].isna()]
        for c, (key, lab) in enumerate(zip(ERROR_KEYS, labels, strict=True)):
            ax = axes[r, c]
            ax.plot(rows["seed"].to_numpy(), rows[key].to_numpy(), ".", ms=2)
            ax.set_title(f"N_f = {nf}: {lab}", fontsize=9)
            ax.set_xlabel("trial", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def bound_means(table, feature_counts: list[int]) -> dict:
    """Mean Cramer-Rao bounds per number of features over the trials whose problem is observable."""
    out = {}
    for nf in feature_counts:
        rows = table[(table["n_features"] == nf) & table["error"].isna()]
        finite = rows[np.isfinite(rows["E_scale_pct"])]
        out[str(nf)] = {k: float(finite[k].mean()) if len(finite) else None for k in ERROR_KEYS}
        out[str(nf)]["unobservable"] = int(len(rows) - len(finite))
    return out
