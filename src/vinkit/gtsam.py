"""vinkit's CPI factor for your own GTSAM graph, on GTSAM's standard values.

:func:`cpi_factor` returns a ``gtsam.CustomFactor`` on the keys a ``gtsam.ImuFactor`` uses —
``Pose3`` and ``Vector3`` velocity of frames i and j and the ``imuBias.ConstantBias`` of frame i
(with ``bias_j`` also that of frame j, as ``gtsam.CombinedImuFactor``) — whose measurement is a
closed-form preintegration of any of the three models (CPI Model 1, Model 2, discrete;
:func:`vinkit.imu.preintegrate`) and whose error is the CPI residual of App. B
(:func:`vinkit.imu.imu_residual`) with its analytic Jacobians:

* residual ``[r_theta, r_beta, r_alpha]`` (rotation [rad], velocity [m/s], position [m] in the
  body frame i; CPI eq. 72 / 103), or with ``bias_j`` the full 15-vector
  ``[r_theta, r_bg, r_beta, r_ba, r_alpha]``, whitened by the matching block of the CPI
  covariance (eq. 64, 95);
* Jacobians in GTSAM's tangent spaces: ``Pose3`` ``[omega, u]`` with ``R Exp(omega)``,
  ``p + R u`` (so ``d r/d u = d r/d p R``), velocity additive, ``ConstantBias`` ``[acc, gyro]``
  (vinkit's own bias order is ``[gyro, acc]``; the columns are swapped here);
* re-integration of the samples whenever the bias of frame i (or, for Model 2, its orientation)
  leaves the linearization thresholds of :meth:`PreintegratedImu.needs_reintegration`, the
  first-order bias correction (eq. 55-57) in between — as ``gtsam.ImuFactor`` users expect.

:func:`noise_from_params` / :func:`params_from_noise` convert between GTSAM's
``PreintegrationParams`` / ``PreintegrationCombinedParams`` (continuous-time covariances, ``n_gravity``)
and vinkit's :class:`vinkit.sensors.ImuNoise` (densities) and gravity magnitude. Example:
``docs/gtsam_factor.md``.
"""

from __future__ import annotations

import gtsam
import numpy as np
from numpy.typing import ArrayLike

from vinkit.errors import VinkitError
from vinkit.imu import preintegrate
from vinkit.imu.factor import ImuFactor
from vinkit.imu.preintegrator import PreintegratedImu
from vinkit.sensors import ImuNoise

__all__ = ["cpi_factor", "cpi_measurement", "noise_from_params", "params_from_noise"]

#: Rows of the 15-vector residual kept by the 5-key factor: rotation, velocity, position.
_ROWS9 = np.r_[0:3, 6:9, 12:15]


def noise_from_params(params) -> tuple[ImuNoise, float]:
    """``(ImuNoise, gravity magnitude)`` of GTSAM ``PreintegrationParams`` (combined params also
    give the bias random walks; plain ones zero). Covariances must be isotropic."""
    def sigma(C, name):
        C = np.asarray(C, float)
        s2 = float(np.mean(np.diag(C)))
        if not np.allclose(C, s2 * np.eye(3), rtol=1e-9, atol=1e-300):
            raise VinkitError(f"{name} must be isotropic (sigma^2 I) for vinkit's ImuNoise, got {C.tolist()}")
        return float(np.sqrt(s2))

    sg = sigma(params.getGyroscopeCovariance(), "gyroscope covariance")
    sa = sigma(params.getAccelerometerCovariance(), "accelerometer covariance")
    sbg = sigma(params.getBiasOmegaCovariance(), "bias omega covariance") if hasattr(params, "getBiasOmegaCovariance") else 0.0
    sba = sigma(params.getBiasAccCovariance(), "bias acc covariance") if hasattr(params, "getBiasAccCovariance") else 0.0
    g = np.asarray(params.n_gravity, float)
    if not np.allclose(g[:2], 0.0) or g[2] >= 0:
        raise VinkitError(f"vinkit's world frame is z up with gravity [0, 0, -g]; got n_gravity {g.tolist()}")
    return ImuNoise(sg, sa, sbg, sba), float(-g[2])


