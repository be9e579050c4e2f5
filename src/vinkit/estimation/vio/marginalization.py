"""Marginalization of the sliding window into a linear prior (CPI Sec. 3.2, eq. 25–35).

The factors that touch the marginalized variables ``x_m`` are linearized at the current estimate
and ``x_m`` is eliminated with GTSAM's partial multifrontal elimination
(``GaussianFactorGraph.eliminatePartialMultifrontal``). Eliminating ``x_m`` from the normal equations
(27) is exactly the Schur complement ``Lambda_marg = L_rr - L_rm L_mm^-1 L_mr``,
``g_marg = g_r - L_rm L_mm^-1 g_m`` (eq. 28); GTSAM does it in square-root form on the sparse
graph, so only the fill-in that the marginalized features create is ever formed. The remaining
factors on the separator ``x_r`` are wrapped in ``gtsam.LinearContainerFactor`` at the linearization
point ``x_r_check``: their error is ``0.5 |A_m (x_r [-] x_r_check) + b_m|^2`` (eq. 29–32), with
``[-]`` GTSAM's ``localCoordinates`` (``Log(R_check^T R)`` for rotations, the right-perturbation
boxminus). As in the paper the Jacobian is kept at the first estimate (eq. 33 approximated by
``A_m``), which keeps the prior's null space consistent across windows. The old prior is one of the
factors touching ``x_m`` whenever it involves them, so the new prior absorbs it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import gtsam

from vinkit.errors import DegenerateProblemError

__all__ = ["marginalize"]


def marginalize(
    factors: Sequence[gtsam.NonlinearFactor], values: gtsam.Values, marg_keys: Iterable[int]
) -> list[gtsam.LinearContainerFactor]:
    """Linear prior on the other keys of ``factors`` after eliminating ``marg_keys``.

    Args:
        factors: every factor that involves at least one of ``marg_keys`` (the caller removes them
            from its graph and adds the returned prior instead).
        values: linearization point; must hold every key of ``factors``.
        marg_keys: the variables to marginalize out.

    Returns:
        ``LinearContainerFactor`` s on the separator keys (empty if nothing remains).

    Raises:
        DegenerateProblemError: when the marginalized block is not positive definite (the data do
            not determine the marginalized variables).
    """
    marg = list(dict.fromkeys(marg_keys))
    if not marg:
        return []
    graph = gtsam.NonlinearFactorGraph()
    for f in factors:
        graph.add(f)
    linear = graph.linearize(values)
    try:
        _, remaining = linear.eliminatePartialMultifrontal(gtsam.Ordering(marg))
    except RuntimeError as exc:  # gtsam.IndeterminantLinearSystemException
        raise DegenerateProblemError(
            f"marginalization of {len(marg)} variables failed: their information matrix is singular ({exc})"
        ) from None
    priors = []
    for i in range(remaining.size()):
        g = remaining.at(i)
        if g is None or g.empty():
            continue
        lin_point = gtsam.Values()
        keys = g.keys()
        for key in keys:
            lin_point.insert(key, values.atVector(key) if _is_vector(values, key) else values.atRot3(key))
        priors.append(gtsam.LinearContainerFactor(g, lin_point))
    return priors


def _is_vector(values: gtsam.Values, key: int) -> bool:
    """Rotations use the ``R`` symbol letter; everything else in the VIO is a vector."""
    return gtsam.Symbol(key).chr() != ord("r")
