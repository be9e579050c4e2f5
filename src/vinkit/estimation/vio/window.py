"""The sliding window as one structure of arrays: frame states, landmarks, observations, prior.

Every part of the VIO reads this store: the solver (:mod:`.solver`), the marginalization
(:mod:`.marginalization`), the GTSAM reference graph (:mod:`.reference`), the landmark output and
the Rerun recording. Nothing is rebuilt per landmark per frame; the solver's flat track arrays
(:class:`TrackPack`) are derived from the observation rows with a few vectorized numpy calls.

Layout (window order, oldest frame first; the newest ``n_inertial`` frames are the *inertial*
window with velocity and biases, the older ones are pose-only clones):

* frames ``fid`` (F,) frame index ``k``, ``t`` (F,) [s], ``R`` (F, 3, 3) ``R_WB``, ``p`` (F, 3)
  ``p_WB`` [m], ``v`` (F, 3) ``v_W`` [m/s], ``b`` (F, 6) ``[b_g, b_a]`` (rows of pose-only frames
  hold their last inertial value, unused);
* landmarks ``lm_feat`` (M,) feature id, ``lm_x`` (M, 3) inverse depth ``[alpha, beta, rho]`` in
  camera 0 at the anchor (the feature's first in-window frame, CPI eq. 108), a diagonal prior
  ``lm_mean``, ``lm_iv`` (inverse variances);
* observations ``o_frame``, ``o_cam``, ``o_feat`` (N,), ``o_xy`` (N, 2) undistorted normalized
  coordinates, in arrival order;
* ``imu``: frame index ``k`` -> preintegrated measurement of ``[t_k, t_k+1]`` (inertial frames);
* ``prior``: the dense marginal prior (:class:`DensePrior`, CPI eq. 28–35);
* ``calib``: the camera-IMU calibration the window estimates (:class:`Calibration`), or ``None``
  when the calibration file is taken as exact;
* long-lived (*SLAM*) landmarks ``sl_feat`` (S,) feature id, ``sl_x`` (S, 3) inverse depth
  ``[alpha, beta, rho]`` in a *fixed* anchor camera ``sl_R`` (S, 3, 3) ``R_WC``, ``sl_p`` (S, 3)
  ``p_WC`` [m] (the camera-0 pose of the landmark's anchor frame when it became a state, frozen:
  a change of variables, so the anchor frame can leave the window while the landmark stays).
  They are states of the dense system, kept in every prior across marginalizations like
  OpenVINS' SLAM features, and leave it (marginalized out of the prior) once their track has no
  observation left in the window. Their observations are the rows of ``o_*`` with their ids.
  ``sl_fej`` (S, 3): each one's value when it became a state, where the solver evaluates its
  Jacobians (first-estimate Jacobians, :class:`~.solver._SlamTracks`).

State blocks are named ``(frame index, kind)`` with kind ``r`` (3, right perturbation of
``R_WB``), ``p`` (3), ``v`` (3), ``b`` (6); the solver orders them per frame ``r, p, v, b``.
Calibration blocks have frame index ``-1``: ``x<j>`` (6, camera ``j``'s extrinsics
``[dtheta, dp]``, right perturbation of ``R_BC``), ``t`` (1, the time offset) and ``k<j>`` (8,
camera ``j``'s intrinsics ``[fu, fv, cu, cv, d0..d3]``); they follow the frames in the solver's
rows and are never marginalized (kept, not cloned). A SLAM landmark's block is ``(feature id,
"l")`` (3, ``[alpha, beta, rho]``); these follow the calibration rows.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from vinkit.geometry import Exp, Log
from vinkit.geometry.so3 import Array

__all__ = ["CALIB_GROUPS", "Calibration", "DensePrior", "NavState", "PixelNoise", "TrackPack", "WindowStore",
           "block_dim", "put_square", "rows_of", "schur_complement", "take_square"]

_FRAME_DIMS = {"r": 3, "p": 3, "v": 3, "b": 6}
#: First row of each block inside its frame's solver rows ``[r, p, v, b]``.
_BLOCK_ROW = {"r": 0, "p": 3, "v": 6, "b": 9}
#: The calibration groups the window can estimate (``VioConfig.calibrate``).
CALIB_GROUPS = ("extrinsics", "time-offset", "intrinsics")
#: Distortion model codes of the track kernel's pixel projection (``Calibration.models``).
DISTORTION_CODES = {"none": 0, "radial-tangential": 1, "equidistant": 2}


def block_dim(kind: str) -> int:
    """Dimension of a state block of ``kind`` (frame kinds ``r p v b``, calibration ``x<j>``, ``t``)."""
    if kind in _FRAME_DIMS:
        return _FRAME_DIMS[kind]
    return {"x": 6, "k": 8, "l": 3}.get(kind[0], 1)


def _boxminus(kind: str, x: Array, lin: Array) -> Array:
    """``x [-] lin`` of one block: ``Log(R_lin^T R)`` for rotations, ``[Log(R_lin^T R), p - p_lin]``
    for extrinsics (4x4 ``T_BC``), subtraction otherwise."""
    if kind == "r":
        return Log(lin.T @ x)
    if kind[0] == "x":
        return np.concatenate([Log(lin[:3, :3].T @ x[:3, :3]), x[:3, 3] - lin[:3, 3]])
    return x - lin


@dataclass(frozen=True)
class Calibration:
    """The camera-IMU calibration as window states (issue 16; OpenVINS / VINS-Fusion style).

    ``R_BC`` (C, 3, 3) and ``p_BC`` (C, 3) [m]: camera-in-body extrinsics of every camera;
    ``td`` [s]: camera-IMU time offset, an image stamped ``t`` was taken at IMU time ``t + td``.
    Its effect on an observation is first order, ``z(t) = z(t + td) - td z_dot`` with the feature's
    image velocity ``z_dot`` (normalized coordinates per second), so the track residual is
    ``Pi(h) - z + td z_dot``. ``intr`` (C, 8): each camera's ``[fu, fv, cu, cv]`` [px] and four
    distortion coefficients (zeros for ``none``), ``models`` their :data:`DISTORTION_CODES`; with
    ``intrinsics`` the residuals are raw pixels (CPI eq. 104), whitened by ``sigma * px_scale``.
    ``extrinsics``/``time_offset``/``intrinsics`` say which groups are states (the others stay at
    their values). The solver's calibration rows are ``[dtheta_0, dp_0, dtheta_1, dp_1, ..., dtd,
    k_0 (8), k_1 (8), ...]`` (:attr:`ext_col`, :attr:`td_col`, :attr:`intr_col`).
    """

    R_BC: Array
    p_BC: Array
    td: float = 0.0
    extrinsics: bool = False
    time_offset: bool = False
    intr: Array = field(default_factory=lambda: np.zeros((0, 8)))
    models: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    intrinsics: bool = False
    px_scale: float = 1.0

    @property
    def n_cams(self) -> int:
        return len(self.R_BC)

    @property
    def dim(self) -> int:
        """Number of calibration unknowns."""
        return (6 * self.extrinsics + 8 * self.intrinsics) * self.n_cams + int(self.time_offset)

    @property
    def ext_col(self) -> np.ndarray:
        """First calibration row of each camera's extrinsics (-1 where they are not estimated)."""
        cols = 6 * np.arange(self.n_cams, dtype=np.int64)
        return cols if self.extrinsics else np.full(self.n_cams, -1, np.int64)

    @property
    def td_col(self) -> int:
        """Calibration row of the time offset (-1 when it is not estimated)."""
        return 6 * self.n_cams * self.extrinsics if self.time_offset else -1

    @property
    def intr_col(self) -> np.ndarray:
        """First calibration row of each camera's intrinsics (-1 where they are not estimated)."""
        if not self.intrinsics:
            return np.full(self.n_cams, -1, np.int64)
        return 6 * self.n_cams * self.extrinsics + int(self.time_offset) + 8 * np.arange(self.n_cams, dtype=np.int64)

    def block_col(self, kind: str) -> int:
        """First calibration row of the block ``kind`` (``x<j>``, ``t`` or ``k<j>``)."""
        if kind == "t":
            return self.td_col
        return int((self.ext_col if kind[0] == "x" else self.intr_col)[int(kind[1:])])

    def blocks(self) -> list[tuple[int, str]]:
        """The calibration state blocks, in the order of their rows."""
        out = [(-1, f"x{j}") for j in range(self.n_cams)] if self.extrinsics else []
        out += [(-1, "t")] if self.time_offset else []
        return out + ([(-1, f"k{j}") for j in range(self.n_cams)] if self.intrinsics else [])

    def block_value(self, kind: str) -> Array:
        """A block's value: ``T_BC`` (4x4) of camera ``j`` for ``x<j>``, ``[td]`` for ``t``, the 8
        intrinsics for ``k<j>``."""
        if kind == "t":
            return np.array([self.td])
        if kind[0] == "k":
            return self.intr[int(kind[1:])].copy()
        j = int(kind[1:])
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.R_BC[j], self.p_BC[j]
        return T

    def retract(self, dc: Array) -> Calibration:
        """The calibration after the step ``dc`` (``R_BC Exp(dtheta)``, additive otherwise)."""
        R_BC, p_BC, td = self.R_BC, self.p_BC, self.td
        if self.extrinsics:
            d = np.asarray(dc[:6 * self.n_cams]).reshape(-1, 6)
            R_BC = np.array([R @ Exp(x[:3]) for R, x in zip(R_BC, d, strict=True)])
            p_BC = p_BC + d[:, 3:]
        if self.time_offset:
            td = td + float(dc[self.td_col])
        intr = self.intr
        if self.intrinsics:
            o = int(self.intr_col[0])
            intr = intr + np.asarray(dc[o:o + 8 * self.n_cams]).reshape(-1, 8)
        return dataclasses.replace(self, R_BC=R_BC, p_BC=p_BC, td=td, intr=intr)


