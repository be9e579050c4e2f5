"""Native window optimizer: landmarks eliminated analytically (Schur complement, CPI eq. 28).

The cost of the whole window (CPI eq. 107) is evaluated by compiled kernels on the arrays of the
:class:`~.window.WindowStore`, with no GTSAM object in the loop:

* every inverse-depth track (:func:`~.factors._track_kernel`, eq. 106–111, Cauchy per
  observation) with its 3-parameter landmark eliminated on the spot,
  ``S = H_pp - H_pl H_ll^-1 H_lp``, ``s = g_p - H_pl H_ll^-1 g_l``;
* the IMU factors (:func:`vinkit.imu.factor_kernel.imu_factor_kernel`, App. B), written straight
  into the dense frame system, Jacobians only when the system is built (a cost evaluation at a
  trial point skips them);
* the dense marginal prior (:class:`~.window.DensePrior`, eq. 28–35) with its Jacobian fixed at
  the first estimate.

The dense system holds only the frame states (``R, p`` of every frame, ``v, b`` of the inertial
ones: at most ~140 unknowns). The step is Gauss–Newton; a step that raises the cost is retried
with Levenberg–Marquardt damping (``lambda`` times the diagonal of the full Hessian, on ``H_ll``
before elimination and on the frame block). Landmark steps follow by back-substitution
``dl = H_ll^-1 (g_l - H_lp dp)``.

Why not GTSAM's optimizer: ``VioConfig(solver="gtsam")`` (:mod:`.reference`) runs
``gtsam.LevenbergMarquardtOptimizer`` on the same factors as Python ``CustomFactor`` s; it reaches
the same optimum (test) at several times the cost (``benchmarks/vio_bench.py`` measures both in
one run).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numba import njit

from vinkit.errors import DegenerateProblemError
from vinkit.estimation.vio.factors import _track_kernel
from vinkit.estimation.vio.window import DensePrior, TrackPack, WindowStore, put_square
from vinkit.geometry.so3 import Array
from vinkit.geometry.so3_nb import Exp_nb, Log_nb, mm, mtm
from vinkit.imu.factor_kernel import PACKED_SIZE, imu_factor_kernel

__all__ = ["WindowProblem", "optimize_window"]


@njit(cache=True)
def _normal_blocks(r, J, slot, inv_var, d_prior, cols, S, s, diag, Jc, ccols, Hlc):
    """Add one track's pose (and calibration) normal equations to ``S``, ``s`` and their
    diagonal to ``diag`` (in place); return the landmark's blocks ``H_ll`` (its prior included),
    ``H_lp`` and ``g_l``, and write ``H_lc`` to ``Hlc``: what :func:`_schur_rows` eliminates.

    ``Jc`` (2N, C) is the track's calibration Jacobian (C = 0 without calibration states), its
    columns at the rows ``ccols`` of ``S``; their blocks of ``S``/``s`` and the calibration part
    ``H_lc`` (3 x C) of the landmark's coupling are handled like the poses'.

    ``J`` (2N, 15) the compact Jacobian of :func:`_track_kernel`, columns ``[l, th_a, p_a, th_k,
    p_k]`` (observation ``n``'s own frame is the track's pose block ``slot[n]``, none at the anchor
    time), so ``J_p^T J_p`` goes straight into ``S`` block by block; ``cols`` maps pose
    column ``j`` to its row in ``S``; ``d_prior = l - mean`` of the landmark prior. None of this
    depends on the damping, so a damped retry at the same point repeats only :func:`_schur_rows`.
    """
    n_p = cols.shape[0]
    Hll = np.zeros((3, 3))
    gl = np.zeros(3)
    Hlp = np.zeros((3, n_p))
    # J_p^T J_p accumulated per block first (anchor x anchor, anchor x frame, frame x frame:
    # contiguous 6x6 blocks in cache), then added to S once per block.
    F = n_p // 6
    Haa = np.zeros((6, 6))
    Hak = np.zeros((F, 6, 6))
    Hkk = np.zeros((F, 6, 6))
    for n in range(slot.shape[0]):
        sn = slot[n]
        for row in (2 * n, 2 * n + 1):
            rr = r[row]
            for i in range(3):
                gl[i] -= J[row, i] * rr
                for j in range(3):
                    Hll[i, j] += J[row, i] * J[row, j]
            if sn == 0:
                continue
            for a in range(6):
                ja = J[row, 3 + a]
                jk = J[row, 9 + a]
                s[cols[a]] -= ja * rr
                s[cols[6 * sn + a]] -= jk * rr
                for i in range(3):
                    Hlp[i, a] += J[row, i] * ja
                    Hlp[i, 6 * sn + a] += J[row, i] * jk
                for b in range(6):
                    Haa[a, b] += ja * J[row, 3 + b]
                    Hak[sn, a, b] += ja * J[row, 9 + b]
                    Hkk[sn, a, b] += jk * J[row, 9 + b]
    for a in range(6):
        ca = cols[a]
        diag[ca] += Haa[a, a]
        for b in range(6):
            S[ca, cols[b]] += Haa[a, b]
    for f in range(1, F):
        for a in range(6):
            ca, ka = cols[a], cols[6 * f + a]
            diag[ka] += Hkk[f, a, a]
            for b in range(6):
                S[ca, cols[6 * f + b]] += Hak[f, a, b]
                S[cols[6 * f + b], ca] += Hak[f, a, b]
                S[ka, cols[6 * f + b]] += Hkk[f, a, b]
    if ccols.shape[0] > 0:
        _calib_blocks(r, J, slot, cols, S, s, diag, Jc, ccols, Hlc)
    for i in range(3):
        Hll[i, i] += inv_var[i]
        gl[i] -= inv_var[i] * d_prior[i]
    return Hll, Hlp, gl


@njit(cache=True)
def _schur_rows(Hll_u, Hlp, gl, Hlc, cols, ccols, lam, Mrows, mrow):
    """One track's landmark eliminated with LM damping ``lam diag(H_ll)``: with ``H_ll = L L^T``
    (3x3 Cholesky, ``Hll_u`` undamped) its part of the reduced system is the symmetric rank-3 update
    ``S -= M^T M``, ``s -= M^T m`` with ``M = L^-1 [H_lp, H_lc]``, ``m = L^-1 g_l``: ``M`` and ``m``
    are written to the 3 rows ``Mrows`` (columns of ``S``: ``cols``, ``ccols``) and ``mrow``, and
    the caller applies the updates of all tracks at once (one BLAS product, see
    :class:`_PackedTracks`). Returns ``H_ll^-1`` for the back-substitution and ``g_l^T H_ll^-1 g_l``.
    """
    n_p = cols.shape[0]
    Hll = Hll_u.copy()
    for i in range(3):
        Hll[i, i] *= 1.0 + lam
    # 3x3 Cholesky H_ll = L L^T (positive definite: the landmark prior is).
    l00 = np.sqrt(Hll[0, 0])
    l10 = Hll[1, 0] / l00
    l20 = Hll[2, 0] / l00
    l11 = np.sqrt(Hll[1, 1] - l10 * l10)
    l21 = (Hll[2, 1] - l20 * l10) / l11
    l22 = np.sqrt(Hll[2, 2] - l20 * l20 - l21 * l21)
    M = np.empty((3, n_p))
    for a in range(n_p):
        m0 = Hlp[0, a] / l00
        m1 = (Hlp[1, a] - l10 * m0) / l11
        M[0, a], M[1, a], M[2, a] = m0, m1, (Hlp[2, a] - l20 * m0 - l21 * m1) / l22
    m0 = gl[0] / l00
    m1 = (gl[1] - l10 * m0) / l11
    m2 = (gl[2] - l20 * m0 - l21 * m1) / l22
    for a in range(n_p):
        for i in range(3):
            Mrows[i, cols[a]] = M[i, a]
    for a in range(ccols.shape[0]):
        c0 = Hlc[0, a] / l00
        c1 = (Hlc[1, a] - l10 * c0) / l11
        Mrows[0, ccols[a]], Mrows[1, ccols[a]] = c0, c1
        Mrows[2, ccols[a]] = (Hlc[2, a] - l20 * c0 - l21 * c1) / l22
    mrow[0], mrow[1], mrow[2] = m0, m1, m2
    # H_ll^-1 = L^-T L^-1 (3x3) for the back-substitution.
    Li = np.zeros((3, 3))
    Li[0, 0] = 1.0 / l00
    Li[1, 1] = 1.0 / l11
    Li[2, 2] = 1.0 / l22
    Li[1, 0] = -l10 * Li[0, 0] / l11
    Li[2, 0] = -(l20 * Li[0, 0] + l21 * Li[1, 0]) / l22
    Li[2, 1] = -l21 * Li[1, 1] / l22
    Hll_inv = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            for q in range(3):
                Hll_inv[i, j] += Li[q, i] * Li[q, j]
    return Hll_inv, m0 * m0 + m1 * m1 + m2 * m2


@njit(cache=True)
def _calib_blocks(r, J, slot, cols, S, s, diag, Jc, ccols, Hlc):
    """The calibration rows of one track's normal equations (see :func:`_eliminate`): ``s_c``,
    ``H_cc``, ``H_pc`` (anchor and observing frame), ``H_lc``. Accumulated per track over each
    row's non-zero calibration columns (at most 13 of them: two cameras' extrinsics and the
    offset), then added to ``S`` once."""
    C = ccols.shape[0]
    F = cols.shape[0] // 6
    Hcc = np.zeros((C, C))
    gc = np.zeros(C)
    Hpc = np.zeros((F, 6, C))  # slot 0: the anchor's pose, slot f: frame f's
    nz = np.empty(C, np.int64)
    for n in range(slot.shape[0]):
        sn = slot[n]
        for row in (2 * n, 2 * n + 1):
            m = 0
            for a in range(C):
                if Jc[row, a] != 0.0:
                    nz[m] = a
                    m += 1
            rr = r[row]
            for ia in range(m):
                a = nz[ia]
                jc = Jc[row, a]
                gc[a] -= jc * rr
                for i in range(3):
                    Hlc[i, a] += J[row, i] * jc
                for ib in range(m):
                    Hcc[a, nz[ib]] += jc * Jc[row, nz[ib]]
                if sn == 0:
                    continue
                for q in range(6):
                    Hpc[0, q, a] += J[row, 3 + q] * jc
                    Hpc[sn, q, a] += J[row, 9 + q] * jc
    for a in range(C):
        ca = ccols[a]
        s[ca] += gc[a]
        diag[ca] += Hcc[a, a]
        for b in range(C):
            S[ca, ccols[b]] += Hcc[a, b]
        for f in range(F):
            for q in range(6):
                v = Hpc[f, q, a]
                S[cols[6 * f + q], ca] += v
                S[ca, cols[6 * f + q]] += v


@njit(cache=True)
def _retract(Rs, ps, vs, bs, lms, dx, frame_off, first_inertial, dl):
    """States after the step ``dx`` (right perturbation ``R Exp(dth)``, additive otherwise)."""
    Rs, ps, vs, bs = Rs.copy(), ps.copy(), vs.copy(), bs.copy()
    for i in range(Rs.shape[0]):
        o = frame_off[i]
        Rs[i] = mm(Rs[i], Exp_nb(dx[o:o + 3]))
        ps[i] += dx[o + 3:o + 6]
        if i >= first_inertial:
            vs[i] += dx[o + 6:o + 9]
            bs[i] += dx[o + 9:o + 15]
    return Rs, ps, vs, bs, lms + dl


@njit(cache=True)
def _imu_normal(pks, pos0, Rs, ps, vs, bs, frame_off, H, g, jac):
    """Cost of the IMU factors ``pos0[f] -> pos0[f] + 1``; with ``jac`` their normal equations are
    added to ``H``, ``g`` (``g`` is the negative gradient). Both frames of a factor are inertial, so
    each has the contiguous 15-row block ``[r, p, v, b]`` at ``frame_off``."""
    c = 0.0
    for f in range(pks.shape[0]):
        i = pos0[f]
        j = i + 1
        rw, Jw = imu_factor_kernel(pks[f], Rs[i], ps[i], vs[i], bs[i], Rs[j], ps[j], vs[j], bs[j], jac)
        for r in range(15):
            c += 0.5 * rw[r] * rw[r]
        if not jac:
            continue
        rows = np.empty(30, np.int64)
        for a in range(15):
            rows[a] = frame_off[i] + a
            rows[15 + a] = frame_off[j] + a
        for a in range(30):
            ga = 0.0
            for r in range(15):
                ga += Jw[r, a] * rw[r]
            g[rows[a]] -= ga
            for b in range(a, 30):
                h = 0.0
                for r in range(15):
                    h += Jw[r, a] * Jw[r, b]
                H[rows[a], rows[b]] += h
                if b != a:
                    H[rows[b], rows[a]] += h
    return c


@njit(cache=True)
def _prior_delta(kinds, pos, lin, Rs, ps, vs, bs, R_BC, p_BC, td, intr, sl):
    """``x [-] x_lin`` of every prior block (kind 0 r, 1 p, 2 v, 3 b, 4 extrinsics of camera
    ``pos``, 5 time offset, 6 intrinsics of camera ``pos``, 7 SLAM landmark row ``pos``; ``lin``
    rows hold the linearization point, a rotation flattened row-major, an extrinsic's translation
    after it)."""
    n = 0
    for q in range(kinds.shape[0]):
        n += _KIND_DIMS[kinds[q]]
    d = np.empty(n)
    o = 0
    for q in range(kinds.shape[0]):
        i = pos[q]
        if kinds[q] == 7:
            d[o:o + 3] = sl[i] - lin[q, :3]
            o += 3
        elif kinds[q] == 6:
            d[o:o + 8] = intr[i] - lin[q, :8]
            o += 8
        elif kinds[q] == 4:
            d[o:o + 3] = Log_nb(mtm(lin[q, :9].copy().reshape(3, 3), R_BC[i]))
            d[o + 3:o + 6] = p_BC[i] - lin[q, 9:12]
            o += 6
        elif kinds[q] == 5:
            d[o] = td - lin[q, 0]
            o += 1
        elif kinds[q] == 0:
            d[o:o + 3] = Log_nb(mtm(lin[q, :9].copy().reshape(3, 3), Rs[i]))
            o += 3
        elif kinds[q] == 3:
            d[o:o + 6] = bs[i] - lin[q, :6]
            o += 6
        else:
            d[o:o + 3] = (ps[i] if kinds[q] == 1 else vs[i]) - lin[q, :3]
            o += 3
    return d


_KINDS = {"r": 0, "p": 1, "v": 2, "b": 3, "t": 5, "x": 4, "k": 6, "l": 7}
_KIND_DIMS = np.array([3, 3, 3, 6, 6, 1, 8, 3], np.int64)  # by code of :func:`_kind_code`


def _kind_code(kind: str) -> int:
    return _KINDS[kind[0]]


def _prior_table(prior: DensePrior) -> tuple[np.ndarray, Array]:
    """The prior's block kind codes and linearization points as :func:`_prior_delta` reads them
    (one row per block: a rotation row-major, an extrinsics' ``T_BC`` rotation then translation,
    vectors as they are); computed once per prior, which serves several window problems."""
    cached = prior._table
    if cached is None:
        lin = np.zeros((len(prior.blocks), 12))
        for q, ((_, kind), x) in enumerate(zip(prior.blocks, prior.x_lin, strict=True)):
            row = np.concatenate([x[:3, :3].ravel(), x[:3, 3]]) if kind[0] == "x" else np.ravel(x)
            lin[q, :row.size] = row
        cached = (np.array([_kind_code(k) for _, k in prior.blocks], np.int64), lin)
        prior._table = cached
    return cached


def _solve_spd(A: Array, b: Array) -> tuple[bool, Array]:
    """``(ok, x)`` with ``A x = b`` by LAPACK's Cholesky (one thread: see :mod:`vinkit.threads`);
    ``ok`` is false when ``A`` is not positive definite."""
    try:
        c = scipy.linalg.cho_factor(A, lower=True, check_finite=False)
    except np.linalg.LinAlgError:
        return False, b
    return True, scipy.linalg.cho_solve(c, b, check_finite=False)


class WindowProblem:
    """The window's cost and its normal equations, evaluated natively on a :class:`WindowStore`.

    Factors: every landmark track (:func:`_track_kernel`, Cauchy per observation, landmark
    prior), the IMU factors of consecutive inertial frames (:func:`imu_factor_kernel`) and the
    dense prior, and the SLAM landmarks' tracks (:class:`_SlamTracks`). States are tuples ``(R, p,
    v, b, lms, calib, slam)`` in window order, so that trial points of Levenberg–Marquardt never
    touch the store.
    """

    def __init__(self, store: WindowStore, ext, sigma: float, cauchy_k: float | None,
                 pack: TrackPack | None = None, imu_frames: list[int] | None = None,
                 with_prior: bool = True, slam_pack: TrackPack | None = None):
        self.store = store
        self._lin: tuple | None = None  # (x, H, g, diag, cost) before the landmarks' elimination
        self.frame_off, self.n = store.frame_offsets()
        self.slam_off = store.slam_offset()
        self.calib_off = self.slam_off - (store.calib.dim if store.calib is not None else 0)
        self.first_inertial = store.first_inertial
        self.pack = store.tracks() if pack is None else pack
        self.tracks = _PackedTracks(self.pack, store, ext, sigma, cauchy_k, self.calib_off)
        self.slam = _SlamTracks(store.slam_tracks() if slam_pack is None else slam_pack, store, self.tracks,
                                self.slam_off, self.frame_off)
        frames = store.fid[self.first_inertial:-1].tolist() if imu_frames is None else imu_frames
        self.imu_pos = np.array([store.pos(k) for k in frames], np.int64)
        self.imu_pk = (np.stack([store.imu[k][1] for k in frames]) if frames
                       else np.zeros((0, PACKED_SIZE)))
        prior = store.prior if with_prior else None
        self.prior = prior
        if prior is not None:
            self.p_kinds, self.p_lin = _prior_table(prior)
            slam_row = {f: i for i, f in enumerate(store.sl_feat.tolist())}
            self.p_pos = np.array([slam_row[f] if k == "l" else
                                   int(k[1:]) if f < 0 and k[0] in "xk" else (0 if f < 0 else store.pos(f))
                                   for f, k in prior.blocks], np.int64)
            self.p_rows = store.block_rows(prior.blocks, self.frame_off)[0]
            # The prior's Hessian scattered once into the window's rows (each linearization starts
            # from a copy rather than a fancy-indexed add).
            self._H_prior = np.zeros((self.n, self.n))
            put_square(self._H_prior, self.p_rows, prior.H)

    def states(self) -> tuple:
        s = self.store
        return s.R, s.p, s.v, s.b, s.lm_x, s.calib, s.sl_x

    def cost(self, x: tuple) -> float:
        """Total cost ``0.5 sum |whitened r|^2`` (robust for the tracks) at states ``x``."""
        return self.imu_cost(x) + self._prior_terms(x)[0] + self.tracks.cost(x) + self.slam.system(x, None, None)

    def imu_cost(self, x: tuple) -> float:
        """The IMU factors' part of :meth:`cost` (CPI eq. 97 residuals, whitened)."""
        Rs, ps, vs, bs = x[:4]
        return _imu_normal(self.imu_pk, self.imu_pos, Rs, ps, vs, bs, self.frame_off, np.zeros((0, 0)),
                           np.zeros(0), False)

    def _prior_terms(self, x: tuple) -> tuple[float, Array]:
        """Prior cost and gradient ``b + H d`` at ``x``."""
        if self.prior is None:
            return 0.0, np.zeros(0)
        R_BC, p_BC, td, intr, _ = self.tracks.calib_values(x)
        d = _prior_delta(self.p_kinds, self.p_pos, self.p_lin, *x[:4], R_BC, p_BC, td, intr, x[6])
        Hd = self.prior.H @ d
        return self.prior.c + self.prior.b @ d + 0.5 * d @ Hd, self.prior.b + Hd

    def linearize_others(self, x: tuple) -> tuple[Array, Array, float]:
        """Normal equations ``H dx = g`` of the IMU factors and the prior at ``x``, and their cost."""
        Rs, ps, vs, bs = x[:4]
        H = self._H_prior.copy() if self.prior is not None else np.zeros((self.n, self.n))
        g = np.zeros(self.n)
        c = _imu_normal(self.imu_pk, self.imu_pos, Rs, ps, vs, bs, self.frame_off, H, g, True)
        c += self.slam.system(x, H, g)
        if self.prior is not None:
            cp, grad = self._prior_terms(x)
            g[self.p_rows] -= grad
            c += cp
        return H, g, c

    def system(self, x: tuple, lam: float = 0.0) -> tuple[Array, Array, float, float]:
        """Whole-window normal equations with the landmarks eliminated (Schur complement):
        ``S``, ``s``, the cost at ``x`` and ``sum g_l^T H_ll^-1 g_l`` (landmarks' model decrease)."""
        if self._lin is None or self._lin[0] is not x:
            H, g, c = self.linearize_others(x)
            diag = np.diag(H).copy()
            c += self.tracks.linearize(x, H, g, diag, self.frame_off)
            self._lin = (x, H, g, diag, c)
        # A damped retry at the same x (Levenberg–Marquardt) reuses the linearization: only the
        # landmarks' elimination depends on the damping.
        _, H0, g0, diag, c = self._lin
        H, g = H0.copy(), g0.copy()
        gHg = self.tracks.eliminate(lam, H, g, self.frame_off)
        if lam > 0:
            H[np.diag_indices_from(H)] += lam * diag
        return H, g, c, gHg

    def retract(self, x: tuple, dx: Array) -> tuple:
        out = _retract(*x[:4], x[4], dx, self.frame_off, self.first_inertial,
                       self.tracks.back_substitute(dx, self.frame_off))
        cal = x[5].retract(dx[self.calib_off:self.slam_off]) if x[5] is not None and x[5].dim else x[5]
        return (*out, cal, x[6] + dx[self.slam_off:].reshape(-1, 3))


