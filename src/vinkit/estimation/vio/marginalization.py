"""Marginalization of the sliding window into a linear prior (CPI Sec. 3.2, eq. 25–35).

:func:`marginal_prior` is what the VIO runs: the factors that touch the marginalized blocks
``x_m`` (the IMU factor of the oldest inertial frame, or the tracks of the landmarks seen by the
oldest pose, and the old prior) are linearized natively at the current estimate
(:class:`~.solver.WindowProblem`, landmarks eliminated first), and ``x_m`` is eliminated from
the dense normal equations (27) by the Schur complement (28)::

    Lambda_marg = L_rr - L_rm L_mm^-1 L_mr,    g_marg = g_r - L_rm L_mm^-1 g_m.

The new :class:`~.window.DensePrior` on the separator ``x_r`` is linearized at ``x_r_check``, the
current estimate; its constant keeps the minimum of the eliminated terms, so the window's cost
levels (and its relative stopping test) are those of the factors it replaces. The old prior is
always among the factors (it holds the blocks marginalized next), so the new prior absorbs it.

:func:`marginalize` is the GTSAM reference of the same operation on a factor graph: the factors that touch the marginalized variables ``x_m`` are linearized at the current estimate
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
import numpy as np

from vinkit.errors import DegenerateProblemError
from vinkit.estimation.vio.solver import WindowProblem
from vinkit.estimation.vio.window import DensePrior, WindowStore, schur_complement

__all__ = ["marginal_prior", "marginalize"]

def marginal_prior(store: WindowStore, ext, sigma: float, cauchy_k: float | None,
                   marg: list[tuple[int, str]], imu_frames: list[int], track_rows: np.ndarray,
                   slam_frame: int | None = None) -> DensePrior:
    """Prior on the separator after eliminating the blocks ``marg`` (module docstring).

    Args:
        store: the window at the linearization point.
        ext, sigma, cauchy_k: the rig, the feature noise (normalized units) and the Cauchy scale.
        marg: state blocks ``(frame index, kind)`` to eliminate.
        imu_frames: frames ``k`` whose IMU factor ``k -> k+1`` is marginalized.
        track_rows: landmark rows whose tracks (and landmarks) are marginalized.
        slam_frame: frame index whose observations of SLAM landmarks are marginalized (the
            landmarks are in the old prior, hence in the separator, unless ``marg`` names them).

    Raises:
        DegenerateProblemError: when the eliminated block is not positive definite.
    """
    pack = store.tracks(np.asarray(track_rows, np.int64))
    slam = store.slam_tracks(slam_frame) if slam_frame is not None else store.tracks(np.zeros(0, np.int64))
    prob = WindowProblem(store, ext, sigma, cauchy_k, pack=pack, imu_frames=imu_frames, slam_pack=slam)
    H, g, c, gHg = prob.system(prob.states())
    c -= 0.5 * gHg  # the landmarks' own minimum
    involved = set(store.prior.blocks) if store.prior is not None else set()
    for k in imu_frames:
        involved |= {(f, kind) for f in (k, k + 1) for kind in "rpvb"}
    involved |= {(int(store.fid[f]), kind) for f in np.unique(np.r_[pack.fr, slam.fr]).tolist() for kind in "rp"}
    if store.calib is not None:
        involved |= set(store.calib.blocks())  # kept in every prior (issue 16), never marginalized
    blocks = [blk for blk in store.blocks() if blk in involved]
    rows, dims = store.block_rows(blocks, prob.frame_off)
    is_m = np.array([blk in marg for blk in blocks], bool)
    sep = [blk for blk, mb in zip(blocks, is_m, strict=True) if not mb]
    m, s = rows[np.repeat(is_m, dims)], rows[np.repeat(~is_m, dims)]
    try:
        S, g_s, drop_c = schur_complement(H, g, m, s)
    except np.linalg.LinAlgError:
        raise DegenerateProblemError(
            f"marginalization of {len(marg)} blocks failed: their information matrix is not positive definite"
        ) from None
    return DensePrior(sep, store.block_values(sep), S, -g_s, float(c - drop_c))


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
