"""Direct (photometric) alignment of a frame against a stereo keyframe (CPI Sec. 5.2, eq. 112-124).

The unknown is the pose of the query camera ``Q`` (the paper's ``C_2``) in the keyframe camera
``K`` (``C_1``), ``T_KQ = (R_KQ, p_KQ)``, both rectified left cameras
(:class:`~vinkit.vision.direct.stereo.StereoRig`). Its error state is vinkit's right
perturbation ``R_KQ = R_KQ_hat Exp(dtheta)``, ``p_KQ = p_KQ_hat + dp`` (``dp`` in K); the paper's
JPL ``q_C2C1`` with a left error is the same rotation with the same ``dtheta``
(``../shared/CONVENTIONS.md``), and its ``C1 p_C2`` is ``p_KQ``, so eq. 121-122 hold unchanged.

For every selected keyframe pixel ``f`` with 3-D point ``p_K`` the query point is
``p_Q = R_KQ^T (p_K - p_KQ)`` and the residual ``e_f = I_Q(pi(p_Q)) - I_K(f)`` (eq. 112), with the
variance ``sigma_r^2 = 2 sigma_int^2 + (de_f/dd)^2 sigma_d^2`` (eq. 114-115, ``d`` the disparity:
``p_K = z K^-1 [u v 1]``, ``z = f b / d``, so ``d p_Q / d d = -R_KQ^T p_K / d``). The cost is the
Huber cost of ``v_f = e_f^2 / sigma_r^2`` (eq. 113), minimized coarse-to-fine over the pyramid by
Levenberg-Marquardt on the normal equations (eq. 118) with the weights of eq. 119-120 and the
Jacobian of eq. 121, ``J_f = [I_x I_y] H_proj [[p_Q]_x, -R_KQ^T]``. After convergence at the
finest level the covariance of the estimate is ``Sigma_c = (sum w_f J_f^T J_f)^-1`` (eq. 122);
:func:`camera_to_imu` moves the estimate and its covariance to the IMU frames (eq. 123-124).

Eq. 122 treats every pixel residual as independent. Two things it leaves out are given with it:
``Alignment.cov_keyframe`` / ``cov_query``, the parts of the covariance that come from the keyframe
(its pixel noise, half of eq. 114's ``2 sigma_int^2``, and its disparities, eq. 115) and from the
query image; every alignment against one keyframe shares the first, which the graph must not count
once per frame (:meth:`vinkit.estimation.direct.graph.DirectGraph.add_relative`). Both are
inflated by :func:`cluster_inflation`, the cluster-robust (sandwich) estimate of what residual
errors shared by nearby pixels add. Measured on 600 tracking alignments of a rendered V1_01
sequence at full resolution, the NEES against the true relative pose has median 6.7 and mean 8.6
(6 dof: 5.35 and 6; 8.3 and 10.6 on udel_gore; ``scripts/direct_covariance_check.py``).

The residuals, weights and Jacobians of one estimate are one compiled (numba) pass over the pixels
(:func:`_evaluate`; :func:`_evaluate_numpy` is the same in numpy array operations and the reference
it is tested against), a bilinear gather of the image and its gradients per pixel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from vinkit.geometry.so3 import Array, Exp, skew
from vinkit.vision.direct.stereo import Keyframe, KeyframeLevel, bilinear, gradients, pyramid


@dataclass(frozen=True)
class AlignConfig:
    """Alignment settings.

    Attributes:
        huber_k: Huber parameter ``k`` of eq. 113 (in units of ``sigma_r``).
        max_iterations: LM iterations per pyramid level at most.
        finest_level: the finest pyramid level aligned (0: full resolution).
        min_pixels: fewer valid pixels than this at a level is a failure.
        lambda0: initial LM damping ``lambda`` of eq. 118.
        step_tol: stop when the update is below this (rad, and m divided by the median depth).
        outside_cost: Huber cost charged for a pixel that leaves the image, in ``v`` units, so
            that costs of different estimates are comparable.
        rotation_first: at the coarsest level with pixels solve for the rotation alone first (it moves the
            image most and its basin is the widest), then for the full pose.
        cluster_tiles: tiles across the image width of :func:`cluster_inflation`.
    """

    huber_k: float = 2.0
    max_iterations: int = 30
    finest_level: int = 0
    min_pixels: int = 60
    lambda0: float = 1e-3
    step_tol: float = 1e-6
    outside_cost: float = 16.0
    rotation_first: bool = True
    cluster_tiles: int = 8


@dataclass(frozen=True)
class Alignment:
    """Result of :func:`align`.

    Attributes:
        R_KQ, p_KQ: the pose of the query camera in the keyframe camera [-, m].
        cov: 6x6 covariance of ``[dtheta, dp]`` (eq. 122) [rad^2, m^2].
        ok: converged at every level with enough pixels.
        n_pixels: pixels in view at the finest level.
        inlier_fraction: fraction of the finest level's pixels in view with ``v_f < k^2`` (the
            photometric-residual test).
        mean_v: mean ``v_f`` of the inliers (1 for residuals that follow their variance).
        iterations: LM iterations summed over the levels.
        cov_keyframe, cov_query: the parts of the estimate's covariance [rad^2, m^2] that the
            keyframe's errors (its pixel noise, half of eq. 114's ``2 sigma_int^2``, and its
            disparities, eq. 115) and the query image's noise cause; every alignment against the same
            keyframe shares the first. Their sum is eq. 122's ``cov`` inflated by the
            cluster-robust factor of :func:`cluster_inflation` (module docstring).
    """

    R_KQ: Array
    p_KQ: Array
    cov: Array
    ok: bool
    n_pixels: int
    inlier_fraction: float
    mean_v: float
    iterations: int
    cov_keyframe: Array | None = None
    cov_query: Array | None = None

    @property
    def cov_total(self) -> Array:
        """``cov_keyframe + cov_query``: the covariance of this estimate alone [rad^2, m^2]."""
        return self.cov_keyframe + self.cov_query

    @property
    def T_KQ(self) -> Array:
        """4x4 ``T_KQ``."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.R_KQ, self.p_KQ
        return T


