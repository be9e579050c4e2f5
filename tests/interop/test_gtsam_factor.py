"""vinkit.gtsam: the CPI factor in a user's GTSAM graph next to gtsam.ImuFactor on real IMU data."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import B, V, X

from vinkit.datasets.tracks_csv import load_tracks_csv
from vinkit.gtsam import cpi_factor, cpi_measurement, noise_from_params, params_from_noise
from vinkit.sensors import EUROC_IMU_NOISE

G = 9.81
STEP = 40  # IMU samples between the graph's states (0.2 s at 200 Hz)


@pytest.fixture(scope="module")
def real_imu(shared_dir):
    imu = load_tracks_csv(shared_dir / "data" / "euroc_v101_tracks30s" / "eqvio_processed_30s.csv").imu
    i0 = int(np.searchsorted(imu.t, 10.0))  # in motion
    return imu, [i0 + k * STEP for k in range(6)]


def _chain(imu, idx, factor_of, combined=False):
    """Priors on the first state, one IMU factor per interval; returns the optimized poses."""
    graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
    bias = gtsam.imuBias.ConstantBias(np.array([0.05, -0.02, 0.1]), np.array([-0.002, 0.02, 0.08]))
    pose0 = gtsam.Pose3(gtsam.Rot3.Ypr(0.3, 0.4, -0.2), np.array([1.0, 2.0, 3.0]))
    v0 = np.array([0.5, -0.3, 0.2])
    graph.add(gtsam.PriorFactorPose3(X(0), pose0, gtsam.noiseModel.Isotropic.Sigma(6, 1e-6)))
    graph.add(gtsam.PriorFactorVector(V(0), v0, gtsam.noiseModel.Isotropic.Sigma(3, 1e-6)))
    graph.add(gtsam.PriorFactorConstantBias(B(0), bias, gtsam.noiseModel.Isotropic.Sigma(6, 1e-6)))
    for k in range(len(idx)):
        values.insert(X(k), pose0)
        values.insert(V(k), v0)
    values.insert(B(0), bias)
    for k in range(len(idx) - 1):
        graph.add(factor_of(k, idx[k], idx[k + 1], bias))
    params = gtsam.LevenbergMarquardtParams()
    params.setRelativeErrorTol(1e-14)
    params.setAbsoluteErrorTol(1e-14)
    params.setMaxIterations(100)
    result = gtsam.LevenbergMarquardtOptimizer(graph, values, params).optimize()
    return [result.atPose3(X(k)) for k in range(len(idx))], [result.atVector(V(k)) for k in range(len(idx))]


def _gtsam_factor(imu):
    params = params_from_noise(EUROC_IMU_NOISE, G)

    def make(k, a, b, bias):
        pim = gtsam.PreintegratedImuMeasurements(params, bias)
        for i in range(a, b):
            pim.integrateMeasurement(imu.accel[i], imu.gyro[i], imu.t[i + 1] - imu.t[i])
        return gtsam.ImuFactor(X(k), V(k), X(k + 1), V(k + 1), B(0), pim)

    return make


def _ours(imu, model):
    def make(k, a, b, bias):
        pim = cpi_measurement(imu.t, imu.gyro, imu.accel, imu.t[a], imu.t[b], model, bias, EUROC_IMU_NOISE, G,
                              R_lin=np.eye(3))
        return cpi_factor(pim, X(k), V(k), X(k + 1), V(k + 1), B(0))

    return make


def _max_diff(a_poses, b_poses) -> float:
    dp = max(np.linalg.norm(a.translation() - b.translation()) for a, b in zip(a_poses, b_poses, strict=True))
    dr = max(np.linalg.norm(gtsam.Rot3.Logmap(a.rotation().between(b.rotation())))
             for a, b in zip(a_poses, b_poses, strict=True))
    return max(dp, dr)


@pytest.mark.parametrize("model", ["discrete", "cpi1", "cpi2"])
def test_chain_agrees_with_gtsam_imu_factor(real_imu, model):
    """Our factor's graph vs a gtsam.ImuFactor graph on the same real IMU: they agree to the
    difference of the preintegration models. gtsam.ImuFactor takes GTSAM's default (tangent-space)
    preintegration, 4e-7 m from its manifold scheme = vinkit's discrete model; CPI Model 1/2 differ
    from both by what their model assumes (mm over a second of motion)."""
    imu, idx = real_imu
    ref_p, _ = _chain(imu, idx, _gtsam_factor(imu))
    our_p, _ = _chain(imu, idx, _ours(imu, model))
    discrete_p, _ = _chain(imu, idx, _ours(imu, "discrete"))
    assert _max_diff(discrete_p, ref_p) < 1e-6
    assert _max_diff(our_p, ref_p) <= _max_diff(our_p, discrete_p) + 1e-6
    if model != "discrete":
        assert 1e-5 < _max_diff(our_p, discrete_p) < 5e-3  # a model difference, not a bug
    assert np.linalg.norm(ref_p[-1].translation() - ref_p[0].translation()) > 0.1  # a real motion


def test_discrete_chain_is_gtsam_manifold_preintegration_to_1e9(real_imu):
    """The same scheme in GTSAM: PreintegratedImuMeasurementsManifold.predict from the first state."""
    imu, idx = real_imu
    our_p, our_v = _chain(imu, idx, _ours(imu, "discrete"))
    params = params_from_noise(EUROC_IMU_NOISE, G)
    bias = gtsam.imuBias.ConstantBias(np.array([0.05, -0.02, 0.1]), np.array([-0.002, 0.02, 0.08]))
    state = gtsam.NavState(our_p[0], our_v[0])
    for k in range(len(idx) - 1):
        pim = gtsam.PreintegratedImuMeasurementsManifold(params, bias)
        for i in range(idx[k], idx[k + 1]):
            pim.integrateMeasurement(imu.accel[i], imu.gyro[i], imu.t[i + 1] - imu.t[i])
        state = pim.predict(state, bias)
        assert np.linalg.norm(state.pose().translation() - our_p[k + 1].translation()) < 1e-9
        assert np.linalg.norm(state.velocity() - our_v[k + 1]) < 1e-9
        assert np.linalg.norm(gtsam.Rot3.Logmap(state.pose().rotation().between(our_p[k + 1].rotation()))) < 1e-9


def test_jacobians_match_numerical_derivatives(real_imu):
    """GTSAM's own numerical derivative of the factor's error on Pose3/Vector3/ConstantBias."""
    imu, idx = real_imu
    bias = gtsam.imuBias.ConstantBias(np.array([0.05, -0.02, 0.1]), np.array([-0.002, 0.02, 0.08]))
    for model in ("cpi1", "cpi2", "discrete"):
        pim = cpi_measurement(imu.t, imu.gyro, imu.accel, imu.t[idx[0]], imu.t[idx[2]], model, bias, EUROC_IMU_NOISE,
                              G, R_lin=gtsam.Rot3.Ypr(0.2, 0.1, 0.0).matrix())
        for combined in (False, True):
            f = cpi_factor(pim, X(0), V(0), X(1), V(1), B(0), B(1) if combined else None)
            vals = gtsam.Values()
            vals.insert(X(0), gtsam.Pose3(gtsam.Rot3.Ypr(0.25, 0.12, -0.05), np.array([0.1, 0.2, 0.3])))
            vals.insert(X(1), gtsam.Pose3(gtsam.Rot3.Ypr(0.3, 0.1, 0.02), np.array([0.3, 0.1, 0.4])))
            vals.insert(V(0), np.array([0.5, -0.2, 0.1]))
            vals.insert(V(1), np.array([0.6, -0.1, 0.0]))
            vals.insert(B(0), gtsam.imuBias.ConstantBias(np.array([0.06, -0.01, 0.1]), np.array([0.0, 0.02, 0.07])))
            if combined:
                vals.insert(B(1), gtsam.imuBias.ConstantBias(np.array([0.05, 0.0, 0.1]), np.array([0.0, 0.03, 0.07])))
            lin = f.linearize(vals)
            A, _ = lin.jacobian()
            # Central differences on each key's tangent space.
            cols, eps = [], 1e-6
            keys = f.keys()  # a gtsam KeyVector
            for key in keys:
                dim = 6 if key in (X(0), X(1), B(0), B(1)) else 3
                for d in range(dim):
                    e = np.zeros(dim)
                    e[d] = eps
                    plus, minus = gtsam.Values(vals), gtsam.Values(vals)
                    for vv, s in ((plus, 1.0), (minus, -1.0)):
                        delta = gtsam.VectorValues()
                        delta.insert(key, s * e)
                        vv.update(vv.retract(delta))
                    wp = f.whitenedError(plus)
                    wm = f.whitenedError(minus)
                    cols.append((wp - wm) / (2 * eps))
            np.testing.assert_allclose(A, np.column_stack(cols), rtol=1e-5, atol=1e-5)


def test_bias_far_from_the_linearization_point_is_reintegrated(real_imu):
    imu, idx = real_imu
    pim = cpi_measurement(imu.t, imu.gyro, imu.accel, imu.t[idx[0]], imu.t[idx[1]], "cpi1", None, EUROC_IMU_NOISE, G)
    f = cpi_factor(pim, X(0), V(0), X(1), V(1), B(0))
    far = gtsam.imuBias.ConstantBias(np.zeros(3), np.array([0.05, 0.0, 0.0]))  # 0.05 rad/s > 0.01
    fresh = cpi_measurement(imu.t, imu.gyro, imu.accel, imu.t[idx[0]], imu.t[idx[1]], "cpi1", far, EUROC_IMU_NOISE, G)
    vals = gtsam.Values()
    for k in (0, 1):
        vals.insert(X(k), gtsam.Pose3())
        vals.insert(V(k), np.zeros(3))
    vals.insert(B(0), far)
    e_first = f.unwhitenedError(vals)
    e_fresh = cpi_factor(fresh, X(0), V(0), X(1), V(1), B(0)).unwhitenedError(vals)
    np.testing.assert_allclose(e_first, e_fresh, atol=1e-12)


def test_params_round_trip():
    p = params_from_noise(EUROC_IMU_NOISE, 9.79, combined=True)
    noise, g = noise_from_params(p)
    assert g == pytest.approx(9.79)
    np.testing.assert_allclose([noise.sigma_g, noise.sigma_a, noise.sigma_bg, noise.sigma_ba],
                               [EUROC_IMU_NOISE.sigma_g, EUROC_IMU_NOISE.sigma_a, EUROC_IMU_NOISE.sigma_bg,
                                EUROC_IMU_NOISE.sigma_ba], rtol=1e-12)
    plain = noise_from_params(params_from_noise(EUROC_IMU_NOISE))[0]
    assert plain.sigma_bg == 0.0


def test_the_documented_example_runs(shared_dir, capsys):
    import re
    from pathlib import Path

    doc = Path(__file__).parents[2] / "docs" / "gtsam_factor.md"
    code = re.search(r"```python\n(.*?)```", doc.read_text(), re.S).group(1)
    code = code.replace("../shared", str(shared_dir))
    exec(compile(code, str(doc), "exec"), {})
    err = np.array([float(x) for x in capsys.readouterr().out.strip("[] \n").split()])
    assert np.linalg.norm(err) < 0.5
