"""Outlier rejection between two views: IMU-aided 1-/2-point RANSAC and the OpenCV baselines.

FnT (Martinelli 2013) Sec. 4.2-4.3. With ``m = [x1; 1]`` in view 1, ``m' = [x2; 1]`` in view 2 and
the camera rotation ``R = R_21`` (view 1 to view 2, from the gyroscope), the epipolar constraint
(eq. 4.1) ``m'^T [s]_x R m = 0`` becomes linear in the translation direction ``s`` (view 2 frame)::

    s . n = 0,   n = m'' x m',   m'' = R m / (R m)_z                      (eq. 4.2-4.3)

* **2-point** (general 3D motion, eq. 4.5-4.6): two correspondences give ``s ~ n_1 x n_2``. This is
  the same direction the paper writes with ``atan`` of ``phi`` and ``theta``, without the division
  by zero at ``u'_1 = u''_1`` etc.
* **1-point** (planar motion, eq. 4.4): ``s`` also lies in the motion plane (normal ``N`` in view 2,
  the paper's ``N = e_z``), so ``s ~ N x n``; for ``N = e_z`` this is
  ``phi = atan((v' - v'') / (u' - u''))``.

Degeneracies are detected, not divided by: a sample whose points have no parallax after rotation
compensation (``|n| ~ 0``: pure rotation, identical points) or whose constraints are parallel is
skipped; when the rotation alone explains the data as well as any translation (pure rotation, a
static rig) the result is the ``"rotation"`` model with ``degenerate=True``.

Residuals are Sampson distances of ``E = [s]_x R`` in normalized coordinates; thresholds are in
normalized units (pixels divided by the focal length).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike

from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.geometry import skew
from vinkit.geometry.so3 import Array

#: Relative size below which a cross product counts as zero (parallax-free or parallel constraints).
_DEGENERATE_REL = 1e-9
#: Hypotheses scored per vectorized batch.
_BATCH = 32
#: The rotation-only model wins when its consensus reaches this fraction of the best translation's.
_ROTATION_ONLY_FRACTION = 0.95


@dataclass(frozen=True)
class RansacResult:
    """Outcome of a two-view RANSAC.

    Attributes:
        inliers: (N,) bool mask of correspondences consistent with the model.
        E: essential matrix with ``[x2; 1]^T E [x1; 1] = 0`` (zero for the ``"rotation"`` model).
        t: unit translation direction of view 1 in view 2 (sign arbitrary), None if not estimated.
        method: ``"2pt"``, ``"1pt"``, ``"rotation"``, ``"5pt"`` or ``"8pt"``.
        iterations: hypotheses scored (for OpenCV: those needed for ``confidence`` at the found
            inlier ratio, since OpenCV does not report its count).
        degenerate: True when no translation could be determined (pure rotation, static rig).
    """

    inliers: np.ndarray
    E: Array
    t: Array | None
    method: str
    iterations: int
    degenerate: bool = False

    @property
    def inlier_ratio(self) -> float:
        """Fraction of correspondences classified as inliers."""
        return float(np.mean(self.inliers)) if self.inliers.size else 0.0


def required_iterations(inlier_ratio: float, sample_size: int, confidence: float = 0.99) -> int:
    """RANSAC samples for ``confidence`` of drawing one all-inlier sample: ``log(1-p)/log(1-w^s)``."""
    w = float(np.clip(inlier_ratio, 0.0, 1.0))
    if w >= 1.0:
        return 1
    good = w**sample_size
    if good <= 0.0:
        return np.iinfo(np.int32).max
    return max(1, int(np.ceil(np.log(1.0 - confidence) / np.log1p(-good))))


def _homogeneous(x: ArrayLike, name: str) -> Array:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise VinkitError(f"{name} must be normalized coordinates of shape (N, 2), got {arr.shape}")
    return np.hstack([arr, np.ones((len(arr), 1))])


def _check_pair(x1: ArrayLike, x2: ArrayLike, R_21: ArrayLike | None) -> tuple[Array, Array]:
    m1, m2 = _homogeneous(x1, "x1"), _homogeneous(x2, "x2")
    if len(m1) != len(m2):
        raise VinkitError(f"x1 and x2 must have the same length, got {len(m1)} and {len(m2)}")
    if R_21 is not None and np.shape(R_21) != (3, 3):
        raise VinkitError(f"R_21 must be a 3x3 rotation matrix, got shape {np.shape(R_21)}")
    return m1, m2


def _constraints(m1: Array, m2: Array, R_21: Array) -> tuple[Array, Array]:
    """Rotation-compensated rays ``m''`` (eq. 4.2-4.3) and the constraint normals ``n = m'' x m'``."""
    a = m1 @ np.asarray(R_21, dtype=float).T
    a = a / a[:, 2:3]
    return a, np.cross(a, m2)


