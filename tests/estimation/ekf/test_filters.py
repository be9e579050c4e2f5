"""Behaviour of both EKFs on simulated motion: exact tracking, singular charts, bad input."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.estimation.ekf import (
    CovarianceError,
    EkfInputWarning,
    FullState,
    FullStateEkf,
    ObservableModeEkf,
    ObservableModes,
)
from vinkit.estimation.ekf.modes import gravity_direction
from vinkit.geometry import GRAVITY, Exp, Log
from vinkit.sensors import ImuNoise
from vinkit.sim import RandomMotionTrajectory
from vinkit.studies.ekf_scenarios import _look_at
from vinkit.studies.ekf_studies import errors, run_filter

TINY = ImuNoise(1e-7, 1e-6, 1e-9, 1e-8)


def _fnt_like(seed: int, duration: float = 4.0):
    """FnT Sec. 3.3.1 motion: piecewise-constant angular speed, so the held-sample scheme is exact."""
    return RandomMotionTrajectory.fnt(duration=duration, seed=seed, sigma_omega_deg=20.0)


FEATURES = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 1.0], [-1.0, 1.5, 2.0]])


def _full_ekf(x: FullState, sigmas: np.ndarray) -> FullStateEkf:
    return FullStateEkf(x, np.diag(sigmas**2), TINY, estimate_bias=True)


def test_noise_free_propagation_is_exact(make_scenario):
    """Held-sample integration of piecewise-constant inputs reproduces the truth to round-off."""
    sc = make_scenario(_fnt_like(1), FEATURES, frame_rate=1.0)
    full = _full_ekf(sc.truth_state(0), np.full(20, 1e-3))
    with pytest.raises(DegenerateProblemError):  # FnT starts level: m_1, m_2 are 0/0 there
        ObservableModeEkf(sc.truth_modes(0), 1e-6 * np.eye(14), TINY)
    obs = ObservableModeEkf(sc.truth_modes(0), 1e-6 * np.eye(14), TINY, P0_chart="south")
    tf, to = run_filter(full, sc, fuse_after=np.inf), run_filter(obs, sc, fuse_after=np.inf)
    for tr in (tf, to):
        e = errors(tr, sc)
        assert np.max(e["dist"]) < 1e-9 and np.max(e["speed"]) < 1e-9 and np.max(e["roll_pitch_deg"]) < 1e-7
    assert np.max(errors(tf, sc)["position"]) < 1e-8  # readings are taken 1 ns after the knots


def test_noise_free_tracking_converges_to_the_truth(make_scenario):
    rng = np.random.default_rng(12)
    """Started off the truth, both filters converge on exact bearings (errors shrink > 100x)."""
    sc = make_scenario(_fnt_like(2, 8.0), FEATURES)
    truth = sc.truth_state(0)
    sig = np.array([0.05] * 3 + [0.05] * 3 + [np.deg2rad(1.0)] * 3 + [0.05] * 2 + [1e-3] * 6 + [0.05] * 3)
    full = _full_ekf(truth, sig)
    full.x = full.inject(sig * rng.standard_normal(full.dim) * 0.5)
    tm = sc.truth_modes(0)
    so = np.r_[[0.05] * 12, [0.02] * 2]
    start = ObservableModes(F=tm.F + 0.03, V=tm.V - 0.03, z=Exp([0.01, -0.01, 0.0]) @ tm.z)
    obs = ObservableModeEkf(start, np.diag(so**2), TINY, P0_chart="south")
    for ekf in (full, obs):
        tr = run_filter(ekf, sc)
        e = errors(tr, sc)
        assert e["dist"][-1] < 1e-2 * max(e["dist"][0], 1e-2)
        assert e["roll_pitch_deg"][-1] < 1e-2 * e["roll_pitch_deg"][0]
        assert e["speed"][-1] < 1e-3
    assert np.linalg.norm(full.x.r - sc.p_W[-1]) < 1e-3
    assert np.degrees(np.linalg.norm(Log(full.x.R.T @ sc.R_WB[-1]))) < 0.02


def _rolling_through_level(duration: float = 4.0) -> RandomMotionTrajectory:
    """Constant roll rate from roll -0.2 rad, pitch 0.1 rad: roll crosses zero (m_2 singular)."""
    k = int(duration * 100)
    R0 = Exp([0.0, 0.1, 0.0]) @ Exp([-0.2, 0.0, 0.0])
    return RandomMotionTrajectory(np.zeros((k, 3)), np.tile([0.1, 0.0, 0.0], (k, 1)), np.zeros((k, 3)),
                                  p0=(0.2, -0.1, -3.0), v0=(0.05, 0.0, 0.0), R0=R0)


def test_observable_ekf_crosses_the_singularity_of_m(make_scenario):
    sc = make_scenario(_rolling_through_level(), FEATURES[:1], pinhole=True)
    obs = ObservableModeEkf(sc.truth_modes(0), 1e-6 * np.eye(8), TINY)
    assert obs.chart.name == "m"
    tr = run_filter(obs, sc)
    assert tr.stopped is None and obs.chart_switches >= 2 and obs.chart.name == "m"
    e = errors(tr, sc)
    assert np.max(e["dist"]) < 1e-6 and np.max(e["roll_pitch_deg"]) < 1e-6
    # The paper's literal filter cannot pass zero roll: it stops with a clear error.
    literal = ObservableModeEkf(sc.truth_modes(0), 1e-6 * np.eye(8), TINY, chart="m")
    tr = run_filter(literal, sc)
    assert tr.stopped is not None and "ill conditioned" in tr.stopped
    with pytest.raises(DegenerateProblemError):
        for _ in range(400):
            literal.propagate(0.01, [0.1, 0.0, 0.0], [0.0, 0.0, GRAVITY])


def _one_feature_filters():
    R = _look_at(np.array([0.1, 0.2, 1.0]), 0.3)
    x = FullState(r=np.array([-0.3, -0.6, -3.0]), v=np.zeros(3), R=R)
    full = FullStateEkf(x, 1e-4 * np.eye(9), TINY)
    m = ObservableModes(F=((x.features - x.r) @ x.R), V=np.zeros(3), z=gravity_direction(R))
    obs = ObservableModeEkf(m, 1e-4 * np.eye(8), TINY)
    return full, obs


@pytest.mark.parametrize("which", [0, 1])
def test_bad_input_is_skipped_and_counted(which):
    ekf = _one_feature_filters()[which]
    P = ekf.P.copy()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert ekf.update([0], [[np.nan, 0.1]], 0.01) == 0  # NaN bearing
        assert ekf.update([0], [[0.0, 0.0, -1.0]], 0.01) == 0  # bearing opposite to the feature
        assert ekf.update([], np.zeros((0, 2)), 0.01) == 0  # no features visible
        assert ekf.update([5], [[0.0, 0.1]], 0.01) == 0  # unknown feature
        assert not ekf.propagate(0.01, [np.nan, 0, 0], [0, 0, 9.8])
        assert not ekf.propagate(-0.01, [0, 0, 0], [0, 0, 9.8])
    assert sum(issubclass(w.category, EkfInputWarning) for w in caught) == 5  # once per reason
    assert ekf.rejected == {"nan": 1, "behind_camera": 1, "no_features": 4, "unknown_feature": 1, "imu": 2}
    np.testing.assert_array_equal(ekf.P, P)  # nothing was fused
    assert ekf.update([0], [[0.0, 0.0, 1.0]], 0.01) == 1


def test_feature_predicted_behind_the_pinhole_camera_is_skipped():
    full, _ = _one_feature_filters()
    full.x.r = np.array([0.0, 0.0, 3.0])  # the feature is now behind the camera
    with pytest.warns(EkfInputWarning, match="behind the camera"):
        assert full.update([0], [[0.01, 0.02]], 0.01) == 0
    assert full.rejected["behind_camera"] == 1


def test_invalid_arguments_raise_clear_errors():
    full, obs = _one_feature_filters()
    with pytest.raises(VinkitError, match="shape"):
        full.update([0, 1], [[0.0, 0.1]], 0.01)
    with pytest.raises(VinkitError, match="sigma_rad"):
        obs.update([0], [[0.0, 0.1]], -1.0)
    with pytest.raises(VinkitError, match="9x9"):
        FullStateEkf(full.x, np.eye(8), TINY)
    with pytest.raises(VinkitError, match="features\\[0\\]"):
        FullStateEkf(FullState(r=np.zeros(3), v=np.zeros(3), R=np.eye(3), features=np.ones((1, 3))),
                     np.eye(9), TINY)


def test_covariance_that_is_not_positive_definite_stops_with_an_error():
    full, obs = _one_feature_filters()
    bad = np.eye(9)
    bad[0, 0] = -1.0
    with pytest.raises(CovarianceError, match="positive definite"):
        FullStateEkf(full.x, bad, TINY)
    obs.P[0, 0] = np.nan
    with pytest.raises(CovarianceError, match="non-finite"):
        obs.propagate(0.01, [0.0, 0.0, 0.0], [0.0, 0.0, GRAVITY])