# First LM damping after a rejected step: relative to diag(H), so smaller values give the same step.
_LAM0 = 1e-3


def optimize_window(prob: WindowProblem, max_iterations: int, rel_tol: float = 1e-4) -> tuple[tuple, Array]:
    """Minimize the window cost from the store's states (Gauss–Newton, LM damping when a step
    raises the cost). Returns the optimal states ``(R, p, v, b, lms)`` and, per track of
    ``prob.pack``, the largest absolute reprojection error component there (normalized
    coordinates, no whitening or robust loss: what the outlier test needs)."""
    x = prob.states()
    c0 = None  # the cost at x (known from the linearization, then from the accepted trial)
    lam = 0.0
    it = 0
    while it < max_iterations:
        while True:
            S, s, c_lin, gHg = prob.system(x, lam)
            if c0 is None:
                c0 = c_lin
            ok, dx = _solve_spd(S, s)
            if not ok:
                if lam > 1e3:
                    raise DegenerateProblemError("the window's normal equations are singular")
                lam = max(_LAM0, 10 * lam)
                continue
            trial = prob.retract(x, dx)
            if lam == 0.0 and 0.5 * (dx @ s + gHg) < rel_tol * c0:
                # Gauss–Newton model decrease 0.5 dx^T g of the full system (landmarks included):
                # a converged step is taken without paying for one more cost evaluation.
                return trial, prob.tracks.max_error(trial)
            c1 = prob.cost(trial)
            if c1 <= c0 or lam > 1e3:
                break
            lam = max(_LAM0, 10 * lam)
        if c1 > c0:
            break
        it += 1
        x, decrease, c0 = trial, c0 - c1, c1
        lam = lam / 10 if lam > _LAM0 else 0.0
        if decrease < rel_tol * c1:
            break
    return x, prob.tracks.max_error(x)


