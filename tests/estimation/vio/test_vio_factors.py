"""Visual factor: analytic Jacobians vs central finite differences on the manifold; Cauchy cost."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from vinkit.estimation.vio.factors import (
    CameraExtrinsics,
    L,
    P,
    R,
    TrackObservations,
    cauchy_transform,
    observation_factors,
    track_factor,
)
from vinkit.geometry import Exp, make_T


def numerical_jacobians(factor: gtsam.CustomFactor, values: gtsam.Values, eps: float = 1e-6):
    """Central differences of the whitened error along each key's retraction ``x.retract(d)``."""
    out = []
    keys = factor.keys()
    for key in keys:
        dim = values.zeroVectors().at(key).size
        cols = []
        for i in range(dim):
            errs = []
            for sign in (1.0, -1.0):
                d = np.zeros(dim)
                d[i] = sign * eps
                delta = gtsam.VectorValues()
                delta.insert(key, d)
                errs.append(factor.whitenedError(_retract(values, key, delta)))
            cols.append((errs[0] - errs[1]) / (2 * eps))
        out.append(np.column_stack(cols))
    return out


def _retract(values: gtsam.Values, key: int, delta: gtsam.VectorValues) -> gtsam.Values:
    full = values.zeroVectors()
    full.update(delta)
    return values.retract(full)


def stereo_rig() -> CameraExtrinsics:
    T0 = make_T(Exp([0.02, -1.55, 0.01]), [0.02, -0.06, 0.01])
    T1 = make_T(Exp([0.01, -1.56, 0.02]), [0.03, 0.05, 0.01])
    return CameraExtrinsics.from_T_BS([T0, T1])


def random_track(rng: np.random.Generator):
    """A landmark seen from 4 frames (anchor 0) by both cameras, with noisy measurements."""
    ext = stereo_rig()
    values = gtsam.Values()
    for k in range(4):
        values.insert(R(k), gtsam.Rot3(Exp(rng.normal(0, 0.3, 3))))
        values.insert(P(k), rng.normal(0, 0.5, 3))
    lm = np.array([0.1, -0.2, 0.25])
    values.insert(L(7), lm)
    frames = np.array([0, 0, 1, 1, 2, 3])
    cams = np.array([0, 1, 0, 1, 1, 0])
    xy = rng.normal(0, 0.3, (6, 2))
    return TrackObservations(0, frames, cams, xy), values, ext


@pytest.mark.parametrize("cauchy_k", [None, 1.0])
def test_track_factor_jacobians_match_finite_differences(cauchy_k):
    rng = np.random.default_rng(3)
    obs, values, ext = random_track(rng)
    f = track_factor(obs, L(7), ext, sigma=0.05, cauchy_k=cauchy_k)
    lin = f.linearize(values)
    A = lin.jacobian()[0]
    num = np.column_stack(numerical_jacobians(f, values))
    assert np.abs(num).max() > 1.0  # the test would catch wrong blocks
    np.testing.assert_allclose(A, num, atol=1e-6 * np.abs(num).max())


def test_anchor_time_observations_depend_only_on_the_landmark():
    """App. C cases (i)/(ii): anchor-time observations of a fresh track need no pose keys."""
    rng = np.random.default_rng(4)
    _, values, ext = random_track(rng)
    obs = TrackObservations(0, np.array([0, 0]), np.array([0, 1]), np.array([[0.1, -0.2], [0.3, -0.1]]))
    f = track_factor(obs, L(7), ext, sigma=1.0, cauchy_k=None)
    assert list(f.keys()) == [L(7)]
    # Case (i): h = [alpha, beta, 1], so the residual is [alpha, beta] - z.
    np.testing.assert_allclose(f.unwhitenedError(values)[:2], [0.0, 0.0], atol=1e-12)


def test_cauchy_transform_cost_and_jacobian():
    rng = np.random.default_rng(5)
    r = rng.normal(0, 2.0, (50, 2))
    k = 1.3
    rp, D = cauchy_transform(r, k)
    n2 = (r**2).sum(1)
    np.testing.assert_allclose(0.5 * (rp**2).sum(1), 0.5 * k * k * np.log1p(n2 / k**2), rtol=1e-12)
    eps = 1e-6
    for i in range(2):
        d = np.zeros(2)
        d[i] = eps
        num = (cauchy_transform(r + d, k)[0] - cauchy_transform(r - d, k)[0]) / (2 * eps)
        np.testing.assert_allclose(D[:, :, i], num, atol=1e-7)


def test_track_factor_cost_equals_gtsam_robust_cauchy_per_observation():
    rng = np.random.default_rng(6)
    obs, values, ext = random_track(rng)
    track = track_factor(obs, L(7), ext, sigma=0.05, cauchy_k=1.0)
    singles = observation_factors(obs, L(7), ext, sigma=0.05, cauchy_k=1.0)
    total = sum(f.error(values) for f in singles)
    assert total > 1.0
    np.testing.assert_allclose(track.error(values), total, rtol=1e-10)
