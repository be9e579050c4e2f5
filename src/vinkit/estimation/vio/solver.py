"""Window optimizer with the landmarks eliminated analytically (Schur complement, CPI eq. 28).

Same cost as GTSAM's Levenberg–Marquardt on the window's factor graph, solved differently:
every track factor is evaluated directly by the numba kernel on numpy copies of the poses (no
``CustomFactor`` round trip), and its 3-parameter inverse-depth landmark is eliminated on the spot,

    S = H_pp - H_pl H_ll^-1 H_lp,    s = g_p - H_pl H_ll^-1 g_l,

so the dense linear system holds only the frame states (``R, P`` of every frame, ``V, B`` of the
inertial ones: at most ~140 unknowns). The remaining factors (IMU, priors, the marginalization
prior) are linearized by GTSAM and added as their information matrices. The step is Gauss–Newton;
a step that raises the cost is retried with Levenberg–Marquardt damping (``lambda`` times the
diagonal of the full Hessian, on ``H_ll`` before elimination and on the frame block). Landmark
steps follow by back-substitution ``dl = H_ll^-1 (g_l - H_lp dp)``. All tracks of a window are
packed into flat arrays so that one numba call per iteration evaluates and eliminates them all.

Why not GTSAM's optimizer (``benchmarks/vio_bench.py`` compares both in one run,
``VioConfig(solver="gtsam")``): with ~100 Python ``CustomFactor`` s per window its linearization
and error evaluations cost ~4x this solver's whole iteration at the same optimum (max position
difference 0.1 mm on the 3 s stereo benchmark prefix).
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np
from gtsam.symbol_shorthand import P, R
from numba import njit

from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.estimation.vio.factors import _Track, _track_kernel
from vinkit.geometry.so3 import Array

__all__ = ["LandmarkPrior", "optimize_window"]

_DIMS = {"r": 3, "p": 3, "v": 3, "b": 6}


@dataclass
class LandmarkPrior:
    """Diagonal Gaussian prior ``0.5 sum(((l - mean) / sigma)^2)`` on one landmark."""

    mean: Array
    inv_var: Array


@njit(cache=True)
def _eliminate(r, J, slot, inv_var, d_prior, cols, lam, S, s, diag):
    """Add one track's Schur complement to ``S``, ``s`` and its pose-Hessian diagonal to ``diag``
    (in place); return ``H_ll^-1``, ``H_lp``, ``g_l`` for the back-substitution.

    ``J`` (2N, 3 + 6F) columns ``[l, th_0, p_0, th_1, p_1, ...]`` as :func:`_track_kernel` returns
    them (observation ``n`` touches only the anchor block 0 and its own block ``slot[n]``, none at
    the anchor time: the products are accumulated block-sparse); ``cols`` maps pose column ``j``
    to its row in ``S``; ``d_prior = l - mean`` of the landmark prior; ``lam``: LM damping
    ``lam diag(H_ll)``.
    """
    n_p = cols.shape[0]
    Hll = np.zeros((3, 3))
    gl = np.zeros(3)
    Hlp = np.zeros((3, n_p))
    Hpp = np.zeros((n_p, n_p))
    gp = np.zeros(n_p)
    for n in range(slot.shape[0]):
        blocks = (0, 6 * slot[n]) if slot[n] > 0 else (-1, -1)
        for row in (2 * n, 2 * n + 1):
            rr = r[row]
            for i in range(3):
                gl[i] -= J[row, i] * rr
                for j in range(3):
                    Hll[i, j] += J[row, i] * J[row, j]
            if blocks[0] < 0:
                continue
            for b0 in blocks:
                for a in range(b0, b0 + 6):
                    ja = J[row, 3 + a]
                    gp[a] -= ja * rr
                    for i in range(3):
                        Hlp[i, a] += J[row, i] * ja
                    for b1 in blocks:
                        for b in range(b1, b1 + 6):
                            Hpp[a, b] += ja * J[row, 3 + b]
    for i in range(3):
        Hll[i, i] = (Hll[i, i] + inv_var[i]) * (1.0 + lam)
        gl[i] -= inv_var[i] * d_prior[i]
    Hll_inv = np.linalg.inv(Hll)
    K = Hlp.T @ Hll_inv  # (n_p, 3)
    for a in range(n_p):
        ca = cols[a]
        diag[ca] += Hpp[a, a]
        s[ca] += gp[a] - (K[a, 0] * gl[0] + K[a, 1] * gl[1] + K[a, 2] * gl[2])
        for b in range(n_p):
            S[ca, cols[b]] += Hpp[a, b] - (K[a, 0] * Hlp[0, b] + K[a, 1] * Hlp[1, b] + K[a, 2] * Hlp[2, b])
    return Hll_inv, Hlp, gl


@njit(cache=True)
def _cholesky_solve(A, b):
    """Solve ``A x = b`` for symmetric positive definite ``A`` (plain loops: LAPACK through a
    multi-threaded BLAS costs ~100x more for these ~140x140 systems on a shared machine).
    Returns ``(ok, x)``; ``ok`` is false when ``A`` is not positive definite."""
    n = A.shape[0]
    Lw = np.zeros((n, n))
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= Lw[j, k] * Lw[j, k]
        if not d > 0.0:
            return False, b
        Lw[j, j] = np.sqrt(d)
        for i in range(j + 1, n):
            v = A[i, j]
            for k in range(j):
                v -= Lw[i, k] * Lw[j, k]
            Lw[i, j] = v / Lw[j, j]
    y = b.copy()
    for i in range(n):
        for k in range(i):
            y[i] -= Lw[i, k] * y[k]
        y[i] /= Lw[i, i]
    for i in range(n - 1, -1, -1):
        for k in range(i + 1, n):
            y[i] -= Lw[k, i] * y[k]
        y[i] /= Lw[i, i]
    return True, y


class _State:
    """Frame states as a gtsam.Values plus numpy copies of the poses; landmarks as numpy rows."""

    def __init__(self, values: gtsam.Values, state_keys: list[int], lm_keys: list[int]):
        self.keys = state_keys
        self.values = gtsam.Values()
        for k in state_keys:
            if gtsam.Symbol(k).chr() == ord("r"):
                self.values.insert(k, values.atRot3(k))
            else:
                self.values.insert(k, values.atVector(k))
        self.lms = np.array([values.atVector(k) for k in lm_keys]).reshape(-1, 3)
        self._poses()

    def _poses(self) -> None:
        self.frames = [gtsam.Symbol(k).index() for k in self.keys if gtsam.Symbol(k).chr() == ord("r")]
        self.Rs = np.array([self.values.atRot3(R(f)).matrix() for f in self.frames])
        self.ps = np.array([self.values.atVector(P(f)) for f in self.frames])

    def retract(self, dx: Array, offsets: dict[int, int], dl: Array) -> _State:
        new = object.__new__(_State)
        new.keys = self.keys
        delta = gtsam.VectorValues()
        for k in self.keys:
            o = offsets[k]
            delta.insert(k, dx[o:o + _DIMS[chr(gtsam.Symbol(k).chr())]])
        new.values = self.values.retract(delta)
        new.lms = self.lms + dl
        new._poses()
        return new


def optimize_window(
    values: gtsam.Values,
    tracks: list[tuple[int, _Track, LandmarkPrior]],
    others: gtsam.NonlinearFactorGraph,
    max_iterations: int,
    rel_tol: float = 1e-4,
) -> tuple[gtsam.Values, dict[int, float]]:
    """Minimize the window cost; returns ``values`` updated at the optimum and, per landmark key,
    the largest absolute reprojection error component of its track there (normalized
    coordinates, no whitening or robust loss: what the outlier test needs).

    Args:
        values: current estimate (every key of every factor).
        tracks: ``(landmark key, track, its prior)`` of every visual track factor.
        others: all remaining factors; none of them may involve a landmark.
        max_iterations: accepted steps at most.
        rel_tol: stop when the cost decreases by less than this fraction.
    """
    all_keys = values.keys()  # a KeyVector (ruff's SIM118 does not apply)
    state_keys = sorted({k for k in others.keyVector()} | {k for _, t, _ in tracks for k in t.keys[1:]}
                        | {k for k in all_keys if gtsam.Symbol(k).chr() in (ord("r"), ord("p"))},
                        key=lambda k: (gtsam.Symbol(k).index(), "rpvb".index(chr(gtsam.Symbol(k).chr()))))
    offsets, n = {}, 0
    for k in state_keys:
        offsets[k] = n
        n += _DIMS[chr(gtsam.Symbol(k).chr())]
    lm_keys = [lk for lk, _, _ in tracks]
    x = _State(values, state_keys, lm_keys)
    pk = _Packed(tracks, x.frames, {f: offsets[R(f)] for f in x.frames})

    def cost(st: _State) -> float:
        return others.error(st.values) + pk.cost(st)

    c0 = None  # the cost at x (known from the linearization, then from the accepted trial)
    lam = 0.0
    it = 0
    while it < max_iterations:
        H, g, c_others = _linearize_others(x, others, offsets, n)
        while True:
            S, s = H.copy(), g.copy()
            diag = np.diag(H).copy()
            c_tracks, gHg = pk.eliminate(x, lam, S, s, diag)
            if c0 is None:
                c0 = c_others + c_tracks
            if lam > 0:
                S[np.diag_indices_from(S)] += lam * diag
            ok, dx = _cholesky_solve(S, s)
            if not ok:
                if lam > 1e3:
                    raise DegenerateProblemError("the window's normal equations are singular")
                lam = max(1e-6, 10 * lam)
                continue
            trial = x.retract(dx, offsets, pk.back_substitute(dx))
            if lam == 0.0 and 0.5 * (dx @ s + gHg) < rel_tol * c0:
                # Gauss–Newton model decrease 0.5 dx^T g of the full system (landmarks included):
                # a converged step is taken without paying for one more cost evaluation.
                return _output(values, trial, lm_keys, pk)
            c1 = cost(trial)
            if c1 <= c0 or lam > 1e3:
                break
            lam = max(1e-6, 10 * lam)
        if c1 > c0:
            break
        it += 1
        x, decrease, c0 = trial, c0 - c1, c1
        lam = lam / 10 if lam > 1e-6 else 0.0
        if decrease < rel_tol * c1:
            break
    return _output(values, x, lm_keys, pk)


def _output(values: gtsam.Values, x: _State, lm_keys: list[int], pk: _Packed):
    out = gtsam.Values(values)
    out.update(x.values)
    for k, lm in zip(lm_keys, x.lms, strict=True):
        out.update(k, lm)
    return out, dict(zip(lm_keys, pk.max_error(x).tolist(), strict=True))


class _Packed:
    """All tracks of the window in flat arrays, so that one numba call handles all of them."""

    def __init__(self, tracks: list[tuple[int, _Track, LandmarkPrior]], frames: list[int],
                 off_R: dict[int, int]):
        row = {f: i for i, f in enumerate(frames)}
        trk = [t for _, t, _ in tracks]
        # Frames of each track (rows of the pose arrays; none for an anchor-time-only track).
        fr = [[row[f] for f in t.frames] if len(t.keys) > 1 else [] for t in trk]
        self.fr = np.array([i for f in fr for i in f], np.int64)
        self.fr_start = np.cumsum([0] + [len(f) for f in fr]).astype(np.int64)
        self.obs_start = np.cumsum([0] + [len(t.slot) for t in trk]).astype(np.int64)
        self.hp_start = 18 * self.fr_start  # H_lp is 3 x 6 per frame
        T = len(trk)
        self.slot = np.concatenate([t.slot for t in trk]).astype(np.int64) if T else np.zeros(0, np.int64)
        self.cams = np.concatenate([t.cams for t in trk]) if T else np.zeros(0, np.int64)
        self.xy = np.concatenate([t.xy for t in trk]) if T else np.zeros((0, 2))
        self.mean = np.array([p.mean for _, _, p in tracks]).reshape(-1, 3)
        self.iv = np.array([p.inv_var for _, _, p in tracks]).reshape(-1, 3)
        self.frame_off = np.array([off_R[f] for f in frames], np.int64)
        ext = trk[0].ext if T else None
        self.R_BC, self.p_BC = (ext.R_BC, ext.p_BC) if T else (np.zeros((1, 3, 3)), np.zeros((1, 3)))
        self.sigma = trk[0].sigma if T else 1.0
        self.k = trk[0].k if T else 0.0
        if any(t.sigma != self.sigma or t.k != self.k or t.ext is not ext for t in trk):
            raise VinkitError("all tracks of a window must share the camera rig, sigma and Cauchy scale")
        self.Hinv = np.zeros((T, 3, 3))
        self.gl = np.zeros((T, 3))
        self.Hlp = np.zeros(int(self.hp_start[-1]))

    def _args(self, st: _State) -> tuple:
        return (st.lms, st.Rs, st.ps, self.fr, self.fr_start, self.slot, self.cams, self.xy, self.obs_start,
                self.R_BC, self.p_BC, self.sigma, self.k, self.mean, self.iv)

    def cost(self, st: _State) -> float:
        return _tracks_cost(*self._args(st))

    def max_error(self, st: _State) -> Array:
        """Per track: the largest ``|Pi(h) - z|`` component at ``st`` (T,)."""
        args = list(self._args(st))
        args[11], args[12] = 1.0, 0.0  # sigma 1, no robust loss
        return _tracks_max_error(*args)

    def eliminate(self, st: _State, lam: float, S: Array, s: Array, diag: Array) -> tuple[float, float]:
        """Add every track's damped Schur complement to ``S, s, diag``; returns the tracks' cost at
        ``st`` and ``sum g_l^T H_ll^-1 g_l`` (the landmarks' part of the model decrease)."""
        return _tracks_eliminate(*self._args(st), self.frame_off, lam, S, s, diag, self.Hinv, self.gl,
                                 self.Hlp, self.hp_start)

    def back_substitute(self, dx: Array) -> Array:
        """Landmark steps ``dl = H_ll^-1 (g_l - H_lp dp)`` (T, 3) of the last elimination."""
        return _tracks_back(dx, self.Hinv, self.gl, self.Hlp, self.hp_start, self.fr, self.fr_start,
                            self.frame_off)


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
def _tracks_cost(lms, Rs, ps, fr, fr_start, slot, cams, xy, obs_start, R_BC, p_BC, sigma, k, mean, iv):
    c = 0.0
    for t in range(lms.shape[0]):
        Rt, pt = _track_poses(Rs, ps, fr, fr_start[t], fr_start[t + 1])
        o0, o1 = obs_start[t], obs_start[t + 1]
        r, _ = _track_kernel(lms[t], Rt, pt, slot[o0:o1], cams[o0:o1], xy[o0:o1], R_BC, p_BC, sigma, k, False)
        c += 0.5 * (r @ r + _prior_cost(lms[t], mean[t], iv[t]))
    return c


@njit(cache=True)
def _tracks_max_error(lms, Rs, ps, fr, fr_start, slot, cams, xy, obs_start, R_BC, p_BC, sigma, k, mean, iv):
    out = np.zeros(lms.shape[0])
    for t in range(lms.shape[0]):
        Rt, pt = _track_poses(Rs, ps, fr, fr_start[t], fr_start[t + 1])
        o0, o1 = obs_start[t], obs_start[t + 1]
        r, _ = _track_kernel(lms[t], Rt, pt, slot[o0:o1], cams[o0:o1], xy[o0:o1], R_BC, p_BC, sigma, k, False)
        out[t] = np.max(np.abs(r))
    return out


@njit(cache=True)
def _tracks_eliminate(lms, Rs, ps, fr, fr_start, slot, cams, xy, obs_start, R_BC, p_BC, sigma, k, mean, iv,
                      frame_off, lam, S, s, diag, Hinv, gl_out, Hlp_out, hp_start):
    c = 0.0
    gHg = 0.0
    for t in range(lms.shape[0]):
        f0, f1 = fr_start[t], fr_start[t + 1]
        Rt, pt = _track_poses(Rs, ps, fr, f0, f1)
        o0, o1 = obs_start[t], obs_start[t + 1]
        r, J = _track_kernel(lms[t], Rt, pt, slot[o0:o1], cams[o0:o1], xy[o0:o1], R_BC, p_BC, sigma, k, True)
        c += 0.5 * (r @ r + _prior_cost(lms[t], mean[t], iv[t]))
        cols = np.empty(6 * (f1 - f0), np.int64)
        for i in range(f1 - f0):
            for j in range(6):
                cols[6 * i + j] = frame_off[fr[f0 + i]] + j
        d = lms[t] - mean[t]
        Hi, Hlp, gl = _eliminate(r, J, slot[o0:o1], iv[t], d, cols, lam, S, s, diag)
        Hinv[t] = Hi
        gl_out[t] = gl
        Hlp_out[hp_start[t]:hp_start[t + 1]] = Hlp.ravel()
        gHg += gl @ (Hi @ gl)
    return c, gHg


@njit(cache=True)
def _tracks_back(dx, Hinv, gl, Hlp, hp_start, fr, fr_start, frame_off):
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
        dl[t] = Hinv[t] @ rhs
    return dl


def _linearize_others(x: _State, others: gtsam.NonlinearFactorGraph, offsets: dict[int, int], n: int):
    """Normal equations ``H dx = g`` of the non-visual factors at ``x`` and their cost there (a
    Gaussian factor's error at zero step is ``0.5 b^T b``)."""
    H = np.zeros((n, n))
    g = np.zeros(n)
    c = 0.0
    lin = others.linearize(x.values)
    for i in range(lin.size()):
        f = lin.at(i)
        keys = f.keys()
        idx = np.concatenate([np.arange(offsets[k], offsets[k] + _DIMS[chr(gtsam.Symbol(k).chr())])
                              for k in keys])
        aug = f.augmentedInformation()
        H[np.ix_(idx, idx)] += aug[:-1, :-1]
        g[idx] += aug[:-1, -1]
        c += 0.5 * aug[-1, -1]
    return H, g, c