class _PackedTracks:
    """A :class:`TrackPack` with its landmark priors, the rig and the noise, for the kernels."""

    def __init__(self, pack: TrackPack, store: WindowStore, ext, sigma: float, cauchy_k: float | None,
                 calib_off: int):
        self.pack = pack
        self.rows = pack.rows
        self.mean = store.lm_mean[pack.rows]
        self.iv = store.lm_iv[pack.rows]
        self.R_BC, self.p_BC = ext.R_BC, ext.p_BC
        self.sigma = sigma
        self.k = 0.0 if cauchy_k is None else float(cauchy_k)
        T = len(pack.rows)
        self.hp_start = 18 * pack.fr_start  # H_lp is 3 x 6 per frame
        self.Hinv = np.zeros((T, 3, 3))
        self.Hll = np.zeros((T, 3, 3))  # undamped, at the last linearization
        self.gl = np.zeros((T, 3))
        self.Hlp = np.zeros(int(self.hp_start[-1]))
        self._n_landmarks = len(store.lm_x)
        cal = store.calib
        n_c = cal.dim if cal is not None else 0
        self.ccols = calib_off + np.arange(n_c, dtype=np.int64)
        self.n_dense = calib_off + n_c  # the frame and calibration rows
        self.Hlc = np.zeros((T, 3, n_c))
        C = len(ext.R_BC)
        self.ext_col = cal.ext_col if cal is not None else np.full(C, -1, np.int64)
        self.td_col = cal.td_col if cal is not None else -1
        self.intr_col = cal.intr_col if cal is not None else np.full(C, -1, np.int64)
        # Pixel residuals (CPI eq. 104) when the intrinsics are states: whitened in pixels.
        self.pixel = cal is not None and cal.intrinsics
        self.px_scale = cal.px_scale if self.pixel else 1.0
        # Pixel noise white in the raw images (``WindowStore.pixel_noise``): normalized residuals
        # whitened by the projection's Jacobian at each measurement (:func:`_track_kernel`), with
        # the file's intrinsics (the states' when they are estimated: then residuals are pixels).
        rig = store.pixel_noise
        self.pix = rig is not None and not self.pixel
        self.intr = rig.intr if self.pix else np.zeros((C, 8))  # else unused unless intrinsics are states
        self.models = rig.models if self.pix else np.zeros(C, np.int64)
        self.noise_scale = rig.focal if self.pix else self.px_scale  # sigma [normalized] -> kernel's sigma

    def calib_values(self, x: tuple) -> tuple:
        """``(R_BC, p_BC, td, intr, models)`` of the state tuple ``x`` (the rig's, a zero offset and
        unused intrinsics without calibration states)."""
        cal = x[5]
        if cal is None:
            return self.R_BC, self.p_BC, 0.0, self.intr, self.models
        intr, models = (cal.intr, cal.models) if self.pixel else (self.intr, self.models)
        return cal.R_BC, cal.p_BC, cal.td, intr, models

    def _args(self, x: tuple, sigma: float | None = None, k: float | None = None) -> tuple:
        """The kernels' arguments; an explicit ``sigma`` (the raw errors of :meth:`max_error`)
        leaves the errors unwhitened by the pixel-noise Jacobian."""
        pk = self.pack
        R_BC, p_BC, td, intr, models = self.calib_values(x)
        pix = self.pix and sigma is None
        return (np.ascontiguousarray(x[4][self.rows]), x[0], x[1], pk.fr, pk.fr_start, pk.slot, pk.cams,
                pk.px if self.pixel else pk.xy, pk.obs_start, R_BC, p_BC,
                self.sigma * self.noise_scale if sigma is None else sigma * self.px_scale,
                self.k if k is None else k, self.mean, self.iv, td, pk.vel, self.ext_col, self.td_col, intr, models,
                self.intr_col, pix)

    def cost(self, x: tuple) -> float:
        return _tracks_cost(*self._args(x))

    def max_error(self, x: tuple) -> Array:
        """Per track: the largest ``|Pi(h) - z|`` component at ``x`` (T,), in normalized units (pixel
        residuals divided by ``px_scale``)."""
        return _tracks_max_error(*self._args(x, 1.0, 0.0))

    def linearize(self, x: tuple, S: Array, s: Array, diag: Array, frame_off) -> float:
        """Add every track's pose and calibration normal equations to ``S``, ``s``, ``diag`` and keep
        its landmark blocks for :meth:`eliminate`; returns the tracks' cost at ``x``."""
        return _tracks_linearize(*self._args(x), frame_off, S, s, diag, self.Hll, self.gl, self.Hlp,
                                 self.hp_start, self.ccols, self.Hlc)

    def eliminate(self, lam: float, S: Array, s: Array, frame_off) -> float:
        """Subtract every track's damped landmark part (Schur complement) of the last
        :meth:`linearize` from ``S``, ``s``; returns ``sum g_l^T H_ll^-1 g_l``."""
        T = len(self.rows)
        # All tracks' rank-3 updates in one product: the window's tracks mostly span all its
        # frames, so M is nearly dense and BLAS beats scattering each track's n_p^2 block. The
        # SLAM landmarks' rows (last) never couple to an eliminated landmark.
        n0 = self.n_dense
        M = np.zeros((3 * T, n0))
        m = np.zeros(3 * T)
        gHg = _tracks_schur(lam, self.Hll, self.gl, self.Hlp, self.hp_start, self.pack.fr, self.pack.fr_start,
                            frame_off, self.Hlc, self.ccols, M, m, self.Hinv)
        S[:n0, :n0] -= M.T @ M
        s[:n0] -= M.T @ m
        return gHg

    def back_substitute(self, dx: Array, frame_off) -> Array:
        """Landmark steps (M, 3) of every landmark row (zero for landmarks without a track here)."""
        dl_t = _tracks_back(dx, self.Hinv, self.gl, self.Hlp, self.hp_start, self.pack.fr, self.pack.fr_start,
                            frame_off, self.Hlc, np.ascontiguousarray(dx[self.ccols]))
        dl = np.zeros((self._n_landmarks, 3))
        dl[self.rows] = dl_t
        return dl


