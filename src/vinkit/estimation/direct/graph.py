"""The direct-VINS factor graph in GTSAM's iSAM2 (CPI Sec. 7.2; no marginalization).

One node per processed frame ``i``: ``Pose3`` ``x_i`` (``R_WB``, ``p_WB``), velocity ``v_i`` and
``imuBias.ConstantBias`` ``b_i``. Between consecutive frames the 15-row CPI factor of
:func:`vinkit.gtsam.cpi_factor` (any of the three preintegration models, with the bias random
walk); between a keyframe and a frame aligned against it (or a loop-closing old keyframe) the
relative-pose factor of :func:`~vinkit.estimation.direct.factor.relative_pose_factor`
(eq. 125). The first frame has a prior. Every :meth:`DirectGraph.update` is one iSAM2 step.
"""

from __future__ import annotations

import gtsam
import numpy as np

from vinkit.estimation.direct.factor import relative_pose_factor, relative_pose_residual
from vinkit.estimation.vio.window import NavState
from vinkit.geometry.so3 import Array
from vinkit.gtsam import cpi_factor
from vinkit.imu.preintegrator import PreintegratedImu


def X(i: int) -> int:
    """Key of frame ``i``'s pose."""
    return gtsam.symbol("x", i)


def V(i: int) -> int:
    """Key of frame ``i``'s velocity."""
    return gtsam.symbol("v", i)


def B(i: int) -> int:
    """Key of frame ``i``'s IMU bias."""
    return gtsam.symbol("b", i)


def C(k: int) -> int:
    """Key of keyframe ``k``'s shared alignment error ``c_k`` (``Vector6``)."""
    return gtsam.symbol("c", k)


def _values(i: int, s: NavState) -> gtsam.Values:
    vals = gtsam.Values()
    vals.insert(X(i), gtsam.Pose3(gtsam.Rot3(s.R), np.asarray(s.p, float)))
    vals.insert(V(i), np.asarray(s.v, float))
    vals.insert(B(i), gtsam.imuBias.ConstantBias(np.asarray(s.ba, float), np.asarray(s.bg, float)))
    return vals


