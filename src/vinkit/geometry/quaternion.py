"""Quaternions at the edges of the API: Hamilton ``[w, x, y, z]`` and the papers' JPL convention.

Inside vinkit orientations are rotation matrices; quaternions appear only in files and user input.

* **Hamilton** ``q = [w, x, y, z]`` (EuRoC ``q_RS``, TUM files after reordering ``qx qy qz qw``):
  ``quat_to_rot(q)`` is the matrix ``R`` with ``p' = q (x) p (x) q*`` == ``R @ p``.
* **JPL** (Trawny & Roumeliotis; the CPI and ICRA papers): ``q_GtoI = [q_x, q_y, q_z, q_w]`` with
  ``C(q_GtoI) = R_IG``. :func:`jpl_to_rot` returns that ``R_IG``. The JPL product ``q1 (x) q2`` has
  ``C(q1 (x) q2) = C(q1) C(q2)``, and a JPL left error ``q = dq (x) q_hat`` with
  ``dq ~ [dtheta/2, 1]`` equals the right perturbation ``R_GI = R_GI_hat Exp(dtheta)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from vinkit.geometry.so3 import Array


def _unit(q: ArrayLike) -> Array:
    q = np.asarray(q, dtype=float)
    if q.shape != (4,):
        raise ValueError(f"quaternion must have 4 components, got shape {q.shape}")
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f"quaternion {q.tolist()} has zero or non-finite norm")
    return q / n


def quat_to_rot(q_wxyz: ArrayLike) -> Array:
    """Rotation matrix of the Hamilton quaternion ``[w, x, y, z]`` (normalized first)."""
    w, x, y, z = _unit(q_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def rot_to_quat(R: ArrayLike) -> Array:
    """Hamilton quaternion ``[w, x, y, z]`` of ``R`` with ``w >= 0`` (Shepperd's stable method)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    diag = np.diag(R)
    k = int(np.argmax([tr, *diag]))
    if k == 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif k == 1:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif k == 2:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0.0 else -q


def quat_multiply(q1: ArrayLike, q2: ArrayLike) -> Array:
    """Hamilton product ``q1 (x) q2`` of ``[w, x, y, z]`` quaternions (``R(q1 q2) = R(q1) R(q2)``)."""
    w1, x1, y1, z1 = np.asarray(q1, dtype=float)
    w2, x2, y2, z2 = np.asarray(q2, dtype=float)
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def jpl_to_rot(q_xyzw: ArrayLike) -> Array:
    """Matrix ``C(q)`` of a JPL quaternion ``[x, y, z, w]``; for ``q_GtoI`` this is ``R_IG``.

    A JPL quaternion and the Hamilton quaternion with the same four numbers describe transposed
    matrices: ``C_jpl([x, y, z, w]) == quat_to_rot([w, x, y, z]).T``.
    """
    x, y, z, w = np.asarray(q_xyzw, dtype=float)
    return quat_to_rot([w, x, y, z]).T


def rot_to_jpl(R: ArrayLike) -> Array:
    """JPL quaternion ``[x, y, z, w]`` (``w >= 0``) whose matrix ``C(q)`` equals ``R``."""
    w, x, y, z = rot_to_quat(np.asarray(R, dtype=float).T)
    return np.array([x, y, z, w])


def jpl_multiply(q1: ArrayLike, q2: ArrayLike) -> Array:
    """JPL product ``q1 (x) q2`` of ``[x, y, z, w]`` quaternions, ``C(q1 (x) q2) = C(q1) C(q2)``."""
    x1, y1, z1, w1 = np.asarray(q1, dtype=float)
    x2, y2, z2, w2 = np.asarray(q2, dtype=float)
    # JPL product of (a, b) equals the Hamilton product of (b, a) on the same four numbers.
    w, x, y, z = quat_multiply([w2, x2, y2, z2], [w1, x1, y1, z1])
    return np.array([x, y, z, w])