class QueryFrame:
    """A rectified query image prepared for alignment: per level the image and its gradients
    stacked as one 3-channel image (sampled by one bilinear gather)."""

    def __init__(self, image: np.ndarray, levels: int):
        self.levels = []
        for img in pyramid(image, levels):
            gx, gy = gradients(img)
            self.levels.append(np.ascontiguousarray(np.dstack([img, gx, gy]), dtype=np.float64))


@dataclass
class _Eval:
    """Residuals of one level at one estimate."""

    cost: float
    valid: np.ndarray
    e: np.ndarray
    v: np.ndarray
    w: np.ndarray
    J: np.ndarray
    var: np.ndarray


def huber_weight(v: np.ndarray, k: float) -> np.ndarray:
    """``d gamma / d v`` of the Huber cost (eq. 120) of squared normalized residuals ``v``."""
    return np.where(v < k * k, 1.0, k / np.sqrt(np.maximum(v, k * k)))


def huber_cost(v: np.ndarray, k: float) -> np.ndarray:
    """Huber cost ``gamma(v)`` (eq. 113) of squared normalized residuals ``v``."""
    return np.where(v < k * k, v, 2.0 * k * np.sqrt(np.maximum(v, 0.0)) - k * k)


def residual_variance(gH: np.ndarray, R_KQ: Array, kl: KeyframeLevel) -> np.ndarray:
    """``sigma_r^2`` (eq. 114-115) of each pixel, ``gH = [I_x I_y] H_proj`` (N, 3) at the
    current estimate: ``de/dd = gH . (-R_KQ^T p_K / d)``."""
    de_dd = -np.einsum("ij,ij->i", gH, kl.points @ R_KQ) / kl.disparity
    return 2.0 * kl.sigma_int ** 2 + de_dd ** 2 * kl.var_disparity


