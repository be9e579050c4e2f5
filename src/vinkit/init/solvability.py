"""Number of solutions of closed-form VI-SfM from the null space of ``Xi`` (FnT Sec. 3.2, Thm. 6).

Theorem 6: the problem ``Xi X = S``, ``|Pi X| = g`` has a unique solution iff ``N(Xi)`` is empty,
two iff ``dim N(Xi) = 1`` and ``Pi n != 0`` for its generator ``n``, infinitely many otherwise.
Table 3.1 lists when each case occurs; :func:`classify` computes the null space numerically and
names the row of Table 3.1 (or the property of Sec. 3.2) that explains it.

Numerical rank: the columns of the (reduced, see :mod:`vinkit.init.system`) matrix are scaled
to unit norm, so that metres, seconds and unit bearings weigh alike, and a singular value counts
as zero when it is below ``rank_tol`` times the largest one. Noise-free data needs ~1e-8; with
bearing noise ``sigma`` [rad] a near-degenerate problem (e.g. almost constant acceleration) has
``sigma_min / sigma_max ~ sigma``, so pass ``rank_tol ~ sigma`` to call such problems degenerate
(:func:`default_rank_tol`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vinkit.errors import DegenerateProblemError
from vinkit.geometry.so3 import Array
from vinkit.init.system import Layout

#: Relative rank tolerance for noise-free data (float64 round-off of the assembled matrix ~1e-14).
RANK_TOL_EXACT = 1e-8


def default_rank_tol(bearing_sigma: float | None) -> float:
    """Rank tolerance for bearing noise ``bearing_sigma`` [rad] (None: noise-free, 1e-8)."""
    if bearing_sigma is None or bearing_sigma <= 0.0:
        return RANK_TOL_EXACT
    return max(RANK_TOL_EXACT, 0.1 * float(bearing_sigma))


@dataclass(frozen=True)
class Solvability:
    """Outcome of :func:`classify`.

    Attributes:
        kind: ``"unique"``, ``"two"`` or ``"infinite"`` (FnT Thm. 6).
        explanation: why, in words, citing Table 3.1 / Sec. 3.2.
        nullity: numerical dimension of ``N(Xi)``.
        singular_values: of the column-scaled reduced matrix, descending.
        null_space: (n_unknowns, nullity) basis in the unknowns ``[G, V, (b_a), lambda_0]``.
        gravity_fraction: for ``nullity == 1``, ``|Pi n|`` of the unit scaled null vector.
    """

    kind: str
    explanation: str
    nullity: int
    singular_values: Array = field(repr=False)
    null_space: Array = field(repr=False)
    gravity_fraction: float | None = None


class InfiniteSolutionsError(DegenerateProblemError):
    """The data admit infinitely many solutions; ``.solvability`` says why."""

    def __init__(self, solvability: Solvability):
        self.solvability = solvability
        super().__init__(f"infinitely many solutions: {solvability.explanation}")


def classify(
    A: Array, layout: Layout, n_images: int, rank_tol: float = RANK_TOL_EXACT, pi_tol: float | None = None
) -> Solvability:
    """Classify the reduced system ``A`` (rows ``2 (n_i-1) N_f``) by FnT Thm. 6.

    Args:
        A: reduced matrix of :func:`vinkit.init.system.build_system`.
        layout: its column layout.
        n_images: ``n_i``.
        rank_tol: relative singular-value threshold (module docstring).
        pi_tol: threshold on ``|Pi n|`` (unit null vector, scaled columns) below which the
            gravity part of a one-dimensional null space counts as zero (default ``sqrt(rank_tol)``
            clipped to [1e-6, 1e-2]).
    """
    n_f = layout.n_features
    n = A.shape[1]
    norms = np.linalg.norm(A, axis=0)
    scale = np.where(norms > 0.0, 1.0 / np.where(norms > 0.0, norms, 1.0), 1.0)
    As = A * scale
    if As.shape[0] < n:  # pad so the thin SVD still returns all n right singular vectors
        As = np.vstack([As, np.zeros((n - As.shape[0], n))])
    _, s, Vt = np.linalg.svd(As, full_matrices=False)
    smax = s[0] if s.size else 0.0
    rank = int(np.sum(s > rank_tol * smax)) if smax > 0.0 else 0
    rank = min(rank, int(np.sum(norms > 0.0)))
    nullity = n - rank
    basis_scaled = Vt[rank:].T
    null_space = basis_scaled * scale[:, None]
    null_space /= np.maximum(np.linalg.norm(null_space, axis=0), 1e-300)
    pi_tol = float(np.clip(np.sqrt(rank_tol), 1e-6, 1e-2)) if pi_tol is None else pi_tol

    counts = f"n_i = {n_images} images, N_f = {n_f} feature(s)"
    if layout.accel_bias:
        counts += ", unknown accelerometer bias"
    if nullity == 0:
        return Solvability(
            "unique",
            f"{counts}: N(Xi) is empty, a unique solution (FnT Thm. 6, Table 3.1 row 1: varying "
            "acceleration with n_i = 4, N_f >= 2 or n_i >= 5)",
            0,
            s,
            null_space,
        )
    gfrac, n_free = _gravity_free_direction(basis_scaled, layout)
    if nullity == 1 and gfrac > pi_tol:
        if (n_images == 3 and n_f >= 2) or (n_images == 4 and n_f == 1):
            why = (
                f"{counts}: dim N(Xi) = 1 with Pi n != 0 -> two solutions, as always for "
                "n_i = 3, N_f >= 2 and n_i = 4, N_f = 1 (FnT Properties 6 and 8, Table 3.1 row 2)"
            )
        else:
            why = (
                f"{counts}: dim N(Xi) = 1 with Pi n != 0 although this many images and features "
                "give a unique solution for varying acceleration: the acceleration is (nearly) "
                "constant, the gravity part of n is its direction (FnT Sec. 3.2.4, Table 3.1 row 3)"
            )
        return Solvability("two", why, 1, s, null_space, gfrac)
    if gfrac <= pi_tol and n_images >= 3:
        moving = np.linalg.norm(n_free[layout.V]) > pi_tol
        cause = (
            "the motion has constant velocity, so the absolute scale is not observable (FnT "
            "Property 9, Table 3.1 row 4); only roll and pitch are determined"
            if moving
            else "the camera does not translate (static or pure rotation): no depth is observable"
        )
        why = f"{counts}: dim N(Xi) = {nullity} with a null vector n having Pi n = 0 ({gfrac:.1e}): {cause}"
        return Solvability("infinite", why, nullity, s, null_space, gfrac)
    if n_images <= 2:
        why = f"{counts}: n_i <= 2 images always leave dim N(Xi) >= 3 (FnT Property 4, Table 3.1 row 5)"
    elif n_images == 3 and n_f == 1:
        why = (
            f"{counts}: one feature in three images gives a 6x9 Xi, dim N(Xi) >= 3 "
            "(FnT Sec. 3.2.2, Table 3.1 row 5)"
        )
    else:
        why = (
            f"{counts}: dim N(Xi) = {nullity} >= 2 (FnT Thm. 6): the motion or the feature "
            "arrangement is degenerate (e.g. no translation, coplanar/collinear features and "
            "motion, or too few images for the bias unknowns)"
        )
    return Solvability("infinite", why, nullity, s, null_space, gfrac)


def _gravity_free_direction(basis: Array, layout: Layout) -> tuple[float, Array]:
    """Smallest ``|Pi n|`` over unit null vectors ``n = basis c`` and that ``n`` (scaled columns)."""
    k = basis.shape[1]
    if k == 0:
        return np.inf, np.zeros(basis.shape[0])
    _, sv, Vt = np.linalg.svd(basis[layout.G], full_matrices=True)
    if k > sv.size:
        return 0.0, basis @ Vt[-1]
    return float(sv[-1]), basis @ Vt[-1]
