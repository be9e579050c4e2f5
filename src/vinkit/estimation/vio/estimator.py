"""Tightly-coupled sliding-window VIO (CPI Sec. 3.1–3.2, 5.1, 7.1).

The window (:class:`~.window.WindowStore`, one structure of arrays) holds an *inertial window* of
the newest frames with full states ``R, p, v, b`` connected by our preintegrated IMU factors, and
a *pose window* of older pose-only clones ``R, p``. Features enter as inverse-depth landmarks
anchored in camera 0 at their first in-window frame (eq. 108–111), each with a robust (Cauchy)
track of all its in-window observations. Every frame: predict with the IMU, add the
observations, optimize the whole window (eq. 107; Gauss–Newton/LM with the landmarks eliminated
analytically, :mod:`.solver`, or GTSAM's Levenberg–Marquardt on the same factors,
:mod:`.reference`), reject bad landmarks, then marginalize (eq. 25–35, :mod:`.marginalization`):
first the oldest inertial frame's velocity and biases (it joins the pose window), then, when the
pose window is full, its oldest pose with every landmark that pose has seen. The new dense prior
absorbs the old one.

Long-lived landmarks (``VioConfig.slam_landmarks``, OpenVINS' SLAM features): before the oldest
pose goes, up to that many of its landmarks that are still tracked become states of the dense
system instead (:meth:`SlidingWindowVio._promote`), re-anchored in the camera pose of their anchor
frame frozen at its current estimate (a change of variables, exact). Only the oldest frame's
observations of them are marginalized; they keep constraining the window for as long as their
track lasts, and are marginalized out of the prior when it has no observation left in the window.
Without them a track is cut every ``inertial_window + pose_window`` frames (1.4 s at 10 Hz) and
what its landmark taught the window survives only as a linearized relation between poses.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numba import njit

from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.estimation.vio import imu_adapter
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.factors import CameraExtrinsics
from vinkit.estimation.vio.marginalization import marginal_prior
from vinkit.estimation.vio.solver import WindowProblem, optimize_window
from vinkit.estimation.vio.window import (
    DISTORTION_CODES,
    Calibration,
    DensePrior,
    NavState,
    PixelNoise,
    WindowStore,
    rows_of,
)
from vinkit.geometry import gravity_vector
from vinkit.geometry.so3 import Array
from vinkit.geometry.so3_nb import mm
from vinkit.imu import window_slice
from vinkit.sensors import CameraCalibration, ImuNoise
from vinkit.vision.camera import CameraModel

__all__ = ["FrameEstimate", "NavState", "SlidingWindowVio"]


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
    reproj_median_px: float = float("nan")  # median over landmarks of their largest error [px]
    gate: tuple[int, int] = (0, 0)  # observations of known landmarks (dropped by the gate, checked)
    imu_cost: float = float("nan")  # the window's IMU factor cost after the optimization
    calibration: Calibration | None = None  # the calibration estimate after this frame (issue 16)


class SlidingWindowVio:
    """Sliding-window VIO on feature tracks + IMU (see module docstring).

    With ``config.calibrate`` the window also estimates the camera-IMU extrinsics and/or the time
    offset (:class:`~.window.Calibration`, issue 16), starting from ``ext`` and a zero offset with
    the prior sigmas ``calib_sigma_*``; :attr:`ext` is then the current estimate.

    Args:
        ext: camera-in-body extrinsics (camera 0 is the anchor camera).
        imu_t, imu_gyro, imu_accel: IMU samples (times [s] relative to the data's origin).
        noise: IMU continuous noise densities.
        focal: focal length [px] that converts ``sigma_px`` to normalized coordinates.
        config: window sizes, noise, robust loss, priors.
        cameras: the cameras' calibrations (intrinsics and distortion); needed when the
            intrinsics are estimated (``calibrate`` with ``intrinsics``), and for the pixel noise
            in the raw image (``noise_in_image``; without them the noise is isotropic in
            normalized coordinates, ``sigma_px / focal``).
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
        cameras: list[CameraCalibration] | None = None,
    ):
        self.cfg = config or VioConfig()
        self._ext = ext
        self.imu = (np.asarray(imu_t, float), np.asarray(imu_gyro, float), np.asarray(imu_accel, float))
        self.noise = noise.scaled(self.cfg.imu_noise_scale) if self.cfg.imu_noise_scale != 1.0 else noise
        self.sigma = self.cfg.sigma_px / focal
        self.focal = float(focal)
        self.g = gravity_vector(self.cfg.gravity)
        self.store = WindowStore()
        groups = self.cfg.calibration_groups()
        self._cameras: list[CameraModel] = []
        if groups:
            self.store.calib = self._calibration(ext, groups, cameras)
        if self.cfg.noise_in_image and cameras is not None and len(cameras) >= ext.n_cams:
            self.store.pixel_noise = PixelNoise(*_rig_intrinsics(cameras[:ext.n_cams])[1:], self.focal)
        self._omega: dict[int, Array] = {}  # frame index -> gyro reading at its time [rad/s]
        self._max_error = np.zeros(0)  # per landmark row, after the last optimization
        self._k = -1
        self._gate_count = (0, 0)  # this frame's (dropped, checked) by :meth:`_gate`
        self._gated_last = np.zeros(0, np.int64)  # features whose observation the gate dropped last frame
        self._imu_cost = float("nan")
        # SLAM landmarks' observations (store rows) and their errors after the last optimization.
        self._slam_obs, self._slam_error = np.zeros(0, np.int64), np.zeros(0)
        self._depth_rel = (np.zeros(0, np.int64), np.zeros(0))  # (feature ids, std(rho) / rho)

    # ------------------------------------------------------------------------------ outputs
    @property
    def ext(self) -> CameraExtrinsics | Calibration:
        """The camera-in-body extrinsics in use: the current estimate when they are states."""
        return self.store.calib if self.store.calib is not None else self._ext

    def calibration_covariance(self) -> Array:
        """Marginal covariance of the calibration states (rows of :class:`~.window.Calibration`:
        ``[dtheta_j, dp_j]`` per camera [rad, m], then ``td`` [s]) given the window and its prior."""
        cal = self.store.calib
        if cal is None or cal.dim == 0:
            return np.zeros((0, 0))
        prob = self._problem()
        S = prob.system(prob.states())[0]
        o = prob.calib_off
        return np.linalg.inv(S)[o:o + cal.dim, o:o + cal.dim]

    def state(self, k: int) -> NavState:
        """Current estimate of frame ``k`` (velocity/biases of the oldest inertial frame if gone)."""
        return self.store.state(k)

    def landmarks_world(self) -> tuple[np.ndarray, Array]:
        """Feature ids (M,) and positions (M, 3) in W [m] of the landmarks in the window, SLAM
        landmarks last (eq. 108 inverted: ``p_C = [alpha, beta, 1] / rho`` in the anchor's camera
        0, then ``p_W = R_WB (R_BC p_C + p_BC) + p_WB`` with the anchor frame's current pose, or
        ``p_W = R_WC p_C + p_WC`` with a SLAM landmark's fixed anchor camera). Landmarks without a
        track in the window are left out."""
        st = self.store
        pack = st.tracks()
        p_lm = self._anchored_to_world(st.lm_x[pack.rows], pack.fr[pack.fr_start[:-1]])
        return np.r_[st.lm_feat[pack.rows], st.sl_feat], np.vstack([p_lm, _to_world(st.sl_x, st.sl_R, st.sl_p)])

    def _anchor_cameras(self, anchor: np.ndarray) -> tuple[Array, Array]:
        """``R_WC`` (N, 3, 3) and ``p_WC`` (N, 3) [m] of camera 0 at window positions ``anchor``."""
        st = self.store
        return st.R[anchor] @ self.ext.R_BC[0], st.R[anchor] @ self.ext.p_BC[0] + st.p[anchor]

    def _anchored_to_world(self, x: Array, anchor: np.ndarray) -> Array:
        """``p_W`` [m] of inverse-depth points ``x = [alpha, beta, rho]`` (N, 3) anchored in camera 0
        at window positions ``anchor`` (N,), at the current poses (eq. 108 inverted)."""
        return _to_world(x, *self._anchor_cameras(anchor))

    def pose_covariance(self, k: int) -> Array:
        """Marginal 6x6 covariance of frame ``k``'s ``[dtheta, p]`` (right perturbation of ``R_WB``,
        world-frame position) given everything in the window, its prior included."""
        prob = self._problem()
        S = prob.system(prob.states())[0]
        o = prob.frame_off[self.store.pos(k)]
        return np.linalg.inv(S)[o:o + 6, o:o + 6]

    # --------------------------------------------------------------------------- initialization
    def initialize(self, t: float, t_ns: int, obs_cams: np.ndarray, obs_ids: np.ndarray, obs_xy: Array,
                   state: NavState) -> FrameEstimate:
        """Start the window at the first frame with ``state`` and the initial prior (config sigmas)."""
        if self._k >= 0:
            raise VinkitError("the estimator is already initialized")
        self._k = 0
        self.store.append_frame(0, t, state)
        c = self.cfg
        # Orientation prior: tilt and yaw sigmas are about world axes; right perturbations are in
        # the body frame, so the covariance is R^T diag(.) R.
        Sw = np.diag([c.init_sigma_tilt**2, c.init_sigma_tilt**2, c.init_sigma_yaw**2])
        info = np.zeros((15, 15))
        info[:3, :3] = np.linalg.inv(state.R.T @ Sw @ state.R)
        info[3:6, 3:6] = np.eye(3) / c.init_sigma_p**2
        info[6:9, 6:9] = np.eye(3) / c.init_sigma_v**2
        info[9:, 9:] = np.diag(np.repeat([c.init_sigma_bg, c.init_sigma_ba], 3) ** -2.0)
        blocks = [(0, "r"), (0, "p"), (0, "v"), (0, "b")]
        if self.store.calib is not None:
            blocks += self.store.calib.blocks()
            info = scipy.linalg.block_diag(info, *[self._calib_prior(kind) for _, kind in blocks[4:]])
        self.store.prior = DensePrior(blocks, self.store.block_values(blocks), info,
                                      np.zeros(len(info)))
        self._omega[0] = self._gyro_at(t)
        self._observe(0, obs_cams, obs_ids, obs_xy)
        return FrameEstimate(t, t_ns, self.state(0), 0, {},
                             self.pose_covariance(0) if self.cfg.covariance else None)

    def _calibration(self, ext, groups: tuple[str, ...], cameras: list[CameraCalibration] | None) -> Calibration:
        """The calibration states at their starting values (``ext``: the file's, or a previous run's
        estimate with its ``td`` and intrinsics)."""
        if "intrinsics" not in groups:
            return Calibration(np.array(ext.R_BC, float), np.array(ext.p_BC, float), getattr(ext, "td", 0.0),
                               "extrinsics" in groups, "time-offset" in groups)
        if cameras is None or len(cameras) < ext.n_cams:
            raise VinkitError("estimating the intrinsics needs every camera's calibration (cameras=...)")
        self._cameras, intr, models = _rig_intrinsics(cameras[:ext.n_cams])
        intr = getattr(ext, "intr", intr) if getattr(ext, "intrinsics", False) else intr
        return Calibration(np.array(ext.R_BC, float), np.array(ext.p_BC, float), getattr(ext, "td", 0.0),
                           "extrinsics" in groups, "time-offset" in groups, intr, models, True, self.focal)

    def _calib_prior(self, kind: str) -> Array:
        """Information of a calibration block's prior from the calibration file (config sigmas)."""
        c = self.cfg
        if kind == "t":
            return np.eye(1) / c.calib_sigma_td**2
        if kind[0] == "k":
            fu, fv = self.store.calib.intr[int(kind[1:]), :2]
            sd = [c.calib_sigma_focal * fu, c.calib_sigma_focal * fv] + [c.calib_sigma_center] * 2
            return np.diag(np.array(sd + [c.calib_sigma_dist] * 4) ** -2.0)
        return np.diag(np.repeat([c.calib_sigma_rot, c.calib_sigma_trans], 3) ** -2.0)

    # ------------------------------------------------------------------------------ processing
    def add_frame(self, t: float, t_ns: int, obs_cams: np.ndarray, obs_ids: np.ndarray,
                  obs_xy: Array) -> FrameEstimate:
        """Process the image at time ``t`` [s] with its observations (camera, feature id, xy)."""
        if self._k < 0:
            raise VinkitError("call initialize() before add_frame()")
        st = self.store
        k_prev, t_prev = int(st.fid[-1]), float(st.t[-1])
        if not t > t_prev:
            raise VinkitError(f"frame time {t:.6f} s does not increase (previous frame {t_prev:.6f} s)")
        timing: dict[str, float] = {}
        tic = time.perf_counter()
        k = k_prev + 1
        self._k = k
        prev = self.state(k_prev)
        pim = self._preintegrate(t_prev, t, prev)
        pk = imu_adapter.packed(pim, self.g)
        st.append_frame(k, t, imu_adapter.predict(pim, prev, self.g, pk))
        st.imu[k_prev] = (pim, pk)
        timing["preintegration"] = time.perf_counter() - tic

        tic = time.perf_counter()
        self._observe(k, obs_cams, obs_ids, obs_xy)
        timing["features"] = time.perf_counter() - tic

        tic = time.perf_counter()
        if st.calib is not None and st.calib.time_offset:
            self._omega[k] = self._gyro_at(t)
            self._predict_image_velocity()
        self._optimize()
        self._reject_landmarks()
        self._reintegrate()
        timing["optimization"] = time.perf_counter() - tic

        self._check_divergence(t)
        # The window's fit: what the landmarks that survived the outlier test still miss by.
        fit = float(np.median(self._max_error)) * self.focal if len(self._max_error) else float("nan")
        est = FrameEstimate(t, t_ns, self.state(k), len(st.lm_feat) + len(st.sl_feat), timing,
                            self.pose_covariance(k) if self.cfg.covariance else None,
                            self.landmarks_world() if self.cfg.record_landmarks else None, fit, self._gate_count,
                            self._imu_cost, st.calib)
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
                                        self.noise, self.cfg.gravity, R_lin=s.R, sampling=self.cfg.imu_sampling)

    def _reintegrate(self) -> None:
        """Re-preintegrate IMU factors whose bias estimate moved beyond first-order validity."""
        st = self.store
        for i in range(st.first_inertial, st.n_frames - 1):
            k0 = int(st.fid[i])
            pim = st.imu[k0][0]
            s = self.state(k0)
            if imu_adapter.needs_reintegration(pim, s.bg, s.ba, s.R):
                new = self._preintegrate(float(st.t[i]), float(st.t[i + 1]), s)
                st.imu[k0] = (new, imu_adapter.packed(new, self.g))

    # ------------------------------------------------------------------------------- features
    def _observe(self, k: int, cams: np.ndarray, ids: np.ndarray, xy: Array) -> None:
        """Append the observations of frame ``k``; create the landmarks whose tracks qualify.

        A feature seen for the first time starts its segment with a camera-0 observation (the
        anchor camera); other cameras' observations of it before that one are ignored."""
        st = self.store
        cams = np.asarray(cams, np.int64)
        ids = np.asarray(ids, np.int64)
        xy = np.asarray(xy, float).reshape(-1, 2)
        ok = cams < self.ext.n_cams
        ok[ok] = self._gate(k, cams[ok], ids[ok], xy[ok])
        cams, ids, xy = cams[ok], ids[ok], xy[ok]
        known = np.isin(ids, st.o_feat) | np.isin(ids, st.sl_feat)
        if not known.all():
            # Position of each new feature's first camera-0 observation in this frame.
            first0 = {}
            for i in np.flatnonzero(~known & (cams == 0)).tolist():
                first0.setdefault(int(ids[i]), i)
            start = np.array([first0.get(int(f), len(ids)) for f in ids], np.int64)
            known |= np.arange(len(ids)) >= start
        cams, ids, xy = cams[known], ids[known], xy[known]
        st.add_observations(k, cams, ids, xy, self._raw_pixels(cams, xy) if self._cameras else None)
        touched = np.unique(ids)
        self._create_landmarks(touched[(st.landmark_rows(touched) < 0) & (st.slam_rows(touched) < 0)])

    def _raw_pixels(self, cams: np.ndarray, xy: Array) -> Array:
        """The raw pixels that the file's camera models undistorted into ``xy`` (the measurements
        of the pixel residual, CPI eq. 104)."""
        px = np.zeros_like(xy)
        for j, cam in enumerate(self._cameras):
            sel = cams == j
            if sel.any():
                px[sel] = cam.normalized_to_pixel(xy[sel])
        return px

    def _gyro_at(self, t: float) -> Array:
        """The gyro reading at ``t`` [s], linearly interpolated [rad/s]."""
        ti, gyro, _ = self.imu
        return np.array([np.interp(t, ti, gyro[:, i]) for i in range(3)])

    def _predict_image_velocity(self) -> None:
        """Set every window observation's image velocity ``z_dot`` [1/s] (the time-offset
        regressor, :class:`~.window.Calibration`) from the current estimate: with ``p_B =
        R_WB^T (p_W - p_WB)`` of its landmark, ``d p_B/dt = -omega x p_B - R_WB^T v_W`` and ``p_C =
        R_CB (p_B - p_BC)``, ``z_dot = (d p_C/dt)_xy / z - z_xy (d p_C/dt)_z / z`` (OpenVINS and
        VINS-Mono shift the pose along its velocity in the same way). Why not the difference of
        the measured pixels (VINS-Fusion): a regressor that carries the pixel noise biases ``td``
        (its own noise: ~2 ms at 1 px, 20 Hz, backward difference; attenuation with a central
        one: -0.45 ms, 5.6 sigma, both measured on V1_01 with an 8 ms offset); the prediction's
        error is the state's, far smaller. ``omega`` is the bias-corrected gyro at the frame time,
        ``v_W`` a pose-only frame's last inertial estimate."""
        st = self.store
        feats, p_W = self.landmarks_world()
        vel = np.zeros((len(st.o_feat), 2))
        if len(feats):
            j = rows_of(feats, st.o_feat)
            obs = np.flatnonzero(j >= 0)
            pos = st.o_frame[obs] - st.fid[0]
            R = st.R[pos]
            p_B = np.einsum("nji,nj->ni", R, p_W[j[obs]] - st.p[pos])
            w = np.array([self._omega[k] for k in st.fid.tolist()])[pos] - st.b[pos, :3]
            dp_B = -np.cross(w, p_B) - np.einsum("nji,nj->ni", R, st.v[pos])
            cal, cams = st.calib, st.o_cam[obs]
            p_C = np.einsum("nji,nj->ni", cal.R_BC[cams], p_B - cal.p_BC[cams])
            dp_C = np.einsum("nji,nj->ni", cal.R_BC[cams], dp_B)
            z = np.where(np.abs(p_C[:, 2]) > 1e-9, p_C[:, 2], 1e-9)[:, None]
            vel[obs] = (dp_C[:, :2] - p_C[:, :2] / z * dp_C[:, 2:]) / z
        st.o_vel = vel

    def _gate(self, k: int, cams: np.ndarray, ids: np.ndarray, xy: Array) -> np.ndarray:
        """Keep-mask of frame ``k``'s observations: one of a landmark already in the window is
        dropped (its track goes on) when it lies more than ``gate_px`` from where the
        IMU-predicted pose puts the landmark, or behind the camera. A wrong association (the
        tracker jumped to another point) is caught here, before it can pull the window, rather
        than after, when the whole landmark would have to go. The gate stands down for a frame
        whose *median* prediction error exceeds half the threshold: then the prediction, not the
        observations, is what is wrong."""
        keep = np.ones(len(ids), bool)
        self._gate_count = (0, 0)
        if self.cfg.gate_px is None:
            return keep
        feats, p_W = self.landmarks_world()
        if len(feats) == 0:
            return keep
        j = rows_of(feats, ids)
        has = j >= 0
        if has.sum() < 5:
            return keep
        err = self._errors_at(p_W[j[has]], np.full(int(has.sum()), self.store.pos(k)), cams[has], xy[has])
        thr = self.cfg.gate_px * self.sigma / self.cfg.sigma_px
        if np.median(err) > 0.5 * thr:
            return keep
        bad = err > thr
        bad_feats = ids[has][bad]
        # Off twice running: the track has moved to another point for good (a drifting or
        # switched tracker), so its landmark goes and the track restarts here.
        again = np.isin(bad_feats, self._gated_last)
        again_feats = np.unique(bad_feats[again])
        lm_rows = self.store.landmark_rows(again_feats)
        self._restart_tracks(lm_rows[lm_rows >= 0])
        self._drop_slam(self.store.slam_rows(again_feats))
        keep[np.flatnonzero(has)[bad][~again]] = False
        self._gated_last = bad_feats[~again]
        self._gate_count = (int(bad.sum()), int(has.sum()))
        return keep

    def _create_landmarks(self, feats: np.ndarray) -> None:
        """Triangulate the features ``feats`` whose segments are long enough (a stereo-matched
        track needs 2 frames, a monocular one ``min_track_frames``)."""
        st = self.store
        if len(feats) == 0:
            return
        rows = np.flatnonzero(np.isin(st.o_feat, feats))
        rows = rows[np.argsort(st.o_feat[rows], kind="stable")]
        f = st.o_feat[rows]
        cuts = np.flatnonzero(np.r_[True, f[1:] != f[:-1], True])
        # Distinct frames and stereo-ness of each segment, vectorized; only those long enough
        # are triangulated (one compiled call each).
        start = cuts[:-1]
        new_frame = np.r_[True, (f[1:] != f[:-1]) | (st.o_frame[rows][1:] != st.o_frame[rows][:-1])]
        n_frames = np.add.reduceat(new_frame.astype(np.int64), start) if len(start) else np.zeros(0, np.int64)
        stereo = np.add.reduceat((st.o_cam[rows] != 0).astype(np.int64), start) > 0 if len(start) else n_frames > 0
        need = np.where(stereo, 2, self.cfg.min_track_frames)
        sigmas = np.array([1.0, 1.0, self.cfg.rho_prior_sigma])
        segs, lms = [], []
        for a, b in zip(cuts[:-1][n_frames >= need], cuts[1:][n_frames >= need], strict=True):
            r = rows[a:b]
            lm = self._triangulate(st.o_frame[r], st.o_cam[r], st.o_xy[r])
            if lm is not None:
                segs.append(r)
                lms.append(lm)
        if not segs:
            return
        # A new landmark that misses one of its own observations (a wrong association among a
        # track's first ones) would be rejected after the solve and its track restarted: drop just
        # those observations; the track qualifies again once it has enough consistent ones.
        obs = np.concatenate(segs)
        lm = np.array(lms)
        p_W = self._anchored_to_world(lm, st.o_frame[[r[0] for r in segs]] - st.fid[0])
        sizes = np.array([len(r) for r in segs])
        bad = self._reprojection_errors(np.repeat(p_W, sizes, axis=0), obs) > \
            self.cfg.max_reproj_px * self.sigma / self.cfg.sigma_px
        seg_bad = np.maximum.reduceat(bad, np.r_[0, np.cumsum(sizes)[:-1]])
        for r, x, b in zip(segs, lm, seg_bad, strict=True):
            if not b:
                st.add_landmark(int(st.o_feat[r[0]]), x, 1.0 / sigmas**2)
        if seg_bad.any():
            drop = obs[bad]
            keep = np.ones(len(st.o_feat), bool)
            keep[drop] = False
            feats_hit = np.unique(st.o_feat[drop])
            st.keep_observations(keep)
            st.trim_to_cam0_start(feats_hit)

    def _reprojection_errors(self, p_W: Array, rows: np.ndarray) -> Array:
        """``|Pi(p_C) - z|`` [normalized units] of the store's observations ``rows`` of the world
        points ``p_W`` (one per row) at the current window poses; inf behind the camera."""
        st = self.store
        pos = st.o_frame[rows] - st.fid[0]
        return self._errors_at(p_W, pos, st.o_cam[rows], st.o_xy[rows])

    def _errors_at(self, p_W: Array, pos: np.ndarray, cams: np.ndarray, xy: Array) -> Array:
        """``|Pi(p_C) - xy|`` of points ``p_W`` seen by cameras ``cams`` at window positions ``pos``
        (``p_C = R_BC^T (R_WB^T (p_W - p_WB) - p_BC)``); inf behind the camera."""
        st = self.store
        p_B = np.einsum("nji,nj->ni", st.R[pos], p_W - st.p[pos])
        p_C = np.einsum("nji,nj->ni", self.ext.R_BC[cams], p_B - self.ext.p_BC[cams])
        z = p_C[:, 2]
        err = np.hypot(*(p_C[:, :2] / np.where(z > 0, z, 1.0)[:, None] - xy).T)
        return np.where(z > 0, err, np.inf)

    def _triangulate(self, frames: np.ndarray, cams: np.ndarray, xy: Array) -> Array | None:
        """Inverse depth of one feature from its observations (:func:`_triangulate_kernel`)."""
        st = self.store
        ok, lm = _triangulate_kernel(st.R, st.p, frames - st.fid[0], cams, xy, self.ext.R_BC,
                                     self.ext.p_BC, self.cfg.min_depth, self.cfg.max_depth)
        return lm if ok else None

    def _reject_landmarks(self) -> None:
        """Remove landmarks behind/too close to a camera or with a gross reprojection error."""
        st = self.store
        thr = self.cfg.max_reproj_px * self.sigma / self.cfg.sigma_px
        rho = st.lm_x[:, 2]
        if len(st.sl_feat):
            # A SLAM landmark keeps its past (in the prior); a bad observation in the window just
            # goes (``slam_gate_sigma``).
            keep = np.ones(len(st.o_feat), bool)
            keep[self._slam_obs[self._slam_error > self.cfg.slam_gate_sigma * self.sigma]] = False
            st.keep_observations(keep)
            r = st.sl_x[:, 2]
            self._drop_slam(np.flatnonzero((r < 0.5 / self.cfg.max_depth) | (r > 1.0 / self.cfg.min_depth)))
        bad = (rho < 0.5 / self.cfg.max_depth) | (rho > 1.0 / self.cfg.min_depth) | (self._max_error > thr)
        self._restart_tracks(np.flatnonzero(bad))

    def _drop_slam(self, rows: np.ndarray) -> None:
        """Remove the SLAM landmarks ``rows``: marginalized out of the prior (what they taught the
        window stays), their in-window observations dropped; a later observation of the feature
        starts a new track."""
        rows = rows[rows >= 0]
        if len(rows) == 0:
            return
        st = self.store
        feats = st.sl_feat[rows]
        st.prior = st.prior.eliminate({(int(f), "l") for f in feats})
        st.remove_slam(rows)
        st.keep_observations(~np.isin(st.o_feat, feats) | (st.o_frame == self._k))
        st.trim_to_cam0_start(feats)

    def _restart_tracks(self, rows: np.ndarray) -> None:
        """Remove the landmarks ``rows``; their tracks restart from frame ``k`` (the older
        observations are spent)."""
        if len(rows) == 0:
            return
        st = self.store
        feats = st.lm_feat[rows]
        if len(self._max_error) == len(st.lm_feat):  # else stale (marginalized since), refreshed next solve
            self._max_error = np.delete(self._max_error, rows)
        st.remove_landmarks(rows)
        spent = np.isin(st.o_feat, feats) & (st.o_frame != self._k)
        st.keep_observations(~spent)
        st.trim_to_cam0_start(feats)

    # ---------------------------------------------------------------------------- optimization
    def _problem(self, **kw) -> WindowProblem:
        return WindowProblem(self.store, self.ext, self.sigma, self.cfg.robust_k, **kw)

    def _optimize(self) -> None:
        prob = self._problem()
        if self.cfg.solver == "schur":
            states, err = optimize_window(prob, self.cfg.max_iterations, self.cfg.rel_error_tol)
        else:
            from vinkit.estimation.vio.reference import optimize_gtsam

            states = optimize_gtsam(self.store, prob.pack, self.ext, self.sigma, self.cfg, self.g)
            err = prob.tracks.max_error(states)
        self.store.set_states((*(np.array(a) for a in states[:5]), states[5], np.array(states[6])))
        self._max_error = np.zeros(len(self.store.lm_feat))
        self._max_error[prob.pack.rows] = err
        self._slam_obs, self._slam_error = prob.slam.pack.idx, prob.slam.errors(states)
        # Relative inverse-depth std of each landmark given the poses (its eliminated 3x3 block):
        # how well its track has triangulated it (the promotion test of :meth:`_promote`).
        rho = np.maximum(self.store.lm_x[prob.pack.rows, 2], 1e-9)
        self._depth_rel = (self.store.lm_feat[prob.pack.rows], np.sqrt(np.abs(prob.tracks.Hinv[:, 2, 2])) / rho)
        self._imu_cost = prob.imu_cost(prob.states())

    # -------------------------------------------------------------------------- marginalization
    def _marginalize(self) -> None:
        """Leave the window: the oldest inertial frame's ``v, b`` (with its IMU factor) once the
        inertial window is full, the oldest pose (with the landmarks it anchors and its SLAM
        observations) once the pose window is, and the SLAM landmarks seen by nothing else.
        Everything goes in one Schur complement at the current estimate: the same prior as
        eliminating one group after the other (the second's prior linearized where the first's
        was), at the cost of one linearization instead of two."""
        st = self.store
        cfg = self.cfg
        imu = st.n_inertial > cfg.inertial_window
        pose = st.n_frames - st.n_inertial + imu > cfg.pose_window
        if not (imu or pose):
            return
        marg, imu_frames, rows, k = [], [], np.zeros(0, np.int64), None
        if imu:
            k_i = int(st.fid[st.first_inertial])
            marg, imu_frames = [(k_i, "v"), (k_i, "b")], [k_i]
        if pose:
            k = int(st.fid[0])
            feats = np.unique(st.o_feat[st.o_frame == k])
            self._promote(st.landmark_rows(feats))
            rows = st.landmark_rows(feats)
            rows = rows[rows >= 0]
            gone = st.sl_feat[~np.isin(st.sl_feat, st.o_feat[st.o_frame != k])]
            marg += [(k, "r"), (k, "p")] + [(int(f), "l") for f in gone.tolist()]
        try:
            st.prior = marginal_prior(st, self.ext, self.sigma, cfg.robust_k, marg, imu_frames, rows, slam_frame=k)
        except DegenerateProblemError:
            if len(rows) == 0:
                raise
            # Keep the estimator running: drop (not marginalize) the landmarks, retry the rest.
            st.prior = marginal_prior(st, self.ext, self.sigma, cfg.robust_k, marg, imu_frames,
                                      np.zeros(0, np.int64), slam_frame=k)
        if imu:
            st.n_inertial -= 1
            del st.imu[k_i]
        if pose:
            # The landmarks and all their in-window observations are now in the prior; a later
            # observation of the same feature id starts a new segment. The SLAM landmarks' frame-k
            # observations are in the prior too; those left with none in the window leave it.
            lm_feats = st.lm_feat[rows]
            st.remove_landmarks(rows)
            st.keep_observations(~(np.isin(st.o_feat, lm_feats) | (st.o_frame == k)))
            st.trim_to_cam0_start(np.setdiff1d(feats, np.r_[lm_feats, st.sl_feat]))
            st.drop_oldest_frame()
            st.remove_slam(st.slam_rows(gone))

    def _promote(self, rows: np.ndarray) -> None:
        """Make up to ``slam_landmarks`` of the landmarks ``rows`` (those of the frame about to be
        marginalized) long-lived states: those still tracked by camera 0 in the newest frame,
        fitting within half the outlier threshold and triangulated to ``slam_depth_sigma``
        (relative std of the inverse depth given the poses), longest tracks first.

        The depth test matters because the landmark's Jacobians stay at this first estimate: at
        rest, or with little parallax, the depth is the weak prior's and would be frozen there
        (the real 30 s tracks start at rest; without the test their rotation error went from
        0.76 to 3.4 deg). Each keeps its value, re-anchored in its anchor frame's camera-0 pose
        frozen at the current estimate, and its landmark prior moves into the dense prior
        (:class:`~.window.WindowStore`)."""
        st = self.store
        room = self.cfg.slam_landmarks - len(st.sl_feat)
        rows = rows[rows >= 0]
        if room <= 0 or len(rows) == 0 or len(self._max_error) != len(st.lm_feat):
            return
        live = st.o_feat[(st.o_frame == st.fid[-1]) & (st.o_cam == 0)]
        thr = self.cfg.max_reproj_px * self.sigma / self.cfg.sigma_px
        j = rows_of(self._depth_rel[0], st.lm_feat[rows])
        depth_ok = (j >= 0) & (self._depth_rel[1][np.maximum(j, 0)] < self.cfg.slam_depth_sigma)
        rows = rows[np.isin(st.lm_feat[rows], live) & (self._max_error[rows] < 0.5 * thr) & depth_ok]
        if len(rows) == 0:
            return
        n_obs = np.array([np.count_nonzero(st.o_feat == f) for f in st.lm_feat[rows].tolist()])
        rows = np.sort(rows[np.argsort(-n_obs, kind="stable")[:room]])
        pack = st.tracks(rows)
        rows = pack.rows
        R_WC, p_WC = self._anchor_cameras(pack.fr[pack.fr_start[:-1]])
        feats = st.lm_feat[rows]
        st.add_slam(feats, st.lm_x[rows], R_WC, p_WC)
        st.prior = st.prior.with_diagonal([(int(f), "l") for f in feats], list(st.lm_x[rows]), st.lm_mean[rows],
                                          st.lm_iv[rows])
        st.remove_landmarks(rows)
        self._max_error = np.delete(self._max_error, rows)