def _project(kl: KeyframeLevel, R: Array, p: Array) -> tuple[Array, Array, Array, np.ndarray]:
    """The keyframe points in a camera at ``T_KQ = (R, p)``: ``p_Q`` (N, 3), pixels ``u``, ``v``
    and whether each is in front and inside the image."""
    c = kl.cam
    pQ = (kl.points - p) @ R  # rows of R^T (p_K - p_KQ)
    z = pQ[:, 2]
    zs = np.where(z > 1e-3, z, 1.0)
    u = c.f * pQ[:, 0] / zs + c.cu
    v = c.f * pQ[:, 1] / zs + c.cv
    return pQ, u, v, (z > 1e-3) & (u >= 0) & (u <= c.width - 1) & (v >= 0) & (v <= c.height - 1)


@njit(cache=True)
def _evaluate_kernel(points, intensity, disparity, var_disparity, query, f, cu, cv, width, height, sigma_int,
                     R, p, huber_k, outside_cost, jacobian):  # pragma: no cover - compiled
    """One pass over the pixels of :func:`_evaluate_numpy` (the same arithmetic, pixel by pixel)."""
    n = points.shape[0]
    h, w_img = query.shape[0], query.shape[1]
    e = np.zeros(n)
    vf = np.full(n, outside_cost)
    wt = np.zeros(n)
    J = np.zeros((n, 6))
    var_all = np.zeros(n)
    valid = np.zeros(n, dtype=np.bool_)
    k2 = huber_k * huber_k
    cost = 0.0
    s2 = 2.0 * sigma_int * sigma_int
    for i in range(n):
        d0, d1, d2 = points[i, 0] - p[0], points[i, 1] - p[1], points[i, 2] - p[2]
        x = R[0, 0] * d0 + R[1, 0] * d1 + R[2, 0] * d2  # R^T (p_K - p_KQ)
        y = R[0, 1] * d0 + R[1, 1] * d1 + R[2, 1] * d2
        z = R[0, 2] * d0 + R[1, 2] * d1 + R[2, 2] * d2
        zs = z if z > 1e-3 else 1.0
        u = f * x / zs + cu
        v = f * y / zs + cv
        if not (z > 1e-3 and u >= 0 and u <= width - 1 and v >= 0 and v <= height - 1):
            cost += 2.0 * huber_k * np.sqrt(outside_cost) - k2 if outside_cost >= k2 else outside_cost
            continue
        valid[i] = True
        # bilinear gather of (I, I_x, I_y), as :func:`~vinkit.vision.direct.stereo.bilinear`
        uc = min(max(u, 0.0), w_img - 1.0)
        vc = min(max(v, 0.0), h - 1.0)
        x0 = min(int(uc), w_img - 2)
        y0 = min(int(vc), h - 2)
        fx, fy = uc - x0, vc - y0
        sv = np.empty(3)
        for c in range(3):
            top = query[y0, x0, c] * (1.0 - fx) + query[y0, x0 + 1, c] * fx
            bottom = query[y0 + 1, x0, c] * (1.0 - fx) + query[y0 + 1, x0 + 1, c] * fx
            sv[c] = top * (1.0 - fy) + bottom * fy
        iz = 1.0 / z
        gx, gy = sv[1], sv[2]
        g0 = f * gx * iz
        g1 = f * gy * iz
        g2 = -f * (gx * x + gy * y) * iz * iz
        # eq. 115: de/dd = gH . (-R^T p_K / d)
        P0, P1, P2 = points[i, 0], points[i, 1], points[i, 2]
        r0 = R[0, 0] * P0 + R[1, 0] * P1 + R[2, 0] * P2
        r1 = R[0, 1] * P0 + R[1, 1] * P1 + R[2, 1] * P2
        r2 = R[0, 2] * P0 + R[1, 2] * P1 + R[2, 2] * P2
        de_dd = -(g0 * r0 + g1 * r1 + g2 * r2) / disparity[i]
        var = s2 + de_dd * de_dd * var_disparity[i]
        var_all[i] = var
        ei = sv[0] - intensity[i]
        e[i] = ei
        vi = ei * ei / var
        vf[i] = vi
        if vi < k2:
            wt[i] = 1.0 / var
            cost += vi
        else:
            wt[i] = huber_k / np.sqrt(max(vi, k2)) / var
            cost += 2.0 * huber_k * np.sqrt(max(vi, 0.0)) - k2
        if jacobian:
            J[i, 0] = g1 * z - g2 * y  # gH x p_Q
            J[i, 1] = g2 * x - g0 * z
            J[i, 2] = g0 * y - g1 * x
            for r in range(3):  # -(R gH)
                J[i, 3 + r] = -(R[r, 0] * g0 + R[r, 1] * g1 + R[r, 2] * g2)
    return cost, valid, e, vf, wt, J, var_all