class DirectGraph:
    """iSAM2 over all frames (module docstring).

    Args:
        state0: the first frame's state.
        sigma0: prior std of the first state: ``rot`` [rad], ``pos`` [m], ``vel`` [m/s],
            ``bg`` [rad/s], ``ba`` [m/s^2].
        relinearize_threshold: iSAM2's relinearization threshold.
    """

    def __init__(self, state0: NavState, sigma0: dict[str, float], relinearize_threshold: float = 0.01):
        params = gtsam.ISAM2Params()
        # QR, not iSAM2's default Cholesky: Cholesky factors the Hessian, whose condition number is
        # the square of the Jacobian's. Where no alignment is accepted the graph holds only CPI
        # factors: the bias random walk between 0.1 s frames is stiff (EuRoC gyro: 6e-6 rad/s,
        # information 3e10) while the IMU-only position drifts (information < 1 /m^2 after ~4 s),
        # so the Hessian's condition number passes 1e11 after ~44 frames and Cholesky meets a
        # non-positive pivot (IndeterminateSystemException) although the system is well posed
        # (priors on the first state, CPI factors on every later one). QR works on the Jacobian.
        params.setFactorization("QR")
        params.setRelinearizeThreshold(relinearize_threshold)
        params.relinearizeSkip = 1
        self.isam = gtsam.ISAM2(params)
        self._graph = gtsam.NonlinearFactorGraph()
        self._values = _values(0, state0)
        s = sigma0
        self._graph.add(gtsam.PriorFactorPose3(X(0), gtsam.Pose3(gtsam.Rot3(state0.R), np.asarray(state0.p, float)),
                                               gtsam.noiseModel.Diagonal.Sigmas(np.r_[[s["rot"]] * 3, [s["pos"]] * 3])))
        self._graph.add(gtsam.PriorFactorVector(V(0), np.asarray(state0.v, float),
                                                gtsam.noiseModel.Isotropic.Sigma(3, s["vel"])))
        self._graph.add(gtsam.PriorFactorConstantBias(
            B(0), gtsam.imuBias.ConstantBias(np.asarray(state0.ba, float), np.asarray(state0.bg, float)),
            gtsam.noiseModel.Diagonal.Sigmas(np.r_[[s["ba"]] * 3, [s["bg"]] * 3])))
        self.n = 1
        self.relative_factors = 0
        self._anchors: dict[int, Array] = {}

    def add_frame(self, pim: PreintegratedImu, predicted: NavState) -> int:
        """Frame ``n`` after frame ``n - 1``, joined by the CPI factor of ``pim``; returns ``n``."""
        i = self.n
        self._graph.add(cpi_factor(pim, X(i - 1), V(i - 1), X(i), V(i), B(i - 1), B(i)))
        self._values.insert(_values(i, predicted))
        self.n += 1
        return i

    def add_relative(self, k: int, j: int, R_kj: Array, p_kj: Array, cov: Array,
                     cov_keyframe: Array | None = None) -> None:
        """Relative-pose factor (eq. 125) of frame ``j`` in keyframe ``k`` [-, m].

        Without ``cov_keyframe``, one independent measurement with covariance ``cov``. With it,
        ``cov`` is the error of this alignment alone and ``cov_keyframe`` the part every alignment
        against keyframe ``k`` shares (its pixel noise and disparities): the factors share one
        ``Vector6`` variable ``c_k`` with prior ``N(0, cov_keyframe)``, set by the first of them, so
        that N frames aligned against one keyframe do not count its errors N times. A later
        alignment's share can exceed the prior (a longer baseline weighs the disparities more):
        the excess (``cov_keyframe - prior``, its positive eigen-part) is counted as independent.
        """
        key_c = None
        if cov_keyframe is not None:
            key_c = C(k)
            cov_keyframe = 0.5 * (cov_keyframe + cov_keyframe.T)
            if k not in self._anchors:
                self._anchors[k] = cov_keyframe
                self._values.insert(key_c, np.zeros(6))
                self._graph.add(gtsam.PriorFactorVector(key_c, np.zeros(6), gtsam.noiseModel.Gaussian.Covariance(
                    np.ascontiguousarray(cov_keyframe))))
            lam, U = np.linalg.eigh(cov_keyframe - self._anchors[k])
            cov = cov + (U * np.maximum(lam, 0.0)) @ U.T
        self._graph.add(relative_pose_factor(X(k), X(j), R_kj, p_kj, cov, key_c=key_c))
        self.relative_factors += 1

    def update(self) -> None:
        """One iSAM2 step with the factors and values added since the last one."""
        self.isam.update(self._graph, self._values)
        self._graph = gtsam.NonlinearFactorGraph()
        self._values = gtsam.Values()

    def state(self, i: int) -> NavState:
        """Current estimate of frame ``i`` (after the last :meth:`update`)."""
        T = self.isam.calculateEstimatePose3(X(i))
        b = self.isam.calculateEstimateConstantBias(B(i))
        return NavState(T.rotation().matrix(), np.asarray(T.translation()), np.asarray(self.isam.calculateEstimateVector(V(i))),
                        np.asarray(b.gyroscope()), np.asarray(b.accelerometer()))

    def poses(self) -> tuple[Array, Array]:
        """``(R_WB (n, 3, 3), p_WB (n, 3))`` of every frame, smoothed over the whole graph."""
        est = self.isam.calculateEstimate()
        Ts = [est.atPose3(X(i)) for i in range(self.n)]
        return np.array([T.rotation().matrix() for T in Ts]), np.array([T.translation() for T in Ts])

    def relative_chi2(self, k: int, j: int, R_kj: Array, p_kj: Array, cov: Array,
                      cov_prediction: Array | None = None) -> float:
        """``e^T (Sigma_meas + H P H^T + Q)^-1 e`` of a relative-pose measurement against the current
        estimate: ``e`` the residual of eq. 125, ``P`` the joint marginal covariance of ``x_k``,
        ``x_j`` in GTSAM's Pose3 tangent, ``H`` the factor's Jacobian in it (App. D) and ``Q``
        (``cov_prediction``, 6x6 in the residual's ``[e_theta, e_p]``; None: zero) an error of the
        prediction that the graph does not model."""
        Tk, Tj = self.isam.calculateEstimatePose3(X(k)), self.isam.calculateEstimatePose3(X(j))
        Rk, Rj = Tk.rotation().matrix(), Tj.rotation().matrix()
        e, J = relative_pose_residual(Rk, Tk.translation(), Rj, Tj.translation(), R_kj, p_kj)
        H = np.hstack([J["theta_k"], J["p_k"] @ Rk, J["theta_j"], J["p_j"] @ Rj])
        keys = gtsam.KeyVector()
        keys.append(X(k))
        keys.append(X(j))
        P = self.isam.jointMarginalCovariance(keys).fullMatrix()
        S = cov + H @ P @ H.T + (0.0 if cov_prediction is None else cov_prediction)
        return float(e @ np.linalg.solve(S, e))