def translation_from_two_points(x1: ArrayLike, x2: ArrayLike, R_21: ArrayLike) -> Array:
    """Unit translation ``s`` (view 2 frame, sign arbitrary) from two correspondences (eq. 4.5-4.6).

    Args:
        x1, x2: (2, 2) normalized coordinates of the two points in views 1 and 2.
        R_21: rotation from view 1 to view 2.

    Raises:
        DegenerateProblemError: a point has no parallax after rotation compensation, or the two
            constraints are parallel (e.g. identical points): ``s`` is not determined.
    """
    m1, m2 = _check_pair(x1, x2, R_21)
    if len(m1) != 2:
        raise VinkitError(f"translation_from_two_points needs exactly 2 points, got {len(m1)}")
    _, n = _constraints(m1, m2, R_21)
    norms = np.linalg.norm(n, axis=1)
    if norms.min() < _DEGENERATE_REL:
        raise DegenerateProblemError("a correspondence has no parallax after rotation compensation "
                                     "(pure rotation): the translation is undetermined")
    t = np.cross(n[0], n[1])
    if np.linalg.norm(t) < _DEGENERATE_REL * norms[0] * norms[1]:
        raise DegenerateProblemError("the two correspondences give parallel epipolar constraints "
                                     "(e.g. identical points): the translation is undetermined")
    return t / np.linalg.norm(t)


def translation_from_one_point(x1: ArrayLike, x2: ArrayLike, R_21: ArrayLike,
                               plane_normal: ArrayLike = (0.0, 0.0, 1.0)) -> Array:
    """Unit translation in the motion plane from one correspondence (planar motion, eq. 4.4).

    ``plane_normal`` is the normal of the motion plane in view 2 (the paper's ``e_z``).

    Raises:
        DegenerateProblemError: no parallax after rotation compensation, or the constraint normal is
            parallel to the plane normal.
    """
    m1, m2 = _check_pair(x1, x2, R_21)
    if len(m1) != 1:
        raise VinkitError(f"translation_from_one_point needs exactly 1 point, got {len(m1)}")
    _, n = _constraints(m1, m2, R_21)
    N = np.asarray(plane_normal, dtype=float)
    t = np.cross(N, n[0])
    if np.linalg.norm(t) < _DEGENERATE_REL * np.linalg.norm(N):
        raise DegenerateProblemError("the correspondence has no parallax after rotation "
                                     "compensation: planar translation is undetermined")
    return t / np.linalg.norm(t)


def sampson_distance(E: ArrayLike, x1: ArrayLike, x2: ArrayLike) -> Array:
    """First-order geometric distance (normalized units) of each correspondence to ``E``."""
    m1, m2 = _check_pair(x1, x2, None)
    return _sampson(np.asarray(E, dtype=float)[None], m1, m2)[0]


def _sampson(Es: Array, m1: Array, m2: Array) -> Array:
    """Sampson distances (H, N) of N correspondences to H essential matrices (H, 3, 3)."""
    Ex1 = np.einsum("hij,nj->hni", Es, m1)
    Etx2 = np.einsum("hji,nj->hni", Es, m2)
    num = np.einsum("ni,hni->hn", m2, Ex1)
    den = Ex1[..., 0] ** 2 + Ex1[..., 1] ** 2 + Etx2[..., 0] ** 2 + Etx2[..., 1] ** 2
    return np.abs(num) / np.sqrt(np.maximum(den, 1e-300))


def _batch_hypotheses(n: Array, rng: np.random.Generator, count: int,
                      plane_normal: Array | None) -> Array:
    """Unit translations (H', 3) of ``count`` random minimal samples, degenerate ones dropped."""
    norms = np.linalg.norm(n, axis=1)
    if plane_normal is None:
        i = rng.integers(0, len(n), count)
        j = (i + rng.integers(1, len(n), count)) % len(n)  # distinct from i
        t = np.cross(n[i], n[j])
        scale = norms[i] * norms[j]
    else:
        i = rng.integers(0, len(n), count)
        t = np.cross(plane_normal, n[i])
        scale = norms[i]
    tn = np.linalg.norm(t, axis=1)
    ok = (scale > _DEGENERATE_REL) & (tn > _DEGENERATE_REL * np.maximum(scale, 1e-300))
    return t[ok] / tn[ok, None]