@dataclass
class NavState:
    """Body state at one time: ``R_WB``, ``p_WB`` [m], ``v_W`` [m/s], biases [rad/s], [m/s^2]."""

    R: Array
    p: Array
    v: Array
    bg: Array
    ba: Array


@dataclass
class DensePrior:
    """Quadratic prior ``c + b^T d + 0.5 d^T H d`` with ``d = x [-] x_lin`` (CPI eq. 29–32).

    ``blocks``: the state blocks ``(frame index, kind)`` in the order of ``H``'s rows;
    ``x_lin``: their linearization points (3x3 rotations for ``r``, vectors otherwise);
    ``[-]`` is ``Log(R_lin^T R)`` for rotations (right perturbation) and subtraction otherwise.
    As in GTSAM's ``LinearContainerFactor`` the Jacobian of ``d`` is kept at the identity (the
    first estimate), which keeps the prior's null space fixed between marginalizations.
    """

    blocks: list[tuple[int, str]]
    x_lin: list[Array]
    H: Array
    b: Array
    c: float = 0.0
    # The solver's table of block kinds and linearization points, built once on first use.
    _table: tuple | None = field(default=None, repr=False, compare=False)

    def offsets(self) -> list[int]:
        """Row of each block in ``H``."""
        return np.cumsum([0] + [block_dim(k) for _, k in self.blocks])[:-1].tolist()

    def delta(self, value_of) -> Array:
        """``x [-] x_lin`` for the current values (``value_of(block)`` returns the block's value)."""
        parts = [_boxminus(blk[1], value_of(blk), lin) for blk, lin in zip(self.blocks, self.x_lin, strict=True)]
        return np.concatenate(parts) if parts else np.zeros(0)

    def with_diagonal(self, blocks: list[tuple[int, str]], x: list[Array], mean: Array, inv_var: Array) -> DensePrior:
        """This prior plus the independent diagonal priors ``0.5 sum inv_var (x - mean)^2`` of new
        vector blocks (rows of ``mean``/``inv_var``), linearized at their values ``x`` (exact: they
        are quadratic)."""
        d = np.concatenate([np.asarray(v, float) - m for v, m in zip(x, mean, strict=True)])
        iv = np.concatenate(list(inv_var))
        H = np.zeros((len(self.b) + len(iv),) * 2)
        H[:len(self.b), :len(self.b)] = self.H
        H[len(self.b):, len(self.b):] = np.diag(iv)
        return DensePrior(self.blocks + list(blocks), self.x_lin + [np.array(v, float) for v in x], H,
                          np.concatenate([self.b, iv * d]), self.c + 0.5 * float(iv @ d**2))

    def eliminate(self, drop: set[tuple[int, str]]) -> DensePrior:
        """The prior with the blocks ``drop`` marginalized out (Schur complement of the quadratic,
        CPI eq. 28: ``H_ss - H_sm H_mm^-1 H_ms``, ``b_s - H_sm H_mm^-1 b_m``, ``c - 0.5 b_m^T
        H_mm^-1 b_m``)."""
        offs = self.offsets()
        m, s, keep = [], [], []
        for q, blk in enumerate(self.blocks):
            rows = list(range(offs[q], offs[q] + block_dim(blk[1])))
            if blk in drop:
                m += rows
            else:
                s += rows
                keep.append(q)
        if not m:
            return self
        S, b_s, drop_c = schur_complement(self.H, self.b, np.array(m), np.array(s))
        return DensePrior([self.blocks[q] for q in keep], [self.x_lin[q] for q in keep], S, b_s, self.c - drop_c)