def _evaluate(kl: KeyframeLevel, query: np.ndarray, R: Array, p: Array, cfg: AlignConfig,
              jacobian: bool) -> _Eval:
    """Residuals (eq. 112), weights (eq. 119) and Jacobians (eq. 121) at ``(R_KQ, p_KQ)``: one
    compiled pass over the pixels (:func:`_evaluate_numpy` is the same in array operations)."""
    c = kl.cam
    cost, valid, e, vf, w, J, var = _evaluate_kernel(
        kl.points, kl.intensity, kl.disparity, kl.var_disparity, query, float(c.f), float(c.cu), float(c.cv),
        float(c.width), float(c.height), float(kl.sigma_int), np.ascontiguousarray(R, dtype=np.float64),
        np.ascontiguousarray(p, dtype=np.float64), float(cfg.huber_k), float(cfg.outside_cost), bool(jacobian))
    return _Eval(float(cost), valid, e, vf, w, J, var)


def _evaluate_numpy(kl: KeyframeLevel, query: np.ndarray, R: Array, p: Array, cfg: AlignConfig,
              jacobian: bool) -> _Eval:
    """:func:`_evaluate` in numpy array operations: the reference its kernel is tested against."""
    c = kl.cam
    pQ, u, v, valid = _project(kl, R, p)
    n = len(pQ)
    e = np.zeros(n)
    vf = np.full(n, cfg.outside_cost)
    w = np.zeros(n)
    J = np.zeros((n, 6))
    var_all = np.zeros(n)
    if valid.any():
        s = bilinear(query, u[valid], v[valid]).astype(float)
        q = pQ[valid]
        iz = 1.0 / q[:, 2]
        gx, gy = s[:, 1], s[:, 2]
        # [I_x I_y] H_proj, H_proj = f/z [[1, 0, -x/z], [0, 1, -y/z]] (eq. 121)
        gH = np.column_stack([c.f * gx * iz, c.f * gy * iz, -c.f * (gx * q[:, 0] + gy * q[:, 1]) * iz * iz])
        sub = KeyframeLevel(c, kl.uv[valid], kl.points[valid], kl.intensity[valid], kl.disparity[valid],
                            kl.var_disparity[valid], kl.sigma_int, kl.image)
        var = residual_variance(gH, R, sub)
        var_all[valid] = var
        e[valid] = s[:, 0] - kl.intensity[valid]
        vf[valid] = e[valid] ** 2 / var
        w[valid] = huber_weight(vf[valid], cfg.huber_k) / var
        if jacobian:
            J[valid, :3] = np.cross(gH, q)
            J[valid, 3:] = -(gH @ R.T)
    cost = float(huber_cost(vf, cfg.huber_k).sum())
    return _Eval(cost, valid, e, vf, w, J, var_all)


def _normal(ev: _Eval) -> tuple[np.ndarray, np.ndarray]:
    """``sum w J^T J`` and ``sum w J^T e`` of eq. 118."""
    Jw = ev.J * ev.w[:, None]
    return Jw.T @ ev.J, Jw.T @ ev.e


