"""SO(3): hat/vee, exponential and logarithm maps, left/right Jacobians.

Conventions (see ``vinkit.geometry`` and ``../shared/CONVENTIONS.md``): ``R_AB`` maps coordinates in
frame B to frame A. Orientation errors are *right* perturbations of body-to-reference rotations,
``R = R_hat @ Exp(dtheta)``, so ``Jr`` is the Jacobian that appears everywhere in the CPI paper
(Eckenhoff et al., eq. 76, there written ``J_r``).

All functions accept a single 3-vector / 3x3 matrix; they are written for float64 and keep full
precision near ``phi = 0`` (Taylor series) and near ``|phi| = pi`` (Log from the symmetric part).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

#: Below this angle [rad] the closed forms are replaced by their Taylor series. At 1e-5 rad the
#: dropped terms (order theta^4 relative) are ~1e-20, well below float64 epsilon.
_SMALL_ANGLE = 1e-5


def skew(v: ArrayLike) -> Array:
    """Return the 3x3 skew-symmetric matrix ``[v]_x`` with ``[v]_x @ u == cross(v, u)``."""
    x, y, z = np.asarray(v, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def unskew(S: ArrayLike) -> Array:
    """Inverse of :func:`skew` (the *vee* map); uses the antisymmetric part of ``S``."""
    S = np.asarray(S, dtype=float)
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


def Exp(phi: ArrayLike) -> Array:
    """SO(3) exponential: rotation matrix of the rotation vector ``phi`` [rad] (Rodrigues)."""
    phi = np.asarray(phi, dtype=float)
    theta2 = float(phi @ phi)
    K = skew(phi)
    if theta2 < _SMALL_ANGLE**2:
        a = 1.0 - theta2 / 6.0
        b = 0.5 - theta2 / 24.0
    else:
        theta = np.sqrt(theta2)
        a = np.sin(theta) / theta
        b = (1.0 - np.cos(theta)) / theta2
    return np.eye(3) + a * K + b * (K @ K)


def Log(R: ArrayLike) -> Array:
    """SO(3) logarithm: rotation vector ``phi`` [rad] with ``|phi| <= pi`` and ``Exp(phi) == R``.

    Near ``pi`` the axis is taken from the symmetric part ``(R + R^T)/2 = I + (1-cos) a a^T``
    because ``sin(theta)`` vanishes there and the antisymmetric part carries no information.
    """
    R = np.asarray(R, dtype=float)
    cos_t = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    w = unskew(R)  # = sin(theta) * axis
    sin_t = float(np.linalg.norm(w))
    if cos_t > 0.0:
        theta = np.arctan2(sin_t, cos_t)
        if theta < _SMALL_ANGLE:
            return w * (1.0 + theta * theta / 6.0)
        return w * (theta / sin_t)
    theta = np.arctan2(sin_t, cos_t)
    # Symmetric-part axis: largest diagonal entry gives the best-conditioned column.
    B = 0.5 * (R + R.T) - cos_t * np.eye(3)
    k = int(np.argmax(np.diag(B)))
    axis = B[:, k] / np.sqrt(max(B[k, k], 1e-300))
    axis /= np.linalg.norm(axis)
    if axis @ w < 0.0:
        axis = -axis
    return theta * axis


def _jacobian_coefficients(phi: Array) -> tuple[float, float]:
    """Coefficients ``(b, c)`` of ``[phi]_x`` and ``[phi]_x^2`` in the left/right Jacobians."""
    theta2 = float(phi @ phi)
    if theta2 < _SMALL_ANGLE**2:
        return 0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0
    theta = np.sqrt(theta2)
    return (1.0 - np.cos(theta)) / theta2, (theta - np.sin(theta)) / (theta2 * theta)


def Jr(phi: ArrayLike) -> Array:
    """Right Jacobian of SO(3) (CPI eq. 76): ``Exp(phi + d) ~= Exp(phi) Exp(Jr(phi) d)``."""
    phi = np.asarray(phi, dtype=float)
    b, c = _jacobian_coefficients(phi)
    K = skew(phi)
    return np.eye(3) - b * K + c * (K @ K)


def Jl(phi: ArrayLike) -> Array:
    """Left Jacobian of SO(3): ``Exp(phi + d) ~= Exp(Jl(phi) d) Exp(phi)``; ``Jl(phi) = Jr(-phi)``."""
    phi = np.asarray(phi, dtype=float)
    b, c = _jacobian_coefficients(phi)
    K = skew(phi)
    return np.eye(3) + b * K + c * (K @ K)


def _inverse_coefficient(phi: Array) -> float:
    """Coefficient of ``[phi]_x^2`` in ``Jr^{-1}`` / ``Jl^{-1}``: ``1/t^2 - (1+cos t)/(2 t sin t)``."""
    theta2 = float(phi @ phi)
    if theta2 < _SMALL_ANGLE**2:
        return 1.0 / 12.0 + theta2 / 720.0
    theta = np.sqrt(theta2)
    return 1.0 / theta2 - (1.0 + np.cos(theta)) / (2.0 * theta * np.sin(theta))


def Jr_inv(phi: ArrayLike) -> Array:
    """Inverse of :func:`Jr` in closed form (singular at ``|phi| = 2 pi``; fine for ``|phi| < 2 pi``)."""
    phi = np.asarray(phi, dtype=float)
    K = skew(phi)
    return np.eye(3) + 0.5 * K + _inverse_coefficient(phi) * (K @ K)


def Jl_inv(phi: ArrayLike) -> Array:
    """Inverse of :func:`Jl` in closed form; ``Jl_inv(phi) = Jr_inv(-phi)``."""
    phi = np.asarray(phi, dtype=float)
    K = skew(phi)
    return np.eye(3) - 0.5 * K + _inverse_coefficient(phi) * (K @ K)


def orthonormalize(R: ArrayLike) -> Array:
    """Nearest rotation matrix to ``R`` in the Frobenius norm (SVD projection, det = +1)."""
    U, _, Vt = np.linalg.svd(np.asarray(R, dtype=float))
    D = np.diag([1.0, 1.0, np.linalg.det(U @ Vt)])
    return U @ D @ Vt


def is_rotation(R: ArrayLike, tol: float = 1e-6) -> bool:
    """True when ``R`` is 3x3, orthonormal within ``tol`` and has determinant +1."""
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        return False
    return bool(np.allclose(R.T @ R, np.eye(3), atol=tol) and abs(np.linalg.det(R) - 1.0) < tol)