class _SlamTracks:
    """The SLAM landmarks' tracks (:meth:`~.window.WindowStore.slam_tracks`): their landmarks are
    dense states (rows ``slam_off + 3 * row``), so their normal equations go straight into the
    frame system (no elimination). Each is evaluated by the same :func:`_track_kernel` as the
    eliminated tracks, with the fixed anchor camera as a virtual camera ``-1`` of identity
    extrinsics at slot 0 (its pose and extrinsic columns are constants, dropped).

    First-estimate Jacobians (OpenVINS' FEJ, Huang et al. 2010): the residuals are evaluated at
    the current landmark, their Jacobians at the landmark's value when it became a state
    (``WindowStore.sl_fej``), in the window and in every marginalization alike. A long-lived
    landmark's observations enter the prior one frame at a time over seconds; linearized at a
    landmark that keeps moving, the sum holds information the data do not have (measured: mean
    NEES of the latest pose 21-52 on udel_gore, ATE 0.074 m against 0.045 m without SLAM
    landmarks; with FEJ 0.051 m, ``scripts/vio_results.md``)."""

    def __init__(self, pack: TrackPack, store: WindowStore, tracks: _PackedTracks, slam_off: int,
                 frame_off: np.ndarray):
        self.pack = pack
        self.frame_off = frame_off
        self.tracks = tracks
        self.aR = store.sl_R[pack.rows]
        self.ap = store.sl_p[pack.rows]
        self.lcols = slam_off + 3 * pack.rows
        self.fej = store.sl_fej[pack.rows]
        self.cams = pack.cams + 1
        self.ext_col = np.concatenate([[-1], tracks.ext_col]).astype(np.int64)
        self.intr_col = np.concatenate([[-1], tracks.intr_col]).astype(np.int64)
        self._rig: tuple = (False, None)  # (calibration state it was built for, the cameras with the anchor)

    def _cameras(self, x: tuple) -> tuple:
        """The rig with the anchor as camera ``-1`` (identity extrinsics, unused intrinsics),
        ``(R_BC, p_BC, td, intr, models)``; rebuilt only when the calibration state changes."""
        if self._rig[0] is not x[5]:
            R_BC, p_BC, td, intr, models = self.tracks.calib_values(x)
            self._rig = (x[5], (np.concatenate([np.eye(3)[None], R_BC]), np.concatenate([np.zeros((1, 3)), p_BC]),
                                td, np.concatenate([np.zeros((1, 8)), intr]),
                                np.concatenate([[0], models]).astype(np.int64)))
        return self._rig[1]

    def _args(self, x: tuple, sigma: float, k: float, pix: bool) -> tuple:
        tr, pk = self.tracks, self.pack
        R_BC, p_BC, td, intr, models = self._cameras(x)
        return (np.ascontiguousarray(x[6][pk.rows]), self.aR, self.ap, x[0], x[1], pk.fr, pk.fr_start, pk.slot,
                self.cams, pk.px if tr.pixel else pk.xy, pk.obs_start, R_BC, p_BC,
                sigma * (tr.noise_scale if pix else tr.px_scale), k, td, pk.vel, self.ext_col, tr.td_col, intr,
                models, self.intr_col, pix)

    def system(self, x: tuple, H: Array | None, g: Array | None) -> float:
        """Cost of the SLAM tracks at ``x``; with ``H``, ``g`` their normal equations are added."""
        if len(self.pack.rows) == 0:
            return 0.0
        tr = self.tracks
        jac = H is not None
        return _slam_kernel(*self._args(x, tr.sigma, tr.k, tr.pix), self.frame_off, self.lcols, tr.ccols,
                            H if jac else np.zeros((0, 0)), g if jac else np.zeros(0), jac, np.zeros(0),
                            self.fej if jac else np.zeros((0, 3)))

    def errors(self, x: tuple) -> Array:
        """Per observation of the pack (its order): the larger ``|Pi(h) - z|`` component, in
        normalized units (as :meth:`_PackedTracks.max_error`)."""
        out = np.zeros(len(self.pack.slot))
        if len(out):
            _slam_kernel(*self._args(x, 1.0, 0.0, False), self.frame_off, self.lcols, self.tracks.ccols,
                         np.zeros((0, 0)), np.zeros(0), False, out, np.zeros((0, 3)))
        return out