class PixelNoise(NamedTuple):
    """The rig as the track kernel reads it when the pixel noise is white in the raw images:
    ``intr`` (C, 8) each camera's ``[fu, fv, cu, cv, d0..d3]``, ``models`` (C,) their
    :data:`DISTORTION_CODES`, ``focal`` [px] the focal length that converts ``sigma_px`` to the
    normalized ``sigma`` (so ``sigma * focal`` is the noise in pixels)."""

    intr: Array
    models: np.ndarray
    focal: float


def _square_slices(rows: np.ndarray) -> list[tuple[tuple[slice, slice], tuple[slice, slice]]] | None:
    """``(rows of H, rows of the block)`` slice pairs covering ``H[np.ix_(rows, rows)]``, one per
    pair of contiguous runs of ``rows``; ``None`` when there are too many runs to gain."""
    if len(rows) == 0:
        return None
    cut = np.flatnonzero(np.diff(rows) != 1) + 1
    if len(cut) > 8:
        return None
    runs = [(slice(int(rows[a]), int(rows[a]) + b - a), slice(a, b))
            for a, b in zip(np.r_[0, cut].tolist(), np.r_[cut, len(rows)].tolist(), strict=True)]
    return [((hi, hj), (bi, bj)) for hi, bi in runs for hj, bj in runs]


