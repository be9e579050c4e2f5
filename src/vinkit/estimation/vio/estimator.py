"""Tightly-coupled sliding-window VIO (CPI Sec. 3.1–3.2, 5.1, 7.1) on GTSAM.

The window holds an *inertial window* of the newest frames with full states ``R, P, V, B``
connected by our preintegrated IMU factors, and a *pose window* of older pose-only clones
``R, P``. Features enter as inverse-depth landmarks anchored in camera 0 at their first in-window
frame (eq. 108–111) with one robust (Cauchy) track factor each. Every frame: predict with the IMU,
add the new factors, optimize the whole window (eq. 107; Gauss–Newton/LM with the landmarks
eliminated analytically, :mod:`.solver`, or GTSAM's Levenberg–Marquardt), reject bad landmarks, then marginalize (eq. 25–35): first the oldest inertial frame's velocity and biases
(it joins the pose window), then, when the pose window is full, its oldest pose with every
landmark that pose has seen. The new prior absorbs the old one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import gtsam
import numpy as np

from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.estimation.vio import imu_adapter
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.factors import (
    B,
    CameraExtrinsics,
    L,
    P,
    R,
    TrackObservations,
    V,
    _Track,
    inverse_depth_residuals,
    observation_factors,
)
from vinkit.estimation.vio.marginalization import marginalize
from vinkit.estimation.vio.solver import LandmarkPrior, optimize_window
from vinkit.geometry import gravity_vector
from vinkit.geometry.so3 import Array
from vinkit.imu import window_slice
from vinkit.sensors import ImuNoise

__all__ = ["FrameEstimate", "NavState", "SlidingWindowVio"]


@dataclass
class NavState:
    """Body state at one time: ``R_WB``, ``p_WB`` [m], ``v_W`` [m/s], biases [rad/s], [m/s^2]."""

    R: Array
    p: Array
    v: Array
    bg: Array
    ba: Array


@dataclass
class FrameEstimate:
    """The estimate of one frame right after its window optimization (causal output)."""

    t: float
    t_ns: int
    state: NavState
    n_landmarks: int
    timing: dict[str, float]
    cov: Array | None = None  # 6x6 covariance of [dtheta (right perturbation), p] when requested
    landmarks: tuple[np.ndarray, Array] | None = None  # in-window (ids (M,), p_W (M, 3) [m])


@dataclass
class _Feature:
    """Observations of one feature id since its current segment started (frames in the window)."""

    frames: list[int] = field(default_factory=list)
    cams: list[int] = field(default_factory=list)
    xy: list[Array] = field(default_factory=list)
    landmark: int | None = None  # landmark key index when it is in the graph

    def drop_frames(self, keep) -> None:
        """Keep the observations whose frame satisfies ``keep(frame)``, then drop leading frames
        without a camera-0 observation (a segment is anchored in camera 0)."""
        idx = [i for i, f in enumerate(self.frames) if keep(f)]
        while idx and not any(self.frames[i] == self.frames[idx[0]] and self.cams[i] == 0 for i in idx):
            first = self.frames[idx[0]]
            idx = [i for i in idx if self.frames[i] != first]
        self.frames = [self.frames[i] for i in idx]
        self.cams = [self.cams[i] for i in idx]
        self.xy = [self.xy[i] for i in idx]

    def observations(self) -> TrackObservations:
        frames = np.asarray(self.frames)
        return TrackObservations(int(frames[0]), frames, np.asarray(self.cams), np.asarray(self.xy))


class SlidingWindowVio:
    """Sliding-window VIO on feature tracks + IMU (see module docstring).

    Args:
        ext: camera-in-body extrinsics (camera 0 is the anchor camera).
        imu_t, imu_gyro, imu_accel: IMU samples (times [s] relative to the data's origin).
        noise: IMU continuous noise densities.
        focal: focal length [px] that converts ``sigma_px`` to normalized coordinates.
        config: window sizes, noise, robust loss, priors.
    """

    def __init__(
        self,
        ext: CameraExtrinsics,
        imu_t: Array,
        imu_gyro: Array,
        imu_accel: Array,
        noise: ImuNoise,
        focal: float,
        config: VioConfig | None = None,
    ):
        self.cfg = config or VioConfig()
        self.ext = ext
        self.imu = (np.asarray(imu_t, float), np.asarray(imu_gyro, float), np.asarray(imu_accel, float))
        self.noise = noise.scaled(self.cfg.imu_noise_scale) if self.cfg.imu_noise_scale != 1.0 else noise
        self.sigma = self.cfg.sigma_px / focal
        self.g = gravity_vector(self.cfg.gravity)
        self.values = gtsam.Values()
        self.factors: dict[int, tuple[gtsam.NonlinearFactor, frozenset[int]]] = {}
        self._next_factor = 0
        # What the Schur solver evaluates itself: factor id -> its track or landmark prior.
        self._native: dict[int, _Track | LandmarkPrior] = {}
        # Landmark key -> largest reprojection error after the last Schur-solver optimization.
        self._max_error: dict[int, float] = {}
        self.frames: list[tuple[int, float]] = []  # (frame index, t) in the window, oldest first
        self.inertial: list[int] = []  # frame indices that still have V, B
        self.imu_factors: dict[int, tuple[int, object]] = {}  # frame k -> (factor id, pim) of k -> k+1
        self.features: dict[int, _Feature] = {}
        self.track_factor_ids: dict[int, list[int]] = {}  # landmark -> its visual factor ids
        self._next_landmark = 0
        self._k = -1

    # ------------------------------------------------------------------------------ bookkeeping
    def _add(self, factor: gtsam.NonlinearFactor) -> int:
        fid = self._next_factor
        self._next_factor += 1
        self.factors[fid] = (factor, frozenset(factor.keys()))
        return fid

    def _remove_landmark(self, lm: int) -> None:
        del self.track_factor_ids[lm]
        self._drop_factors_with(L(lm))
        self.values.erase(L(lm))

    def _drop_factors_with(self, key: int) -> None:
        for fid in [f for f, (_, keys) in self.factors.items() if key in keys]:
            del self.factors[fid]

    def landmarks_world(self) -> tuple[np.ndarray, Array]:
        """Feature ids (M,) and positions (M, 3) in W [m] of the landmarks now in the graph (eq. 108 inverted:
        ``p_C = [alpha, beta, 1] / rho`` in the anchor's camera 0, then ``p_W = R_WB (R_BC p_C +
        p_BC) + p_WB`` with the anchor frame's current pose)."""
        ids, out, poses = [], [], {}
        for fid, feat in self.features.items():
            if feat.landmark is None or feat.landmark not in self.track_factor_ids:
                continue
            alpha, beta, rho = self.values.atVector(L(feat.landmark))
            a = feat.frames[0]
            if a not in poses:
                poses[a] = (self.values.atRot3(R(a)).matrix(), self.values.atVector(P(a)))
            p_B = self.ext.R_BC[0] @ (np.array([alpha, beta, 1.0]) / rho) + self.ext.p_BC[0]
            ids.append(fid)
            out.append(poses[a][0] @ p_B + poses[a][1])
        return np.array(ids, dtype=np.int64), np.array(out).reshape(-1, 3)

    def state(self, k: int) -> NavState:
        """Current estimate of frame ``k`` (velocity/biases of the newest inertial frame if gone)."""
        kv = k if k in self.inertial else self.inertial[0]
        b = self.values.atVector(B(kv))
        return NavState(
            self.values.atRot3(R(k)).matrix(), self.values.atVector(P(k)), self.values.atVector(V(kv)),
            b[:3], b[3:],
        )

    # --------------------------------------------------------------------------- initialization
    def initialize(self, t: float, t_ns: int, obs_cams: np.ndarray, obs_ids: np.ndarray, obs_xy: Array,
                   state: NavState) -> FrameEstimate:
        """Start the window at the first frame with ``state`` and the initial prior (config sigmas)."""
        if self._k >= 0:
            raise VinkitError("the estimator is already initialized")
        self._k = 0
        self._insert_frame(0, t, state)
        c = self.cfg
        # Orientation prior: tilt and yaw sigmas are about world axes; right perturbations are in
        # the body frame, so the covariance is R^T diag(.) R.
        Sw = np.diag([c.init_sigma_tilt**2, c.init_sigma_tilt**2, c.init_sigma_yaw**2])
        Sb = state.R.T @ Sw @ state.R
        self._add(gtsam.PriorFactorRot3(R(0), gtsam.Rot3(state.R), gtsam.noiseModel.Gaussian.Covariance(Sb)))
        self._add(gtsam.PriorFactorVector(P(0), state.p, gtsam.noiseModel.Isotropic.Sigma(3, c.init_sigma_p)))
        self._add(gtsam.PriorFactorVector(V(0), state.v, gtsam.noiseModel.Isotropic.Sigma(3, c.init_sigma_v)))
        sig_b = np.repeat([c.init_sigma_bg, c.init_sigma_ba], 3)
        self._add(gtsam.PriorFactorVector(B(0), np.concatenate([state.bg, state.ba]),
                                          gtsam.noiseModel.Diagonal.Sigmas(sig_b)))
        self._observe(0, obs_cams, obs_ids, obs_xy)
        return FrameEstimate(t, t_ns, self.state(0), 0, {},
                             self.pose_covariance(0) if self.cfg.covariance else None)

    def _insert_frame(self, k: int, t: float, s: NavState) -> None:
        self.values.insert(R(k), gtsam.Rot3(s.R))
        self.values.insert(P(k), np.asarray(s.p, float))
        self.values.insert(V(k), np.asarray(s.v, float))
        self.values.insert(B(k), np.concatenate([s.bg, s.ba]))
        self.frames.append((k, t))
        self.inertial.append(k)

    # ------------------------------------------------------------------------------ processing
    def add_frame(self, t: float, t_ns: int, obs_cams: np.ndarray, obs_ids: np.ndarray,
                  obs_xy: Array) -> FrameEstimate:
        """Process the image at time ``t`` [s] with its observations (camera, feature id, xy)."""
        if self._k < 0:
            raise VinkitError("call initialize() before add_frame()")
        k_prev, t_prev = self.frames[-1]
        if not t > t_prev:
            raise VinkitError(f"frame time {t:.6f} s does not increase (previous frame {t_prev:.6f} s)")
        timing: dict[str, float] = {}
        tic = time.perf_counter()
        k = k_prev + 1
        self._k = k
        prev = self.state(k_prev)
        pim = self._preintegrate(t_prev, t, prev)
        self._insert_frame(k, t, imu_adapter.predict(pim, prev, self.g))
        self.imu_factors[k_prev] = (self._add(imu_adapter.factor(pim, k_prev, k, self.g)), pim)
        timing["preintegration"] = time.perf_counter() - tic

        tic = time.perf_counter()
        self._observe(k, obs_cams, obs_ids, obs_xy)
        timing["features"] = time.perf_counter() - tic

        tic = time.perf_counter()
        self._optimize()
        self._reject_landmarks()
        self._reintegrate()
        timing["optimization"] = time.perf_counter() - tic

        self._check_divergence(t)
        est = FrameEstimate(t, t_ns, self.state(k), len(self.track_factor_ids), timing,
                            self.pose_covariance(k) if self.cfg.covariance else None,
                            self.landmarks_world() if self.cfg.record_landmarks else None)
        tic = time.perf_counter()
        self._marginalize()
        timing["marginalization"] = time.perf_counter() - tic
        return est

    def _check_divergence(self, t: float) -> None:
        """Stop with a message rather than emit a wrong trajectory (non-finite or absurd state)."""
        s = self.state(self._k)
        values = np.concatenate([s.R.ravel(), s.p, s.v, s.bg, s.ba])
        if not np.all(np.isfinite(values)) or np.linalg.norm(s.v) > self.cfg.max_speed:
            raise DegenerateProblemError(
                f"the estimate diverged at t = {t:.3f} s (|v| = {np.linalg.norm(s.v):.1f} m/s); "
                "check the IMU noise, the calibration and the time alignment of the streams")

    def _preintegrate(self, t0: float, t1: float, s: NavState):
        t, gyro, accel = self.imu
        if not (t[0] <= t0 and t[-1] >= t1):
            raise VinkitError(
                f"no IMU data covering the camera interval [{t0:.6f}, {t1:.6f}] s "
                f"(IMU spans [{t[0]:.6f}, {t[-1]:.6f}] s)"
            )
        sl = window_slice(t, t0, t1)
        return imu_adapter.preintegrate(t[sl], gyro[sl], accel[sl], t0, t1, self.cfg.model, s.bg, s.ba,
                                        self.noise, self.cfg.gravity, R_lin=s.R)

    def _reintegrate(self) -> None:
        """Re-preintegrate IMU factors whose bias estimate moved beyond first-order validity."""
        for k0, (fid, pim) in list(self.imu_factors.items()):
            if k0 not in self.inertial:
                continue
            s = self.state(k0)
            if imu_adapter.needs_reintegration(pim, s.bg, s.ba, s.R):
                times = dict(self.frames)
                new = self._preintegrate(times[k0], times[k0 + 1], s)
                del self.factors[fid]
                self.imu_factors[k0] = (self._add(imu_adapter.factor(new, k0, k0 + 1, self.g)), new)

    # ------------------------------------------------------------------------------- features
    def _observe(self, k: int, cams: np.ndarray, ids: np.ndarray, xy: Array) -> None:
        """Append observations of frame ``k``; (re)build the track factors of the landmarks."""
        touched = set()
        for c, fid, z in zip(np.asarray(cams), np.asarray(ids), np.asarray(xy), strict=True):
            if c >= self.ext.n_cams:
                continue
            feat = self.features.get(int(fid))
            if feat is None:
                if c != 0:  # a segment is anchored in camera 0
                    continue
                feat = self.features[int(fid)] = _Feature()
            feat.frames.append(k)
            feat.cams.append(int(c))
            feat.xy.append(np.asarray(z, float))
            touched.add(int(fid))
        for fid in touched:
            feat = self.features[fid]
            if feat.landmark is None:
                self._try_create_landmark(feat)
            else:
                self._rebuild_track(feat)

    def _rebuild_track(self, feat: _Feature) -> None:
        lm = feat.landmark
        for fid in self.track_factor_ids.get(lm, []):
            del self.factors[fid]
        if self.cfg.visual_factor == "track":
            track = _Track(feat.observations(), L(lm), self.ext, self.sigma, self.cfg.cauchy_k)
            fid = self._add(track.custom_factor())
            self._native[fid] = track
            self.track_factor_ids[lm] = [fid]
        else:
            made = observation_factors(feat.observations(), L(lm), self.ext, self.sigma, self.cfg.cauchy_k)
            self.track_factor_ids[lm] = [self._add(f) for f in made]

    def _try_create_landmark(self, feat: _Feature) -> None:
        frames = np.asarray(feat.frames)
        n_frames = len(np.unique(frames))
        stereo = np.any(np.asarray(feat.cams) != 0)
        if n_frames < (2 if stereo else self.cfg.min_track_frames):
            return
        obs = feat.observations()
        lm = self._triangulate(obs)
        if lm is None:
            return
        key = self._next_landmark
        self._next_landmark += 1
        feat.landmark = key
        self.values.insert(L(key), lm)
        sigmas = np.array([1.0, 1.0, self.cfg.rho_prior_sigma])
        fid = self._add(gtsam.PriorFactorVector(L(key), lm, gtsam.noiseModel.Diagonal.Sigmas(sigmas)))
        self._native[fid] = LandmarkPrior(lm.copy(), 1.0 / sigmas**2)
        self._rebuild_track(feat)

    def _triangulate(self, obs: TrackObservations) -> Array | None:
        """Inverse-depth ``[alpha, beta, rho]`` from all observations (linear least squares in the
        anchor camera frame); low parallax keeps the bearing and takes the depth from the fit
        clamped to ``[min_depth, max_depth]``."""
        a = obs.anchor
        R_a = self.values.atRot3(R(a)).matrix()
        p_a = self.values.atVector(P(a))
        R_C0 = R_a @ self.ext.R_BC[0]
        p_C0 = R_a @ self.ext.p_BC[0] + p_a
        anchor_obs = np.flatnonzero((obs.frames == a) & (obs.cams == 0))
        alpha, beta = obs.xy[anchor_obs[0]]
        poses = {int(f): (self.values.atRot3(R(int(f))).matrix(), self.values.atVector(P(int(f))))
                 for f in np.unique(obs.frames)}
        R_k = np.array([poses[int(f)][0] for f in obs.frames])
        p_k = np.array([poses[int(f)][1] for f in obs.frames])
        R_WC = R_k @ self.ext.R_BC[obs.cams]  # (N, 3, 3)
        p_WC = np.einsum("nij,nj->ni", R_k, self.ext.p_BC[obs.cams]) + p_k
        # Point in anchor camera: X = d * [alpha, beta, 1]; in camera n: R_CA X + p_CA with
        # R_CA = R_WC^T R_C0, p_CA = R_WC^T (p_C0 - p_WC).
        b = np.einsum("nji,j->ni", R_WC, R_C0 @ np.array([alpha, beta, 1.0]))
        p_CA = np.einsum("nji,nj->ni", R_WC, p_C0 - p_WC)
        # Cross-product constraints z x (d b + p_CA) = 0 (two independent rows per observation).
        zz = np.column_stack([obs.xy, np.ones(len(obs.xy))])
        A = np.cross(zz, b)[:, :2].ravel()
        y = -np.cross(zz, p_CA)[:, :2].ravel()
        denom = float(A @ A)
        d = self.cfg.max_depth if denom < 1e-12 else float(A @ y) / denom
        if not np.isfinite(d) or d <= 0:
            return None
        d = float(np.clip(d, self.cfg.min_depth, self.cfg.max_depth))
        return np.array([alpha, beta, 1.0 / d])

    def _reject_landmarks(self) -> None:
        """Remove landmarks behind/too close to a camera or with a gross reprojection error."""
        thr = self.cfg.max_reproj_px * self.sigma / self.cfg.sigma_px
        # Every window pose read once (not once per observation).
        poses = {k: (self.values.atRot3(R(k)).matrix(), self.values.atVector(P(k))) for k, _ in self.frames}
        for feat in self.features.values():
            lm = feat.landmark
            if lm is None or lm not in self.track_factor_ids:
                continue
            x = self.values.atVector(L(lm))
            e_max = self._max_error.get(L(lm))
            if e_max is None:
                obs = feat.observations()
                R_a, p_a = poses[obs.anchor]
                R_k = np.array([poses[f][0] for f in feat.frames])
                p_k = np.array([poses[f][1] for f in feat.frames])
                e_max = np.max(np.abs(inverse_depth_residuals(x, R_a, p_a, R_k, p_k, obs.cams, obs.xy, self.ext)))
            bad = x[2] < 1.0 / self.cfg.max_depth * 0.5 or x[2] > 1.0 / self.cfg.min_depth or e_max > thr
            if bad:
                self._remove_landmark(lm)
                # Restart the track from the newest frame (its older observations are spent).
                feat.drop_frames(lambda f: f == self._k)
                feat.landmark = None
        self.features = {f: v for f, v in self.features.items() if v.frames}

    # ---------------------------------------------------------------------------- optimization
    def _graph(self) -> gtsam.NonlinearFactorGraph:
        graph = gtsam.NonlinearFactorGraph()
        for f, _ in self.factors.values():
            graph.add(f)
        return graph

    def _optimize(self) -> None:
        self._max_error = {}
        if self.cfg.solver == "schur" and self.cfg.visual_factor == "track":
            self._optimize_schur()
            return
        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(self.cfg.max_iterations)
        params.setRelativeErrorTol(self.cfg.rel_error_tol)
        params.setAbsoluteErrorTol(1e-9)
        opt = gtsam.LevenbergMarquardtOptimizer(self._graph(), self.values, params)
        self.values = opt.optimize()

    def _optimize_schur(self) -> None:
        """:func:`optimize_window` on the same factors as the GTSAM path."""
        self._native = {fid: v for fid, v in self._native.items() if fid in self.factors}
        priors: dict[int, LandmarkPrior] = {}
        tracks: dict[int, _Track] = {}
        others = gtsam.NonlinearFactorGraph()
        for fid, (f, keys) in self.factors.items():
            native = self._native.get(fid)
            if isinstance(native, LandmarkPrior):
                priors[next(iter(keys))] = native
            elif native is not None:
                tracks[native.keys[0]] = native
            else:
                others.add(f)
        self.values, self._max_error = optimize_window(
            self.values, [(k, t, priors[k]) for k, t in tracks.items()], others, self.cfg.max_iterations,
            self.cfg.rel_error_tol)

    def pose_covariance(self, k: int) -> Array:
        """Marginal 6x6 covariance of frame ``k``'s ``[dtheta, p]`` (right perturbation of ``R_WB``,
        world-frame position) given everything in the window, its prior included."""
        marginals = gtsam.Marginals(self._graph(), self.values)
        return marginals.jointMarginalCovariance(gtsam.KeyVector([R(k), P(k)])).fullMatrix()

    # -------------------------------------------------------------------------- marginalization
    def _marginalize(self) -> None:
        if len(self.inertial) > self.cfg.inertial_window:
            k = self.inertial[0]
            self._marginalize_keys([V(k), B(k)])
            self.inertial.pop(0)
            self.imu_factors.pop(k, None)
        n_pose = len(self.frames) - len(self.inertial)
        if n_pose > self.cfg.pose_window:
            k, _ = self.frames[0]
            lms = [f.landmark for f in self.features.values()
                   if f.landmark is not None and k in f.frames]
            self._marginalize_keys([R(k), P(k)] + [L(lm) for lm in lms])
            self.frames.pop(0)
            for fid in list(self.features):
                feat = self.features[fid]
                if feat.landmark in lms:
                    # The landmark and all its in-window observations are now in the prior; a
                    # later observation of the same feature id starts a new segment.
                    self.track_factor_ids.pop(feat.landmark, None)
                    del self.features[fid]
                elif k in feat.frames:
                    feat.drop_frames(lambda f, k=k: f != k)
                    if not feat.frames:
                        del self.features[fid]

    def _marginalize_keys(self, keys: list[int]) -> None:
        kset = set(keys)
        ids = [fid for fid, (_, fk) in self.factors.items() if fk & kset]
        factors = [self.factors[fid][0] for fid in ids]
        try:
            priors = marginalize(factors, self.values, keys)
        except DegenerateProblemError:
            # Keep the estimator running: drop (not marginalize) the landmarks, retry the rest.
            lm_keys = [key for key in keys if gtsam.Symbol(key).chr() == ord("l")]
            if not lm_keys:
                raise
            for key in lm_keys:
                self._drop_factors_with(key)
                self.values.erase(key)
            self._marginalize_keys([key for key in keys if key not in lm_keys])
            return
        for fid in ids:
            del self.factors[fid]
        for key in keys:
            self.values.erase(key)
        for p in priors:
            self._add(p)