@njit(cache=True)
def _slam_kernel(xs, aR, ap, Rs, ps, fr, fr_start, slot, cams, xy, obs_start, R_BC, p_BC, sigma, k, td, vel,
                 ext_col, td_col, intr, models, intr_col, pix, frame_off, lcols, ccols, H, g, jac, err, fej):
    """Cost of the SLAM tracks (see :class:`_SlamTracks`); with ``jac`` their normal equations
    ``J^T J``, ``-J^T r`` are added to ``H``, ``g`` over the columns landmark (3), observing pose
    (6) and calibration, ``J`` at the landmarks ``fej`` (first estimates; ``r`` always at ``xs``);
    a non-empty ``err`` receives each observation's larger absolute residual component.

    The anchor is fixed, so an observation touches its landmark and one pose only: each track's
    blocks ``H_ll``, ``H_lk``, ``H_kk`` (per frame ``k``) are summed in small local arrays and added
    to ``H`` once per block (adding every row's outer product to ``H`` directly cost 3x more)."""
    c = 0.0
    C = ccols.shape[0] if jac else 0
    Hcc = np.zeros((C, C))
    gc = np.zeros(C)
    nzc = np.empty(C, np.int64)
    for t in range(xs.shape[0]):
        f0, f1 = fr_start[t], fr_start[t + 1]
        F = f1 - f0
        Rt = np.empty((F + 1, 3, 3))
        pt = np.empty((F + 1, 3))
        Rt[0], pt[0] = aR[t], ap[t]
        for i in range(F):
            Rt[i + 1], pt[i + 1] = Rs[fr[f0 + i]], ps[fr[f0 + i]]
        o0, o1 = obs_start[t], obs_start[t + 1]
        r, J, Jc = _track_kernel(xs[t] if fej.shape[0] == 0 else fej[t], Rt, pt, slot[o0:o1], cams[o0:o1],
                                 xy[o0:o1], R_BC, p_BC, sigma, k, jac,
                                 td, vel[o0:o1], ext_col, td_col, C, intr, models, intr_col, pix)
        if fej.shape[0] > 0:
            r = _track_kernel(xs[t], Rt, pt, slot[o0:o1], cams[o0:o1], xy[o0:o1], R_BC, p_BC, sigma, k, False,
                              td, vel[o0:o1], ext_col, td_col, 0, intr, models, intr_col, pix)[0]
        c += 0.5 * (r @ r)
        if err.shape[0] > 0:
            for n in range(o1 - o0):
                err[o0 + n] = max(abs(r[2 * n]), abs(r[2 * n + 1]))
        if not jac:
            continue
        Hll = np.zeros((3, 3))
        gl = np.zeros(3)
        Hlk = np.zeros((F, 3, 6))
        Hkk = np.zeros((F, 6, 6))
        gk = np.zeros((F, 6))
        Hlc = np.zeros((3, C))
        Hkc = np.zeros((F, 6, C))
        for n in range(o1 - o0):
            f = slot[o0 + n] - 1  # the observing frame inside the track (slot 0 is the anchor)
            for row in (2 * n, 2 * n + 1):
                rr = r[row]
                for a in range(3):
                    la = J[row, a]
                    gl[a] -= la * rr
                    for b in range(3):
                        Hll[a, b] += la * J[row, b]
                    for b in range(6):
                        Hlk[f, a, b] += la * J[row, 9 + b]
                for a in range(6):
                    ka = J[row, 9 + a]
                    gk[f, a] -= ka * rr
                    for b in range(a, 6):
                        Hkk[f, a, b] += ka * J[row, 9 + b]
                m = 0  # the row's non-zero calibration columns (the observing camera's only)
                for a in range(C):
                    if Jc[row, a] != 0.0:
                        nzc[m] = a
                        m += 1
                for ia in range(m):
                    a = nzc[ia]
                    ca = Jc[row, a]
                    gc[a] -= ca * rr
                    for i in range(3):
                        Hlc[i, a] += J[row, i] * ca
                    for i in range(6):
                        Hkc[f, i, a] += J[row, 9 + i] * ca
                    for ib in range(m):
                        Hcc[a, nzc[ib]] += ca * Jc[row, nzc[ib]]
        lc = lcols[t]
        for a in range(3):
            g[lc + a] += gl[a]
            for b in range(3):
                H[lc + a, lc + b] += Hll[a, b]
            for b in range(C):
                H[lc + a, ccols[b]] += Hlc[a, b]
                H[ccols[b], lc + a] += Hlc[a, b]
        for f in range(F):
            fo = frame_off[fr[f0 + f]]
            for a in range(6):
                g[fo + a] += gk[f, a]
                for b in range(a, 6):
                    H[fo + a, fo + b] += Hkk[f, a, b]
                    if b != a:
                        H[fo + b, fo + a] += Hkk[f, a, b]
                for i in range(3):
                    H[lc + i, fo + a] += Hlk[f, i, a]
                    H[fo + a, lc + i] += Hlk[f, i, a]
                for b in range(C):
                    H[fo + a, ccols[b]] += Hkc[f, a, b]
                    H[ccols[b], fo + a] += Hkc[f, a, b]
    for a in range(C):
        g[ccols[a]] += gc[a]
        for b in range(C):
            H[ccols[a], ccols[b]] += Hcc[a, b]
    return c