def take_square(H: Array, rows: np.ndarray) -> Array:
    """``H[np.ix_(rows, rows)]``. The blocks of a prior or a separator keep the window's order, so
    ``rows`` is a few contiguous runs and slices replace the fancy-index gather (0.9 against 0.1 ms
    at 330 rows)."""
    pairs = _square_slices(rows)
    if pairs is None:
        return H[np.ix_(rows, rows)]
    out = np.empty((len(rows), len(rows)))
    for h, b in pairs:
        out[b] = H[h]
    return out


def put_square(H: Array, rows: np.ndarray, B: Array) -> None:
    """``H[np.ix_(rows, rows)] = B`` by contiguous runs (:func:`take_square`)."""
    pairs = _square_slices(rows)
    if pairs is None:
        H[np.ix_(rows, rows)] = B
        return
    for h, b in pairs:
        H[h] = B[b]


def schur_complement(H: Array, v: Array, m: np.ndarray, s: np.ndarray) -> tuple[Array, Array, float]:
    """Eliminate the rows ``m`` of the quadratic ``0.5 d^T H d - v^T d`` (CPI eq. 28): returns
    ``H_ss - H_sm H_mm^-1 H_ms`` (symmetrized), ``v_s - H_sm H_mm^-1 v_m`` and the constant
    ``0.5 v_m^T H_mm^-1 v_m`` by which the minimum over ``d_m`` lowers the cost (sign of ``v``
    either way: it enters squared). Raises ``np.linalg.LinAlgError`` when ``H_mm`` is not positive
    definite."""
    L = np.linalg.cholesky(H[np.ix_(m, m)])
    K = np.linalg.solve(L, np.column_stack([H[np.ix_(m, s)], v[m]]))
    S = take_square(H, s) - K[:, :-1].T @ K[:, :-1]
    return 0.5 * (S + S.T), v[s] - K[:, :-1].T @ K[:, -1], 0.5 * float(K[:, -1] @ K[:, -1])