def _refine_translation(n: Array, inliers: np.ndarray, plane_normal: Array | None) -> Array | None:
    """Least-squares ``s`` minimizing ``sum (s . n_i)^2`` over the inliers (smallest singular vector)."""
    A = n[inliers]
    if plane_normal is not None:
        # Restrict s to the plane: s = B c with B an orthonormal basis of the plane.
        B = np.linalg.svd(plane_normal[None, :])[2][1:].T
        c = np.linalg.svd(A @ B)[2][-1]
        return B @ c
    if len(A) < 2:
        return None
    return np.linalg.svd(A)[2][-1]


def _ransac_known_rotation(x1: ArrayLike, x2: ArrayLike, R_21: ArrayLike, threshold: float,
                           confidence: float, max_iterations: int, seed: int | None,
                           plane_normal: Array | None) -> RansacResult:
    m1, m2 = _check_pair(x1, x2, R_21)
    R_21 = np.asarray(R_21, dtype=float)
    method = "2pt" if plane_normal is None else "1pt"
    sample_size = 2 if plane_normal is None else 1
    a, n = _constraints(m1, m2, R_21)
    # Rotation-only model: inliers are the points that the gyroscope rotation alone explains.
    rot_inliers = np.linalg.norm(a[:, :2] - m2[:, :2], axis=1) < threshold
    if len(m1) < sample_size + 1:
        return RansacResult(rot_inliers, np.zeros((3, 3)), None, "rotation", 0, True)
    rng = np.random.default_rng(seed)
    best_t, best_in, best_count, done, needed = None, rot_inliers, -1, 0, max_iterations
    while done < min(needed, max_iterations):
        count = min(_BATCH, max_iterations - done)
        done += count
        ts = _batch_hypotheses(n, rng, count, plane_normal)
        if not len(ts):
            continue
        Es = np.einsum("hij,jk->hik", np.array([skew(t) for t in ts]), R_21)
        inl = _sampson(Es, m1, m2) < threshold
        counts = inl.sum(axis=1)
        k = int(np.argmax(counts))
        if counts[k] > best_count:
            best_t, best_in, best_count = ts[k], inl[k], int(counts[k])
            needed = required_iterations(best_count / len(m1), sample_size, confidence)
    if best_t is None or rot_inliers.sum() >= _ROTATION_ONLY_FRACTION * best_count:
        return RansacResult(rot_inliers, np.zeros((3, 3)), None, "rotation", done, True)
    refined = _refine_translation(n, best_in, plane_normal)
    if refined is not None:
        inl = _sampson((skew(refined) @ R_21)[None], m1, m2)[0] < threshold
        if inl.sum() >= best_count:
            best_t, best_in = refined / np.linalg.norm(refined), inl
    return RansacResult(best_in, skew(best_t) @ R_21, best_t, method, done)


def ransac_2pt(x1: ArrayLike, x2: ArrayLike, R_21: ArrayLike, threshold: float,
               confidence: float = 0.99, max_iterations: int = 1000,
               seed: int | None = None) -> RansacResult:
    """2-point RANSAC for general 3D motion with known rotation (FnT Sec. 4.3.2, eq. 4.5-4.6).

    Args:
        x1, x2: (N, 2) undistorted normalized coordinates in views 1 and 2.
        R_21: rotation from camera frame 1 to camera frame 2 (``P_2 = R_21 P_1 + t``); from the
            gyroscope: ``camera_rotation(preintegrate(...).dR, T_BC)`` = ``R_BC^T dR^T R_BC``.
        threshold: Sampson distance threshold [normalized units = pixels / focal length].
        confidence: probability of drawing at least one all-inlier sample (adaptive stopping).
        max_iterations: cap on hypotheses.
        seed: random seed (reproducible sampling).
    """
    return _ransac_known_rotation(x1, x2, R_21, threshold, confidence, max_iterations, seed, None)


def ransac_1pt(x1: ArrayLike, x2: ArrayLike, R_21: ArrayLike, threshold: float,
               plane_normal: ArrayLike = (0.0, 0.0, 1.0), confidence: float = 0.99,
               max_iterations: int = 1000, seed: int | None = None) -> RansacResult:
    """1-point RANSAC for planar motion with known rotation (FnT Sec. 4.3.1, eq. 4.4).

    ``plane_normal`` is the motion plane's normal in view 2 (the paper's camera ``z`` axis); other
    arguments as :func:`ransac_2pt`.
    """
    N = np.asarray(plane_normal, dtype=float)
    if N.shape != (3,) or not np.linalg.norm(N) > 0:
        raise VinkitError(f"plane_normal must be a non-zero 3-vector, got {plane_normal!r}")
    return _ransac_known_rotation(x1, x2, R_21, threshold, confidence, max_iterations, seed,
                                  N / np.linalg.norm(N))