@njit(cache=True)
def _track_poses(Rs, ps, fr, f0, f1):
    if f1 > f0:
        idx = fr[f0:f1]
        return Rs[idx], ps[idx]
    return np.eye(3).reshape(1, 3, 3), np.zeros((1, 3))


@njit(cache=True)
def _prior_cost(lm, mean, iv):
    c = 0.0
    for i in range(3):
        d = lm[i] - mean[i]
        c += iv[i] * d * d
    return c


@njit(cache=True)
def _tracks_cost(lms, Rs, ps, fr, fr_start, slot, cams, xy, obs_start, R_BC, p_BC, sigma, k, mean, iv, td, vel,
                 ext_col, td_col, intr, models, intr_col, pix):
    c = 0.0
    for t in range(lms.shape[0]):
        Rt, pt = _track_poses(Rs, ps, fr, fr_start[t], fr_start[t + 1])
        o0, o1 = obs_start[t], obs_start[t + 1]
        r, _, _ = _track_kernel(lms[t], Rt, pt, slot[o0:o1], cams[o0:o1], xy[o0:o1], R_BC, p_BC, sigma, k, False,
                                td, vel[o0:o1], ext_col, td_col, 0, intr, models, intr_col, pix)
        c += 0.5 * (r @ r + _prior_cost(lms[t], mean[t], iv[t]))
    return c