def _align_level(kl: KeyframeLevel, query: np.ndarray, R: Array, p: Array, cfg: AlignConfig, dof: int = 6
                 ) -> tuple[Array, Array, _Eval, bool, int]:
    """LM on one level (eq. 118) from ``(R, p)``: the estimate, its last evaluation, converged,
    iterations. ``dof=3`` solves for the rotation alone (translation held)."""
    ev = _evaluate(kl, query, R, p, cfg, True)
    lam = cfg.lambda0
    scale = float(np.median(kl.points[:, 2])) if len(kl.points) else 1.0
    it = 0
    converged = False
    while it < cfg.max_iterations:
        if ev.valid.sum() < cfg.min_pixels:
            return R, p, ev, False, it
        H, b = _normal(ev)
        it += 1
        while True:
            A = H[:dof, :dof] + lam * np.diag(np.diag(H[:dof, :dof]))
            delta = np.zeros(6)
            try:
                delta[:dof] = -np.linalg.solve(A, b[:dof])
            except np.linalg.LinAlgError:
                return R, p, ev, False, it
            R_new, p_new = R @ Exp(delta[:3]), p + delta[3:]
            trial = _evaluate(kl, query, R_new, p_new, cfg, True)
            if trial.cost <= ev.cost:
                R, p, ev = R_new, p_new, trial
                lam = max(lam / 10.0, 1e-7)
                break
            lam *= 10.0
            if lam > 1e6:
                return R, p, ev, True, it  # no descent left: at a minimum
        if np.linalg.norm(delta[:3]) < cfg.step_tol and np.linalg.norm(delta[3:]) < cfg.step_tol * scale:
            converged = True
            break
    return R, p, ev, converged or it >= cfg.max_iterations, it


def align(keyframe: Keyframe, query: QueryFrame, R_KQ: Array, p_KQ: Array, config: AlignConfig = AlignConfig()
          ) -> Alignment:
    """Align ``query`` against ``keyframe`` from the initial guess ``T_KQ`` (module docstring).

    Args:
        keyframe: :func:`~vinkit.vision.direct.stereo.make_keyframe` of the keyframe's pair.
        query: the query frame's rectified left image (:class:`QueryFrame`, as many levels).
        R_KQ, p_KQ: initial pose of the query camera in the keyframe camera [-, m].
        config: :class:`AlignConfig`.

    Returns:
        :class:`Alignment`: the estimate, the covariance of eq. 122 and the photometric statistics.
    """
    R, p = np.array(R_KQ, float), np.array(p_KQ, float)
    ok, iters = True, 0
    ev = None
    top = min(len(keyframe.levels), len(query.levels)) - 1
    for lv in range(top, config.finest_level - 1, -1):
        kl = keyframe.levels[lv]
        if kl is None or len(kl.points) < config.min_pixels:
            # a coarse level without enough pixels (far scenes: disparities below
            # ``DepthConfig.min_disparity`` there) is skipped; only the finest one is required
            ok &= lv != config.finest_level
            continue
        if ev is None and config.rotation_first:
            R, p, ev, _, it = _align_level(kl, query.levels[lv], R, p, config, dof=3)
            iters += it
        R, p, ev, conv, it = _align_level(kl, query.levels[lv], R, p, config)
        iters += it
        ok &= conv
    if ev is None:
        return Alignment(R, p, np.full((6, 6), np.nan), False, 0, 0.0, np.inf, iters)
    H, _ = _normal(ev)
    n_valid = int(ev.valid.sum())
    try:
        cov = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        cov, ok = np.full((6, 6), np.nan), False
    ok &= n_valid >= config.min_pixels and bool(np.all(np.isfinite(cov)))
    inl = ev.valid & (ev.v < config.huber_k ** 2)
    frac = float(inl.sum() / max(n_valid, 1))
    mean_v = float(ev.v[inl].mean()) if inl.any() else np.inf
    cov = 0.5 * (cov + cov.T)
    if not ok:
        return Alignment(R, p, cov, False, n_valid, frac, mean_v, iters, cov / 2, cov / 2)
    kappa = cluster_inflation(ev, keyframe.levels[config.finest_level], cov, config.cluster_tiles)
    cov_k, cov_q = _split_covariance(ev, cov, keyframe.levels[config.finest_level].sigma_int)
    return Alignment(R, p, cov, True, n_valid, frac, mean_v, iters, kappa * cov_k, kappa * cov_q)


