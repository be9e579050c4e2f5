"""Compiled kernels of the renderer: per-pixel ray-rectangle intersection and trilinear texturing.

Everything is in the camera frame C of one image. The ray of pixel ``(u, v)`` is ``d = (x, y, 1)``
with ``(x, y)`` its *undistorted* normalized coordinates (exact inverse of the lens model,
:meth:`vinkit.vision.camera.CameraModel.undistort`), so the ray parameter ``t`` of a hit is its
depth ``z_C``. A rectangle (:class:`~vinkit.render.scene.Quad`) in C has corner ``o``, unit edges
``e_u, e_v``, normal ``n`` and size ``L_u x L_v``; the ray hits its plane at

    t = (n . o) / (n . d),   with in-plane coordinates  a = t (e_u . d) - e_u . o,  b = t (e_v . d) - e_v . o,

inside when ``0 <= a <= L_u`` and ``0 <= b <= L_v``. The rectangle is seen only from its front
(``n . o < 0``: the camera is on the side ``n`` points to).

To test only the pixels a rectangle can cover, :func:`quad_bounds` clips it to the camera's
view frustum (a little wider than the image), samples the clipped outline, projects it through the
lens distortion and takes the pixel bounding box; :func:`zbuffer` then keeps the nearest hit per
pixel. :func:`shade` samples the textures trilinearly from their mip pyramids, the level chosen
from the pixel's footprint on the rectangle, ``t * w_px / |n . d|`` [m] (``w_px``: the pixel's
width in normalized coordinates, from the ray table, so distortion is accounted for): level
``l`` with ``2^l <= footprint / texel < 2^(l+1)``, blended towards ``l + 1`` linearly in that
ratio. The
per-image kernels release the GIL, so that PNG encoding in another thread overlaps them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Columns of the camera-frame rectangle table (Q, 14).
O, EU, EV, N, LU, LV = 0, 3, 6, 9, 12, 13
#: Lens models of the kernels.
LENS_NONE, LENS_RADTAN, LENS_EQUI = 0, 1, 2
#: Nearest depth that is rendered [m].
Z_NEAR = 1e-3
#: Points per clipped edge when bounding a rectangle in the image.
_EDGE_SAMPLES = 24


@njit(cache=True)
def distort_point(x: float, y: float, lens: int, k: np.ndarray) -> tuple[float, float]:
    """Distorted normalized coordinates of ``(x, y)`` (:mod:`vinkit.vision.camera` formulas)."""
    if lens == LENS_RADTAN:
        r2 = x * x + y * y
        c = 1.0 + k[0] * r2 + k[1] * r2 * r2
        return (c * x + 2.0 * k[2] * x * y + k[3] * (r2 + 2.0 * x * x),
                c * y + k[2] * (r2 + 2.0 * y * y) + 2.0 * k[3] * x * y)
    if lens == LENS_EQUI:
        r = np.sqrt(x * x + y * y)
        if r < 1e-15:
            return x, y
        th = np.arctan(r)
        t2 = th * th
        thd = th * (1.0 + k[0] * t2 + k[1] * t2 * t2 + k[2] * t2 ** 3 + k[3] * t2 ** 4)
        return thd / r * x, thd / r * y
    return x, y


@njit(cache=True)
def _clip(poly: np.ndarray, n: int, a: float, b: float, c: float, d: float) -> tuple[np.ndarray, int]:
    """Sutherland–Hodgman: the part of polygon ``poly[:n]`` (camera frame) with
    ``a x + b y + c z + d >= 0``, and its vertex count."""
    out = np.empty((poly.shape[0], 3))
    m = 0
    for i in range(n):
        p, q = poly[i], poly[(i + 1) % n]
        dp = a * p[0] + b * p[1] + c * p[2] + d
        dq = a * q[0] + b * q[1] + c * q[2] + d
        if dp >= 0.0:
            out[m] = p
            m += 1
        if (dp >= 0.0) != (dq >= 0.0):
            s = dp / (dp - dq)
            out[m] = p + s * (q - p)
            m += 1
    return out, m


@njit(cache=True)
def quad_bounds(qc: np.ndarray, frustum: np.ndarray, K: np.ndarray, lens: int, k: np.ndarray,
                width: int, height: int) -> np.ndarray:
    """Pixel boxes ``[u0, u1) x [v0, v1)`` (Q, 4) each rectangle of ``qc`` can cover; ``u1 = u0``
    when it is culled (seen from behind, or outside the frustum ``x_min, x_max, y_min, y_max``)."""
    Q = qc.shape[0]
    out = np.zeros((Q, 4), np.int64)
    xmin, xmax, ymin, ymax = frustum[0], frustum[1], frustum[2], frustum[3]
    for q in range(Q):
        o, eu, ev, nrm = qc[q, O:O + 3], qc[q, EU:EU + 3], qc[q, EV:EV + 3], qc[q, N:N + 3]
        if nrm[0] * o[0] + nrm[1] * o[1] + nrm[2] * o[2] >= 0.0:
            continue
        poly = np.empty((12, 3))
        poly[0] = o
        poly[1] = o + qc[q, LU] * eu
        poly[2] = o + qc[q, LU] * eu + qc[q, LV] * ev
        poly[3] = o + qc[q, LV] * ev
        n = 4
        # z >= Z_NEAR, then the four side planes x <= xmax z, x >= xmin z, y <= ymax z, y >= ymin z.
        for a, b, c, d in ((0.0, 0.0, 1.0, -Z_NEAR), (-1.0, 0.0, xmax, 0.0), (1.0, 0.0, -xmin, 0.0),
                           (0.0, -1.0, ymax, 0.0), (0.0, 1.0, -ymin, 0.0)):
            poly, n = _clip(poly, n, a, b, c, d)
            if n == 0:
                break
        if n == 0:
            continue
        u0, u1, v0, v1 = 1e18, -1e18, 1e18, -1e18
        for i in range(n):
            p, r = poly[i], poly[(i + 1) % n]
            for s in range(_EDGE_SAMPLES):
                w = s / _EDGE_SAMPLES
                P = p + w * (r - p)
                xd, yd = distort_point(P[0] / P[2], P[1] / P[2], lens, k)
                u = K[0, 0] * xd + K[0, 2]
                v = K[1, 1] * yd + K[1, 2]
                u0, u1, v0, v1 = min(u0, u), max(u1, u), min(v0, v), max(v1, v)
        out[q, 0] = max(0, int(np.floor(u0)) - 2)
        out[q, 1] = min(width, int(np.ceil(u1)) + 3)
        out[q, 2] = max(0, int(np.floor(v0)) - 2)
        out[q, 3] = min(height, int(np.ceil(v1)) + 3)
        if out[q, 1] <= out[q, 0] or out[q, 3] <= out[q, 2]:
            out[q, 1] = out[q, 0]
    return out


@njit(cache=True)
def _hit(qc: np.ndarray, q: int, x: float, y: float) -> tuple[float, float, float]:
    """Depth ``t`` and in-plane ``(a, b)`` of ray ``(x, y, 1)`` on rectangle ``q``; ``t = inf``
    when it misses."""
    den = qc[q, N] * x + qc[q, N + 1] * y + qc[q, N + 2]
    if den >= -1e-15:  # seen from behind or edge-on
        return np.inf, 0.0, 0.0
    t = (qc[q, N] * qc[q, O] + qc[q, N + 1] * qc[q, O + 1] + qc[q, N + 2] * qc[q, O + 2]) / den
    if t <= Z_NEAR:
        return np.inf, 0.0, 0.0
    a = t * (qc[q, EU] * x + qc[q, EU + 1] * y + qc[q, EU + 2]) - (
        qc[q, EU] * qc[q, O] + qc[q, EU + 1] * qc[q, O + 1] + qc[q, EU + 2] * qc[q, O + 2])
    if a < 0.0 or a > qc[q, LU]:
        return np.inf, 0.0, 0.0
    b = t * (qc[q, EV] * x + qc[q, EV + 1] * y + qc[q, EV + 2]) - (
        qc[q, EV] * qc[q, O] + qc[q, EV + 1] * qc[q, O + 1] + qc[q, EV + 2] * qc[q, O + 2])
    if b < 0.0 or b > qc[q, LV]:
        return np.inf, 0.0, 0.0
    return t, a, b


@njit(cache=True, nogil=True)
def zbuffer(xs: np.ndarray, ys: np.ndarray, qc: np.ndarray, bounds: np.ndarray, depth: np.ndarray,
            qid: np.ndarray, A: np.ndarray, B: np.ndarray) -> None:
    """Nearest hit per pixel of the ray table ``xs, ys`` (H, W): ``depth`` (inf where nothing is
    hit), rectangle ``qid`` (-1) and in-plane ``A, B`` [m], all written in place (the same test
    as :func:`_hit`, with the rectangle's constants hoisted out of the pixel loop)."""
    depth[:] = np.inf
    qid[:] = -1
    for q in range(qc.shape[0]):
        n0, n1, n2 = qc[q, N], qc[q, N + 1], qc[q, N + 2]
        e0, e1, e2 = qc[q, EU], qc[q, EU + 1], qc[q, EU + 2]
        f0, f1, f2 = qc[q, EV], qc[q, EV + 1], qc[q, EV + 2]
        no = n0 * qc[q, O] + n1 * qc[q, O + 1] + n2 * qc[q, O + 2]
        eo = e0 * qc[q, O] + e1 * qc[q, O + 1] + e2 * qc[q, O + 2]
        fo = f0 * qc[q, O] + f1 * qc[q, O + 1] + f2 * qc[q, O + 2]
        lu, lv = qc[q, LU], qc[q, LV]
        for v in range(bounds[q, 2], bounds[q, 3]):
            for u in range(bounds[q, 0], bounds[q, 1]):
                x, y = xs[v, u], ys[v, u]
                den = n0 * x + n1 * y + n2
                if den >= -1e-15:
                    continue
                t = no / den
                if t <= Z_NEAR or t >= depth[v, u]:
                    continue
                a = t * (e0 * x + e1 * y + e2) - eo
                b = t * (f0 * x + f1 * y + f2) - fo
                if a < 0.0 or a > lu or b < 0.0 or b > lv:
                    continue
                depth[v, u] = t
                qid[v, u] = q
                A[v, u] = a
                B[v, u] = b


@njit(cache=True)
def cast_rays(x: np.ndarray, y: np.ndarray, qc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Depth (N,) and rectangle index (N,) of the nearest hit of each ray ``(x_i, y_i, 1)`` (inf, -1
    when it hits nothing): the ground truth of what any (sub-)pixel sees."""
    n = x.shape[0]
    depth = np.full(n, np.inf)
    qid = np.full(n, -1, np.int64)
    for i in range(n):
        for q in range(qc.shape[0]):
            t, _, _ = _hit(qc, q, x[i], y[i])
            if t < depth[i]:
                depth[i] = t
                qid[i] = q
    return depth, qid


@njit(cache=True, fastmath=True, inline="always")
def _bilinear(data: np.ndarray, base: int, size: int, s: float, r: float) -> float:
    """Wrapped bilinear lookup at texel coordinates ``(s, r)`` (texel centres at integers); ``size``
    is a power of two, so the wrap is a bit mask (also for negative indices)."""
    i0 = int(np.floor(s))
    j0 = int(np.floor(r))
    fs = s - i0
    fr = r - j0
    mask = size - 1
    i1 = (i0 + 1) & mask
    j1 = (j0 + 1) & mask
    i0 &= mask
    j0 &= mask
    a = data[base + j0 * size + i0] * (1.0 - fs) + data[base + j0 * size + i1] * fs
    b = data[base + j1 * size + i0] * (1.0 - fs) + data[base + j1 * size + i1] * fs
    return a * (1.0 - fr) + b * fr


@njit(cache=True, fastmath=True, nogil=True)
def shade(xs: np.ndarray, ys: np.ndarray, wpx: np.ndarray, depth: np.ndarray, qid: np.ndarray,
          A: np.ndarray, B: np.ndarray, qc: np.ndarray, qtex: np.ndarray, qtexel: np.ndarray,
          qoff: np.ndarray, qalb: np.ndarray, data: np.ndarray, offsets: np.ndarray, size: int,
          out: np.ndarray) -> None:
    """Radiance (H, W) in [0, 1] of every pixel: albedo x trilinear texture sample (module
    docstring); 0 where nothing is hit."""
    n_levels = offsets.shape[1]
    H, W = depth.shape
    for v in range(H):
        for u in range(W):
            q = qid[v, u]
            if q < 0:
                out[v, u] = 0.0
                continue
            x, y = xs[v, u], ys[v, u]
            ndot = abs(qc[q, N] * x + qc[q, N + 1] * y + qc[q, N + 2])
            texel = qtexel[q]
            footprint = depth[v, u] * wpx[v, u] / max(ndot, 1e-6)
            # Level l0 with 2^l0 <= footprint / texel < 2^(l0 + 1), blended towards l0 + 1
            # linearly in the ratio: continuous and monotonic like log2, at a fraction of its cost.
            ratio = footprint / texel
            l0 = 0
            scale0 = 1.0
            while ratio >= 2.0 * scale0 and l0 < n_levels - 1:
                scale0 *= 2.0
                l0 += 1
            l1 = min(l0 + 1, n_levels - 1)
            f = min(max(ratio / scale0 - 1.0, 0.0), 1.0) if l1 > l0 else 0.0
            s = A[v, u] / texel + qoff[q, 0]
            r = B[v, u] / texel + qoff[q, 1]
            t = qtex[q]
            sc = 1.0 / scale0
            c = _bilinear(data, offsets[t, l0], size >> l0, s * sc - 0.5, r * sc - 0.5)
            if f > 1e-3:  # magnified (level 0) pixels need no second level
                sc *= 0.5
                c = c * (1.0 - f) + f * _bilinear(data, offsets[t, l1], size >> l1, s * sc - 0.5, r * sc - 0.5)
            out[v, u] = qalb[q] * c


@njit(cache=True, fastmath=True, nogil=True)
def expose(radiance: np.ndarray, offset: float, scale: float, noise: np.ndarray, sigma: float,
           out: np.ndarray) -> None:
    """``uint8`` image ``round(offset + scale L + sigma n)`` clipped to [0, 255] (``noise`` n is
    ignored when ``sigma`` is 0), written to ``out``."""
    H, W = radiance.shape
    for v in range(H):
        for u in range(W):
            dn = offset + scale * radiance[v, u]
            if sigma > 0.0:
                dn += sigma * noise[v, u]
            out[v, u] = np.uint8(min(max(np.floor(dn + 0.5), 0.0), 255.0))