def params_from_noise(noise: ImuNoise, gravity: float = 9.81, combined: bool = False,
                      integration_sigma: float = 1e-8):
    """GTSAM ``PreintegrationParams`` (``combined``: ``PreintegrationCombinedParams``) for ``noise``
    densities and ``n_gravity = [0, 0, -gravity]`` (z up, vinkit's world)."""
    cls = gtsam.PreintegrationCombinedParams if combined else gtsam.PreintegrationParams
    p = cls.MakeSharedU(float(gravity))
    eye = np.eye(3)
    p.setGyroscopeCovariance(noise.sigma_g ** 2 * eye)
    p.setAccelerometerCovariance(noise.sigma_a ** 2 * eye)
    p.setIntegrationCovariance(integration_sigma ** 2 * eye)
    if combined:
        p.setBiasOmegaCovariance(noise.sigma_bg ** 2 * eye)
        p.setBiasAccCovariance(noise.sigma_ba ** 2 * eye)
    return p


def cpi_measurement(t: ArrayLike, gyro: ArrayLike, accel: ArrayLike, t0: float, t1: float, model: str = "cpi1",
                    bias=None, noise: ImuNoise | None = None, gravity: float = 9.81, R_lin: ArrayLike | None = None,
                    sampling: str = "hold") -> PreintegratedImu:
    """:func:`vinkit.imu.preintegrate` with the linearization bias given as a GTSAM
    ``imuBias.ConstantBias`` (or None: zero). ``R_lin``: Model 2's orientation of frame i."""
    bg = np.zeros(3) if bias is None else np.asarray(bias.gyroscope(), float)
    ba = np.zeros(3) if bias is None else np.asarray(bias.accelerometer(), float)
    kwargs = {} if noise is None else {"noise": noise}
    return preintegrate(t, gyro, accel, t0, t1, model, bg, ba, R_lin=R_lin, gravity=gravity, sampling=sampling,
                        **kwargs)


def _blocks(J: dict, frame: str, R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Jacobian blocks of one frame in GTSAM's tangent spaces: Pose3 (15x6), velocity, bias [acc, gyro]."""
    return (np.hstack([J["R" + frame], J["p" + frame] @ R]), J["v" + frame],
            np.hstack([J["ba" + frame], J["bg" + frame]]))


def cpi_factor(pim: PreintegratedImu, pose_i: int, vel_i: int, pose_j: int, vel_j: int, bias_i: int,
               bias_j: int | None = None) -> gtsam.CustomFactor:
    """The CPI factor of ``pim`` between the GTSAM keys given (module docstring): 9 rows on five
    keys like ``gtsam.ImuFactor``, or the 15-row factor with the bias random walk on six keys
    (``bias_j``) like ``gtsam.CombinedImuFactor``."""
    combined = bias_j is not None
    rows = slice(None) if combined else _ROWS9
    cov = pim.cov if combined else pim.cov[np.ix_(_ROWS9, _ROWS9)]
    noise = gtsam.noiseModel.Gaussian.Covariance(np.ascontiguousarray(cov))
    keys = [pose_i, vel_i, pose_j, vel_j, bias_i] + ([bias_j] if combined else [])
    state = ImuFactor(pim)  # keeps the re-integrated measurement between calls

    def error(this: gtsam.CustomFactor, values: gtsam.Values, H):
        Ti, Tj = values.atPose3(pose_i), values.atPose3(pose_j)
        bi = values.atConstantBias(bias_i)
        bj = values.atConstantBias(bias_j) if combined else bi
        Ri, Rj = Ti.rotation().matrix(), Tj.rotation().matrix()
        xi = (Ri, Ti.translation(), values.atVector(vel_i), bi.gyroscope(), bi.accelerometer())
        xj = (Rj, Tj.translation(), values.atVector(vel_j), bj.gyroscope(), bj.accelerometer())
        r, J = state.linearize(xi, xj)
        if H is not None:
            Pi, Vi, Bi = _blocks(J, "_k", Ri)
            Pj, Vj, Bj = _blocks(J, "_k1", Rj)
            blocks = [Pi, Vi, Pj, Vj, Bi] + ([Bj] if combined else [])
            for k, block in enumerate(blocks):
                H[k] = np.ascontiguousarray(block[rows])
        return r[rows]

    return gtsam.CustomFactor(noise, keys, error)
