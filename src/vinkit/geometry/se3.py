"""SE(3) poses as 4x4 matrices, and interpolation of pose sequences.

``T_AB = [[R_AB, p_AB], [0, 1]]`` maps homogeneous points in B to A (``../shared/CONVENTIONS.md``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from vinkit.geometry.so3 import Array, Exp, Log


def make_T(R: ArrayLike, p: ArrayLike) -> Array:
    """4x4 pose from rotation ``R_AB`` and translation ``p_AB`` [m]."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=float)
    T[:3, 3] = np.asarray(p, dtype=float)
    return T


def T_inv(T: ArrayLike) -> Array:
    """Inverse pose ``T_BA`` of ``T_AB`` (uses ``R^T``, no general matrix inverse)."""
    T = np.asarray(T, dtype=float)
    R = T[:3, :3]
    return make_T(R.T, -R.T @ T[:3, 3])


def compose(*Ts: ArrayLike) -> Array:
    """Product ``T_1 @ T_2 @ ...`` of poses (``T_AC = compose(T_AB, T_BC)``)."""
    out = np.eye(4)
    for T in Ts:
        out = out @ np.asarray(T, dtype=float)
    return out


def transform_points(T_AB: ArrayLike, p_B: ArrayLike) -> Array:
    """Map points ``p_B`` (shape (3,) or (N, 3)) into frame A."""
    T_AB = np.asarray(T_AB, dtype=float)
    p_B = np.asarray(p_B, dtype=float)
    return p_B @ T_AB[:3, :3].T + T_AB[:3, 3]


def slerp(R0: ArrayLike, R1: ArrayLike, s: float) -> Array:
    """Geodesic interpolation ``R0 Exp(s Log(R0^T R1))`` for ``s`` in [0, 1]."""
    R0 = np.asarray(R0, dtype=float)
    return R0 @ Exp(s * Log(R0.T @ np.asarray(R1, dtype=float)))


def interpolate_poses(
    t_query: ArrayLike, t: ArrayLike, R: ArrayLike, p: ArrayLike
) -> tuple[Array, Array]:
    """Poses at times ``t_query`` from a sorted sequence ``(t[i], R[i], p[i])``.

    Rotation by :func:`slerp` and position linearly between the two bracketing samples
    (piecewise geodesic on SO(3) x R^3). Query times must lie within ``[t[0], t[-1]]``.
    Returns ``(R_q (M, 3, 3), p_q (M, 3))``.
    """
    t = np.asarray(t, dtype=float)
    tq = np.atleast_1d(np.asarray(t_query, dtype=float))
    R = np.asarray(R, dtype=float)
    p = np.asarray(p, dtype=float)
    if tq.size and (tq.min() < t[0] - 1e-12 or tq.max() > t[-1] + 1e-12):
        raise ValueError(
            f"query times [{tq.min()}, {tq.max()}] outside the sequence [{t[0]}, {t[-1]}]"
        )
    idx = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, len(t) - 2)
    s = (tq - t[idx]) / (t[idx + 1] - t[idx])
    Rq = np.stack([slerp(R[i], R[i + 1], si) for i, si in zip(idx, s, strict=True)])
    pq = p[idx] + s[:, None] * (p[idx + 1] - p[idx])
    return Rq, pq