def ransac_5pt(x1: ArrayLike, x2: ArrayLike, threshold: float, confidence: float = 0.99,
               max_iterations: int = 1000) -> RansacResult:
    """OpenCV 5-point RANSAC (``cv2.findEssentialMat``, Nister) on normalized coordinates."""
    m1, m2 = _check_pair(x1, x2, None)
    if len(m1) < 5:
        raise DegenerateProblemError(f"5-point RANSAC needs >= 5 correspondences, got {len(m1)}")
    E, mask = cv2.findEssentialMat(m1[:, :2], m2[:, :2], np.eye(3), method=cv2.RANSAC,
                                   prob=confidence, threshold=threshold, maxIters=max_iterations)
    if E is None or mask is None:
        raise DegenerateProblemError("cv2.findEssentialMat found no essential matrix")
    inliers = mask.ravel().astype(bool)
    E = E[:3]  # several solutions may be stacked; OpenCV ranks the first best
    t = np.linalg.svd(E)[0][:, 2]  # left null vector of E = [t]_x R
    iters = min(max_iterations, required_iterations(inliers.mean(), 5, confidence))
    return RansacResult(inliers, E, t, "5pt", iters)


def ransac_8pt(x1: ArrayLike, x2: ArrayLike, threshold: float, confidence: float = 0.99,
               max_iterations: int = 1000) -> RansacResult:
    """OpenCV 8-point RANSAC (``cv2.findFundamentalMat``) on normalized coordinates.

    In normalized coordinates the fundamental matrix is an essential matrix up to its singular
    values (CPI Sec. 7.1 rejects temporal and stereo outliers this way).
    """
    m1, m2 = _check_pair(x1, x2, None)
    if len(m1) < 8:
        raise DegenerateProblemError(f"8-point RANSAC needs >= 8 correspondences, got {len(m1)}")
    F, mask = cv2.findFundamentalMat(m1[:, :2], m2[:, :2], cv2.FM_RANSAC, threshold, confidence,
                                     max_iterations)
    if F is None or mask is None:
        raise DegenerateProblemError("cv2.findFundamentalMat found no fundamental matrix")
    inliers = mask.ravel().astype(bool)
    F = F[:3]
    iters = min(max_iterations, required_iterations(inliers.mean(), 8, confidence))
    return RansacResult(inliers, F, np.linalg.svd(F)[0][:, 2], "8pt", iters)


def camera_rotation(dR: ArrayLike, T_BC: ArrayLike) -> Array:
    """Camera rotation ``R_{C_{k+1} C_k}`` (view k to view k+1) from a body rotation.

    ``dR = R_{B_k B_{k+1}}`` is the preintegrated gyroscope rotation of CPI eq. 53 (what
    ``vinkit.imu.preintegrate(...).dR`` returns); ``T_BC`` is the camera pose in the body frame.
    Returns ``R_BC^T dR^T R_BC``, the ``R_21`` that :func:`ransac_2pt` expects.
    """
    R_BC = np.asarray(T_BC, dtype=float)[:3, :3]
    return R_BC.T @ np.asarray(dR, dtype=float).T @ R_BC


def consistent_tracks(xy: ArrayLike, R_next_prev: list[Array], threshold: float, seed: int | None = 0) -> np.ndarray:
    """Tracks consistent with the gyroscope's rotations over a window of images (FnT Sec. 4.3.2).

    Args:
        xy: (n_i, N, 2) undistorted normalized coordinates of N tracks in n_i images.
        R_next_prev: the n_i - 1 camera rotations ``R_{C_{j+1} C_j}`` (e.g. from
            :func:`vinkit.vision.frontend.gyro_camera_rotations`).
        threshold: Sampson distance limit [normalized units = pixels / focal length].

    Returns:
        (N,) bool: tracks that are 2-point-RANSAC inliers (:func:`ransac_2pt`) in every
        consecutive pair of images; one wrong association anywhere removes the track.
    """
    xy = np.asarray(xy, dtype=float)
    if xy.ndim != 3 or xy.shape[2] != 2 or len(R_next_prev) != xy.shape[0] - 1:
        raise VinkitError(f"expected (n_i, N, 2) tracks and n_i - 1 rotations, got {xy.shape} and "
                          f"{len(R_next_prev)}")
    keep = np.ones(xy.shape[1], bool)
    if xy.shape[1] < 2:
        return keep
    for j, R in enumerate(R_next_prev):
        keep &= ransac_2pt(xy[j], xy[j + 1], R, threshold, seed=seed).inliers
    return keep