def _split_covariance(ev: _Eval, cov: Array, sigma_int: float) -> tuple[Array, Array]:
    """Eq. 122's covariance split by the source of each pixel's residual variance (eq. 114-115):
    ``H^-1 (sum w_f^2 s_f J_f^T J_f) H^-1`` with ``s_f = sigma_r^2 - sigma_int^2`` (keyframe pixel
    and disparity) and ``s_f = sigma_int^2`` (query pixel); the two add up to ``cov`` where the Huber
    weight is 1."""
    m = ev.valid
    J, w, var = ev.J[m], ev.w[m], ev.var[m]
    parts = []
    for s in (var - sigma_int ** 2, np.full(len(var), sigma_int ** 2)):
        Jw = J * (w * np.sqrt(s))[:, None]
        c = cov @ (Jw.T @ Jw) @ cov
        parts.append(0.5 * (c + c.T))
    return parts[0], parts[1]


def cluster_inflation(ev: _Eval, kl: KeyframeLevel, cov: Array, tiles: int) -> float:
    """Factor ``max(1, tr(C H) / 6)`` by which the cluster-robust (sandwich) covariance
    ``C = H^-1 (n/(n-1) sum_c g_c g_c^T) H^-1`` exceeds eq. 122's ``H^-1`` on average, ``g_c =
    sum_{f in c} w_f e_f J_f^T`` (the gradient of eq. 118) summed over the pixels of square tiles
    ``c`` of the keyframe image (``tiles`` across its width; ``n`` tiles with pixels).

    Eq. 122 assumes independent pixel residuals; residual errors shared by nearby pixels (bilinear
    interpolation and aliasing of the same texture, a locally wrong depth) add up within a tile
    and show in the spread of the tile gradients, which the sandwich measures. Eq. 122 is the
    floor: where the residuals are smaller than their model the factor stays 1."""
    side = kl.cam.width / tiles
    m = ev.valid
    uv = kl.uv[m]
    tile = (uv[:, 1] // side).astype(np.int64) * (tiles + 1) + (uv[:, 0] // side).astype(np.int64)
    g = ev.J[m] * (ev.w[m] * ev.e[m])[:, None]
    _, inv = np.unique(tile, return_inverse=True)
    G = np.zeros((int(inv.max()) + 1, 6))
    np.add.at(G, inv, g)
    n = len(G)
    C = cov @ (G.T @ G * (n / max(n - 1, 1))) @ cov
    return float(max(1.0, np.trace(np.linalg.solve(cov, C)) / 6.0))


def camera_to_imu(R_KQ: Array, p_KQ: Array, cov: Array, T_BC: Array) -> tuple[Array, Array, Array]:
    """The relative IMU pose ``T_kj = T_BC T_KQ T_BC^-1`` and its covariance (eq. 123-124).

    Both error states are right perturbations with the position additive in the earlier frame:
    ``R_kj = R_kj_hat Exp(dtheta_i)``, ``p_kj = p_kj_hat + dp_i`` (``p`` in IMU frame k), so
    ``dtheta_i = R_BC dtheta_c`` and ``dp_i = R_BC R_KQ [R_BC^T p_BC]_x dtheta_c + R_BC dp_c``.

    Args:
        R_KQ, p_KQ: camera relative pose (query camera in the keyframe camera) [-, m].
        cov: its 6x6 covariance ``Sigma_c`` [rad^2, m^2].
        T_BC: 4x4 pose of the camera (the rectified one the alignment used) in the IMU frame.

    Returns:
        ``(R_kj, p_kj, Sigma_i)``.
    """
    R_BC, p_BC = T_BC[:3, :3], T_BC[:3, 3]
    R_kj = R_BC @ R_KQ @ R_BC.T
    p_kj = R_BC @ (p_KQ - R_KQ @ (R_BC.T @ p_BC)) + p_BC
    G = np.zeros((6, 6))
    G[:3, :3] = R_BC
    G[3:, :3] = R_BC @ R_KQ @ skew(R_BC.T @ p_BC)
    G[3:, 3:] = R_BC
    return R_kj, p_kj, G @ cov @ G.T


def predicted_overlap(keyframe: Keyframe, R_KQ: Array, p_KQ: Array) -> float:
    """Field-of-view constraint of CPI Sec. 7.2: the fraction of the keyframe's finest-level
    pixels that a camera at ``T_KQ`` (predicted, e.g. from the IMU or the graph) sees in front of it
    and inside its image."""
    kl = keyframe.finest
    return float(_project(kl, R_KQ, p_KQ)[3].mean()) if len(kl.points) else 0.0