@njit(cache=True)
def _tracks_max_error(lms, Rs, ps, fr, fr_start, slot, cams, xy, obs_start, R_BC, p_BC, sigma, k, mean, iv, td,
                      vel, ext_col, td_col, intr, models, intr_col, pix):
    out = np.zeros(lms.shape[0])
    for t in range(lms.shape[0]):
        Rt, pt = _track_poses(Rs, ps, fr, fr_start[t], fr_start[t + 1])
        o0, o1 = obs_start[t], obs_start[t + 1]
        r, _, _ = _track_kernel(lms[t], Rt, pt, slot[o0:o1], cams[o0:o1], xy[o0:o1], R_BC, p_BC, sigma, k, False,
                                td, vel[o0:o1], ext_col, td_col, 0, intr, models, intr_col, pix)
        out[t] = np.max(np.abs(r))
    return out


@njit(cache=True)
def _track_cols(fr, f0, f1, frame_off):
    """Rows of ``S`` of the pose columns of a track's frames ``fr[f0:f1]`` (6 per frame)."""
    cols = np.empty(6 * (f1 - f0), np.int64)
    for i in range(f1 - f0):
        for j in range(6):
            cols[6 * i + j] = frame_off[fr[f0 + i]] + j
    return cols


@njit(cache=True)
def _tracks_linearize(lms, Rs, ps, fr, fr_start, slot, cams, xy, obs_start, R_BC, p_BC, sigma, k, mean, iv,
                      td, vel, ext_col, td_col, intr, models, intr_col, pix, frame_off, S, s, diag, Hll_out, gl_out,
                      Hlp_out, hp_start, ccols, Hlc):
    """Every track's normal equations (:func:`_normal_blocks`): pose parts added to ``S``, ``s``,
    ``diag``, landmark blocks stored for :func:`_tracks_schur`; returns the tracks' cost."""
    c = 0.0
    for t in range(lms.shape[0]):
        f0, f1 = fr_start[t], fr_start[t + 1]
        Rt, pt = _track_poses(Rs, ps, fr, f0, f1)
        o0, o1 = obs_start[t], obs_start[t + 1]
        r, J, Jc = _track_kernel(lms[t], Rt, pt, slot[o0:o1], cams[o0:o1], xy[o0:o1], R_BC, p_BC, sigma, k, True,
                                 td, vel[o0:o1], ext_col, td_col, ccols.shape[0], intr, models, intr_col, pix)
        c += 0.5 * (r @ r + _prior_cost(lms[t], mean[t], iv[t]))
        Hlc[t] = 0.0
        Hll, Hlp, gl = _normal_blocks(r, J, slot[o0:o1], iv[t], lms[t] - mean[t], _track_cols(fr, f0, f1, frame_off),
                                      S, s, diag, Jc, ccols, Hlc[t])
        Hll_out[t] = Hll
        gl_out[t] = gl
        Hlp_out[hp_start[t]:hp_start[t + 1]] = Hlp.ravel()
    return c