def _rig_intrinsics(cameras: list[CameraCalibration]) -> tuple[list[CameraModel], Array, np.ndarray]:
    """The cameras' models, their ``[fu, fv, cu, cv, d0..d3]`` rows (C, 8) and distortion codes
    (:data:`~.window.DISTORTION_CODES`), as the track kernel reads them."""
    models = [CameraModel.from_calibration(c) for c in cameras]
    intr = np.zeros((len(models), 8))
    for j, cam in enumerate(models):
        intr[j, :4] = cam.intrinsics
        intr[j, 4:4 + len(cam.distortion)] = cam.distortion
    return models, intr, np.array([DISTORTION_CODES[c.distortion_model] for c in models], np.int64)


def _to_world(x: Array, R_WC: Array, p_WC: Array) -> Array:
    """``p_W = R_WC [alpha, beta, 1] / rho + p_WC`` [m] of inverse-depth points ``x`` (N, 3) in the
    cameras ``R_WC`` (N, 3, 3), ``p_WC`` (N, 3) (eq. 108 inverted)."""
    p_C = np.column_stack([x[:, 0], x[:, 1], np.ones(len(x))]) / x[:, 2:3]
    return np.einsum("nij,nj->ni", R_WC, p_C) + p_WC


@njit(cache=True)
def _triangulate_kernel(Rs, ps, pos, cams, xy, R_BC, p_BC, min_depth, max_depth):
    """``(ok, [alpha, beta, rho])`` of a feature observed at window positions ``pos`` (anchor
    ``pos[0]``, camera 0) by cameras ``cams`` at normalized ``xy``: linear least squares on the
    depth ``d`` of ``X = d [alpha, beta, 1]`` in the anchor camera, from the cross-product
    constraints ``z x (d b + p_CA) = 0`` (two rows per observation) with ``b = R_CA [alpha, beta, 1]``,
    ``R_CA = R_WC^T R_WC0``, ``p_CA = R_WC^T (p_C0 - p_WC)``. Low parallax (no depth information)
    keeps the bearing at ``max_depth``; the depth is clamped to ``[min_depth, max_depth]``."""
    a = pos[0]
    n0 = 0
    while not (pos[n0] == a and cams[n0] == 0):
        n0 += 1
    alpha, beta = xy[n0, 0], xy[n0, 1]
    R_C0 = mm(Rs[a], R_BC[0])
    p_C0 = p_BC[0] @ Rs[a].T + ps[a]
    m = np.array([alpha, beta, 1.0])
    bw = R_C0 @ m  # bearing in W
    AA = 0.0
    Ay = 0.0
    for n in range(pos.shape[0]):
        R_WC = mm(Rs[pos[n]], R_BC[cams[n]])
        p_WC = Rs[pos[n]] @ p_BC[cams[n]] + ps[pos[n]]
        b = R_WC.T @ bw
        q = R_WC.T @ (p_C0 - p_WC)
        z0, z1 = xy[n, 0], xy[n, 1]
        # First two components of z x b and z x q, z = [z0, z1, 1].
        A0, A1 = z1 * b[2] - b[1], b[0] - z0 * b[2]
        y0, y1 = -(z1 * q[2] - q[1]), -(q[0] - z0 * q[2])
        AA += A0 * A0 + A1 * A1
        Ay += A0 * y0 + A1 * y1
    d = max_depth if AA < 1e-12 else Ay / AA
    if not np.isfinite(d) or d <= 0:
        return False, np.zeros(3)
    d = min(max(d, min_depth), max_depth)
    return True, np.array([alpha, beta, 1.0 / d])
