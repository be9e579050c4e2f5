"""Outlier detection by single-feature closed forms and histogram voting (FnT 2013 Sec. 4.1, Table 4.1).

With ``n_i >= 5`` images one feature alone determines the speed in the local frame and the roll
and pitch (Table 3.1). Given ``N_f`` features matched correctly in the first ``n_i - 1`` images and
an association to check in the last one, each feature is solved on its own; the inliers agree on
``V_x, V_y, V_z, roll, pitch`` while a wrong association in the last image moves its feature's
values away. One histogram per quantity votes: a feature is an inlier for that quantity when its
value falls in the most populated bin, and the combined decision requires every histogram used.

Bins: the bin of width ``w`` is placed where it holds the most values (a sliding-window mode, so the
answer does not depend on an arbitrary bin origin). ``w`` defaults to ``width_factor`` (4, i.e. +-2 sigma) robust
standard deviations (``1.4826 MAD``) of the values, floored at ``min_widths``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.geometry.so3 import Array
from vinkit.init.closed_form import ClosedFormSolver
from vinkit.init.system import ImuTerms, unit_bearings

#: The five quantities a single feature determines (FnT Sec. 4.1), in the order of ``values``.
QUANTITIES = ("Vx", "Vy", "Vz", "roll", "pitch")
SPEED = ("Vx", "Vy", "Vz")
ATTITUDE = ("roll", "pitch")
#: Smallest bin widths [m/s, m/s, m/s, rad, rad], so noise-free data do not split hairs.
MIN_WIDTHS = np.array([1e-3, 1e-3, 1e-3, 1e-4, 1e-4])


@dataclass(frozen=True)
class VoteResult:
    """Outcome of :func:`histogram_vote`.

    Attributes:
        inliers: (N_f,) combined decision over the quantities used.
        values: (N_f, 5) single-feature ``[Vx, Vy, Vz, roll, pitch]`` [m/s, rad]; NaN if unsolved.
        solved: (N_f,) the single-feature problem had a unique solution (unsolved ones are outliers).
        votes: per quantity, the (N_f,) inlier mask of its histogram.
        bins: per quantity, ``(low, high)`` of the winning bin.
    """

    inliers: Array
    values: Array
    solved: Array
    votes: dict[str, Array] = field(default_factory=dict)
    bins: dict[str, tuple[float, float]] = field(default_factory=dict)


def single_feature_values(solver: ClosedFormSolver, terms: ImuTerms, bearings: Array) -> tuple[Array, Array]:
    """``(values (N_f, 5), solved (N_f,))`` from one closed-form solve per feature."""
    mu = unit_bearings(bearings)
    n_f = mu.shape[1]
    values = np.full((n_f, 5), np.nan)
    solved = np.zeros(n_f, dtype=bool)
    for i in range(n_f):
        try:
            res = solver.solve_terms(terms, mu[:, i : i + 1])
        except DegenerateProblemError:
            continue
        if res.solvability != "unique":
            continue  # two solutions: the feature cannot vote for one value
        values[i] = [*res.V, res.roll, res.pitch]
        solved[i] = True
    return values, solved


def _densest_window(x: Array, width: float) -> tuple[float, float]:
    """``(low, low + width)`` containing the most of the sorted finite values ``x``."""
    xs = np.sort(x)
    ends = np.searchsorted(xs, xs + width, side="right")
    counts = ends - np.arange(xs.size)
    # Among equally populated windows take the tightest, i.e. the best-defined mode.
    best = np.flatnonzero(counts == counts.max())
    spans = xs[ends[best] - 1] - xs[best]
    k = best[np.argmin(spans)]
    centre = 0.5 * (xs[k] + xs[ends[k] - 1])
    return centre - 0.5 * width, centre + 0.5 * width


def histogram_vote(
    values: Array,
    solved: Array | None = None,
    use: tuple[str, ...] = QUANTITIES,
    widths: Array | None = None,
    width_factor: float = 4.0,
    min_widths: Array = MIN_WIDTHS,
) -> VoteResult:
    """Histogram voting on single-feature values (FnT Sec. 4.1).

    Args:
        values: (N_f, 5) ``[Vx, Vy, Vz, roll, pitch]`` per feature (NaN where unsolved).
        solved: (N_f,) mask of usable rows (default: rows without NaN).
        use: which quantities vote (FnT Table 4.1 columns: :data:`SPEED`, :data:`ATTITUDE`, all).
        widths: (5,) explicit bin widths [m/s, rad]; default from the data (module docstring).
        width_factor: bin width in robust standard deviations when ``widths`` is None.
        min_widths: (5,) lower bounds of the data-driven widths.
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 2 or values.shape[1] != 5:
        raise VinkitError(f"values must have shape (N_f, 5), got {values.shape}")
    unknown = [q for q in use if q not in QUANTITIES]
    if unknown or not use:
        raise VinkitError(f"use must name some of {QUANTITIES}, got {use!r}")
    ok = np.all(np.isfinite(values), axis=1) if solved is None else np.asarray(solved, bool) & np.all(np.isfinite(values), axis=1)
    inliers = ok.copy()
    votes, bins = {}, {}
    for q in use:
        k = QUANTITIES.index(q)
        x = values[ok, k]
        if x.size == 0:
            votes[q] = np.zeros(len(values), dtype=bool)
            continue
        if widths is not None:
            w = float(widths[k])
        else:
            mad = np.median(np.abs(x - np.median(x)))
            w = max(width_factor * 1.4826 * mad, float(min_widths[k]))
        lo, hi = _densest_window(x, w)
        vote = ok & (values[:, k] >= lo) & (values[:, k] <= hi)
        votes[q], bins[q] = vote, (lo, hi)
        inliers &= vote
    return VoteResult(inliers, values, ok, votes, bins)


def detect_outliers(
    solver: ClosedFormSolver,
    terms: ImuTerms,
    bearings: Array,
    use: tuple[str, ...] = QUANTITIES,
    widths: Array | None = None,
    width_factor: float = 4.0,
) -> VoteResult:
    """Flag wrong associations (FnT Sec. 4.1): single-feature closed forms + :func:`histogram_vote`.

    Args:
        solver: configured solver (extrinsics, refinement); called once per feature.
        terms: IMU terms of the ``n_i >= 5`` images.
        bearings: (n_i, N_f, 3 or 2) bearings; the last image's associations are under test.
    """
    if terms.n_images < 5:
        raise VinkitError(f"histogram voting needs n_i >= 5 images for unique single-feature solutions, got {terms.n_images}")
    values, solved = single_feature_values(solver, terms, bearings)
    return histogram_vote(values, solved, use, widths, width_factor)