@njit(cache=True)
def _tracks_schur(lam, Hll, gl, Hlp, hp_start, fr, fr_start, frame_off, Hlc, ccols, Mall, mall, Hinv):
    """Every track's damped elimination (:func:`_schur_rows`) into the rows of ``Mall``, ``mall``
    and ``Hinv``; returns ``sum g_l^T H_ll^-1 g_l``."""
    gHg = 0.0
    for t in range(Hll.shape[0]):
        f0, f1 = fr_start[t], fr_start[t + 1]
        Hlp_t = Hlp[hp_start[t]:hp_start[t + 1]].reshape(3, -1)
        Hinv[t], gHg_t = _schur_rows(Hll[t], Hlp_t, gl[t], Hlc[t], _track_cols(fr, f0, f1, frame_off), ccols, lam,
                                     Mall[3 * t:3 * t + 3], mall[3 * t:3 * t + 3])
        gHg += gHg_t
    return gHg


@njit(cache=True)
def _tracks_back(dx, Hinv, gl, Hlp, hp_start, fr, fr_start, frame_off, Hlc, dc):
    T = gl.shape[0]
    dl = np.zeros((T, 3))
    for t in range(T):
        f0, f1 = fr_start[t], fr_start[t + 1]
        n_p = 6 * (f1 - f0)
        rhs = gl[t].copy()
        base = hp_start[t]
        for a in range(n_p):
            xa = dx[frame_off[fr[f0 + a // 6]] + a % 6]
            for i in range(3):
                rhs[i] -= Hlp[base + i * n_p + a] * xa
        for a in range(dc.shape[0]):
            for i in range(3):
                rhs[i] -= Hlc[t, i, a] * dc[a]
        dl[t] = Hinv[t] @ rhs
    return dl