@dataclass
class TrackPack:
    """All landmark tracks of the window in flat arrays (one numba call evaluates them all).

    ``rows``: landmark row of each track (T,); ``fr`` frame positions of the tracks' frames
    (anchor first), ``fr_start`` (T+1,); ``slot`` (per observation, 0 = anchor frame), ``cams``,
    ``xy``, ``vel`` (image velocities [1/s]), ``px`` (raw pixels), ``obs_start`` (T+1,), ``idx``
    (the store's observation row of each).
    """

    rows: np.ndarray
    fr: np.ndarray
    fr_start: np.ndarray
    slot: np.ndarray
    cams: np.ndarray
    xy: Array
    obs_start: np.ndarray
    vel: Array
    px: Array
    idx: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # store row of each observation


@dataclass
class WindowStore:
    """The window's states, landmarks, observations, IMU measurements and prior (module docstring)."""

    fid: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    t: Array = field(default_factory=lambda: np.zeros(0))
    R: Array = field(default_factory=lambda: np.zeros((0, 3, 3)))
    p: Array = field(default_factory=lambda: np.zeros((0, 3)))
    v: Array = field(default_factory=lambda: np.zeros((0, 3)))
    b: Array = field(default_factory=lambda: np.zeros((0, 6)))
    n_inertial: int = 0
    lm_feat: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    lm_x: Array = field(default_factory=lambda: np.zeros((0, 3)))
    lm_mean: Array = field(default_factory=lambda: np.zeros((0, 3)))
    lm_iv: Array = field(default_factory=lambda: np.zeros((0, 3)))
    o_frame: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    o_cam: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    o_feat: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    o_xy: Array = field(default_factory=lambda: np.zeros((0, 2)))
    # Image velocities [1/s] (time-offset state) and raw pixels (intrinsics states), one row per
    # observation while those states are estimated, else empty (:meth:`_obs_fields`).
    o_vel: Array = field(default_factory=lambda: np.zeros((0, 2)))
    o_px: Array = field(default_factory=lambda: np.zeros((0, 2)))
    imu: dict = field(default_factory=dict)
    # The rig when the pixel noise is white in the raw images (the pipeline's case: the track
    # kernel then whitens each normalized residual by the projection's Jacobian at the
    # measurement); None: isotropic ``sigma`` in normalized units.
    pixel_noise: PixelNoise | None = None
    prior: DensePrior | None = None
    calib: Calibration | None = None
    sl_feat: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    sl_x: Array = field(default_factory=lambda: np.zeros((0, 3)))
    sl_R: Array = field(default_factory=lambda: np.zeros((0, 3, 3)))
    sl_p: Array = field(default_factory=lambda: np.zeros((0, 3)))
    sl_fej: Array = field(default_factory=lambda: np.zeros((0, 3)))

    # ------------------------------------------------------------------------------- frames
    @property
    def n_frames(self) -> int:
        return len(self.fid)

    @property
    def first_inertial(self) -> int:
        """Window position of the oldest inertial frame."""
        return self.n_frames - self.n_inertial

    def pos(self, k: int) -> int:
        """Window position of frame index ``k`` (frames are consecutive indices, oldest first)."""
        i = int(k) - int(self.fid[0]) if len(self.fid) else -1
        if not 0 <= i < len(self.fid):
            raise KeyError(f"frame {k} is not in the window")
        return i

    def append_frame(self, k: int, t: float, s: NavState) -> None:
        """Add the newest frame (inertial) with state ``s``."""
        self.fid = np.append(self.fid, k)
        self.t = np.append(self.t, t)
        self.R = np.concatenate([self.R, np.asarray(s.R, float)[None]])
        self.p = np.concatenate([self.p, np.asarray(s.p, float)[None]])
        self.v = np.concatenate([self.v, np.asarray(s.v, float)[None]])
        self.b = np.concatenate([self.b, np.concatenate([s.bg, s.ba])[None]])
        self.n_inertial += 1

    def drop_oldest_frame(self) -> None:
        """Remove the oldest (pose-only) frame's state rows; its observations are the caller's."""
        for name in ("fid", "t", "R", "p", "v", "b"):
            setattr(self, name, getattr(self, name)[1:])

    def state(self, k: int) -> NavState:
        """Frame ``k``'s estimate; a pose-only frame reports the oldest inertial frame's ``v, b``."""
        i = self.pos(k)
        j = max(i, self.first_inertial)
        return NavState(self.R[i].copy(), self.p[i].copy(), self.v[j].copy(), self.b[j, :3].copy(),
                        self.b[j, 3:].copy())

    def block_values(self, blocks: list[tuple[int, str]]) -> list[Array]:
        """Copies of the current values of ``blocks`` (rotations 3x3, ``T_BC`` 4x4, vectors)."""
        slam_row = {f: i for i, f in enumerate(self.sl_feat.tolist())}
        frame = {"r": self.R, "p": self.p, "v": self.v, "b": self.b}
        return [self.sl_x[slam_row[f]].copy() if kind == "l" else
                self.calib.block_value(kind) if f < 0 else frame[kind][self.pos(f)].copy() for f, kind in blocks]

    def blocks(self) -> list[tuple[int, str]]:
        """All state blocks in the solver's order (per frame ``r, p`` and, if inertial, ``v, b``)."""
        out = []
        for i, k in enumerate(self.fid.tolist()):
            out += [(k, "r"), (k, "p")] + ([(k, "v"), (k, "b")] if i >= self.first_inertial else [])
        out += self.calib.blocks() if self.calib is not None else []
        return out + [(f, "l") for f in self.sl_feat.tolist()]

    def block_rows(self, blocks: list[tuple[int, str]], frame_off: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Solver rows of ``blocks`` (concatenated, block after block) and each block's dimension,
        given the frames' first rows ``frame_off`` (:meth:`frame_offsets`)."""
        slam0 = self.slam_offset()
        calib0 = slam0 - (self.calib.dim if self.calib is not None else 0)
        slam_row = {f: i for i, f in enumerate(self.sl_feat.tolist())}
        starts = [slam0 + 3 * slam_row[f] if kind == "l" else calib0 + self.calib.block_col(kind) if f < 0
                  else int(frame_off[self.pos(f)]) + _BLOCK_ROW[kind] for f, kind in blocks]
        dims = np.array([block_dim(kind) for _, kind in blocks], np.int64)
        if not blocks:
            return np.zeros(0, np.int64), dims
        first = np.repeat(np.asarray(starts, np.int64) - np.r_[0, np.cumsum(dims)[:-1]], dims)
        return first + np.arange(int(dims.sum())), dims

    def frame_offsets(self) -> tuple[np.ndarray, int]:
        """First solver row of each frame and the number of state unknowns (calibration and SLAM
        landmarks included)."""
        dims = np.where(np.arange(self.n_frames) >= self.first_inertial, 15, 6)
        off = np.concatenate([[0], np.cumsum(dims)]).astype(np.int64)
        return off[:-1], int(off[-1]) + (self.calib.dim if self.calib is not None else 0) + 3 * len(self.sl_feat)

    def calib_offset(self) -> int:
        """First solver row of the calibration states (they follow every frame's)."""
        return self.slam_offset() - (self.calib.dim if self.calib is not None else 0)

    def slam_offset(self) -> int:
        """First solver row of the SLAM landmarks (they follow the calibration's)."""
        return self.frame_offsets()[1] - 3 * len(self.sl_feat)

    def copy_states(self) -> tuple:
        """``(R, p, v, b, lms, calib, slam)``: the solver's state tuple (``calib`` is immutable)."""
        return (self.R.copy(), self.p.copy(), self.v.copy(), self.b.copy(), self.lm_x.copy(), self.calib,
                self.sl_x.copy())

    def set_states(self, states: tuple) -> None:
        self.R, self.p, self.v, self.b, self.lm_x, self.calib, self.sl_x = states

    # --------------------------------------------------------------------------- landmarks
    def landmark_rows(self, feats: np.ndarray) -> np.ndarray:
        """Landmark row of each feature id in ``feats`` (-1 where the feature has none)."""
        return rows_of(self.lm_feat, feats)

    def add_landmark(self, feat: int, x: Array, inv_var: Array) -> None:
        self.lm_feat = np.append(self.lm_feat, feat)
        self.lm_x = np.concatenate([self.lm_x, x[None]])
        self.lm_mean = np.concatenate([self.lm_mean, x[None]])
        self.lm_iv = np.concatenate([self.lm_iv, inv_var[None]])

    def remove_landmarks(self, rows: np.ndarray) -> None:
        keep = np.ones(len(self.lm_feat), bool)
        keep[rows] = False
        for name in ("lm_feat", "lm_x", "lm_mean", "lm_iv"):
            setattr(self, name, getattr(self, name)[keep])

    # ----------------------------------------------------------------------- SLAM landmarks
    def slam_rows(self, feats: np.ndarray) -> np.ndarray:
        """SLAM landmark row of each feature id in ``feats`` (-1 where it is not one)."""
        return rows_of(self.sl_feat, feats)

    def add_slam(self, feats: np.ndarray, x: Array, R_WC: Array, p_WC: Array) -> None:
        """New SLAM landmarks (ids, ``[alpha, beta, rho]``, fixed anchor camera poses)."""
        self.sl_feat = np.concatenate([self.sl_feat, np.asarray(feats, np.int64)])
        self.sl_x = np.concatenate([self.sl_x, np.asarray(x, float).reshape(-1, 3)])
        self.sl_R = np.concatenate([self.sl_R, np.asarray(R_WC, float).reshape(-1, 3, 3)])
        self.sl_p = np.concatenate([self.sl_p, np.asarray(p_WC, float).reshape(-1, 3)])
        self.sl_fej = np.concatenate([self.sl_fej, np.asarray(x, float).reshape(-1, 3)])

    def remove_slam(self, rows: np.ndarray) -> None:
        keep = np.ones(len(self.sl_feat), bool)
        keep[rows] = False
        for name in ("sl_feat", "sl_x", "sl_R", "sl_p", "sl_fej"):
            setattr(self, name, getattr(self, name)[keep])

    def slam_tracks(self, frame: int | None = None) -> TrackPack:
        """The SLAM landmarks' observations (all, or only those of frame index ``frame``) as flat
        tracks: ``rows`` SLAM rows, ``fr`` the observing frames' positions, ``slot`` 1-based
        (slot 0 is the fixed anchor, no frame)."""
        rows_of_obs = self.slam_rows(self.o_feat)
        sel = rows_of_obs >= 0
        if frame is not None:
            sel &= self.o_frame == frame
        return _pack(self, np.flatnonzero(sel), rows_of_obs, anchor_slot=True)

    # ------------------------------------------------------------------------ observations
    def add_observations(self, k: int, cams: np.ndarray, feats: np.ndarray, xy: Array,
                         px: Array | None = None) -> None:
        """Append frame ``k``'s observations (image velocity zero until the estimator sets it;
        ``px``: their raw pixels, needed only when the intrinsics are states)."""
        n = len(cams)
        fields = self._obs_fields()
        if "o_vel" in fields:
            self.o_vel = np.concatenate([self.o_vel, np.zeros((n, 2))])
        if "o_px" in fields:
            self.o_px = np.concatenate([self.o_px, np.asarray(px, float)])
        self.o_frame = np.concatenate([self.o_frame, np.full(n, k, np.int64)])
        self.o_cam = np.concatenate([self.o_cam, cams.astype(np.int64)])
        self.o_feat = np.concatenate([self.o_feat, feats.astype(np.int64)])
        self.o_xy = np.concatenate([self.o_xy, np.asarray(xy, float).reshape(-1, 2)])

    def keep_observations(self, keep: np.ndarray) -> None:
        for name in self._obs_fields():
            setattr(self, name, getattr(self, name)[keep])

    def _obs_fields(self) -> tuple[str, ...]:
        """The per-observation arrays in use: velocities and raw pixels only while the time offset
        or the intrinsics are states (the default run does not pay for them)."""
        c = self.calib
        return (("o_frame", "o_cam", "o_feat", "o_xy") + (("o_vel",) if c is not None and c.time_offset else ())
                + (("o_px",) if c is not None and c.intrinsics else ()))

    def trim_to_cam0_start(self, feats: np.ndarray) -> None:
        """Drop leading frames without a camera-0 observation from the segments of ``feats``
        (a segment is anchored in camera 0 at its first frame)."""
        if len(feats) == 0:
            return
        sel = np.isin(self.o_feat, feats)
        # First frame with a camera-0 observation of each feature; earlier rows go.
        idx = np.flatnonzero(sel & (self.o_cam == 0))
        first = {}
        for f, k in zip(self.o_feat[idx].tolist(), self.o_frame[idx].tolist(), strict=True):
            first.setdefault(f, k)
        rows = np.flatnonzero(sel)
        start = np.array([first.get(f, np.iinfo(np.int64).max) for f in self.o_feat[rows].tolist()], np.int64)
        drop = rows[self.o_frame[rows] < start]
        if len(drop):
            keep = np.ones(len(self.o_frame), bool)
            keep[drop] = False
            self.keep_observations(keep)

    def tracks(self, rows: np.ndarray | None = None) -> TrackPack:
        """The landmark tracks as flat arrays (all landmarks, or the landmark ``rows``)."""
        if rows is not None and len(rows) == 0:
            return _pack(self, np.zeros(0, np.int64), np.zeros(0, np.int64))
        lm_of_obs = self.landmark_rows(self.o_feat)
        sel = lm_of_obs >= 0 if rows is None else np.isin(lm_of_obs, rows)
        return _pack(self, np.flatnonzero(sel), lm_of_obs)


def rows_of(ids: np.ndarray, feats: np.ndarray) -> np.ndarray:
    """Position in ``ids`` of each of ``feats`` (-1 where absent)."""
    out = np.full(len(feats), -1, np.int64)
    if len(ids) == 0 or len(feats) == 0:
        return out
    order = np.argsort(ids, kind="stable")
    srt = ids[order]
    i = np.minimum(np.searchsorted(srt, feats), len(srt) - 1)
    hit = srt[i] == feats
    out[hit] = order[i[hit]]
    return out


def _pack(st: WindowStore, idx: np.ndarray, owner: np.ndarray, anchor_slot: bool = False) -> TrackPack:
    """The observations ``idx`` grouped into tracks by ``owner[idx]`` (their landmark row), frame
    order inside a track; ``anchor_slot``: slots count from 1 (slot 0 is a fixed anchor, no frame)."""
    lm = owner[idx]
    order = np.argsort(lm, kind="stable")  # arrival (= frame) order inside a track
    idx, lm = idx[order], lm[order]
    fpos = st.o_frame[idx] - (st.fid[0] if len(st.fid) else 0)  # frames are consecutive indices
    new_track = np.ones(len(lm), bool)
    np.not_equal(lm[1:], lm[:-1], out=new_track[1:])
    new_pair = new_track.copy()
    new_pair[1:] |= fpos[1:] != fpos[:-1]
    track_id = np.cumsum(new_track) - 1
    pair_id = np.cumsum(new_pair) - 1
    tr_first_pair = pair_id[new_track]
    slot = pair_id - tr_first_pair[track_id] + int(anchor_slot)
    fr_start = np.append(tr_first_pair, pair_id[-1] + 1 if len(lm) else 0).astype(np.int64)
    obs_start = np.append(np.flatnonzero(new_track), len(lm)).astype(np.int64)
    return TrackPack(lm[new_track], fpos[new_pair].astype(np.int64), fr_start, slot.astype(np.int64),
                     st.o_cam[idx], np.ascontiguousarray(st.o_xy[idx]), obs_start,
                     *(np.ascontiguousarray(getattr(st, f)[idx]) if f in st._obs_fields() else np.zeros((0, 2))
                       for f in ("o_vel", "o_px")), idx)
