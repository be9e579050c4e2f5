"""NEES of both EKFs on the papers' noisy simulations, against the chi-square 95 % band."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from vinkit.estimation.ekf import FullStateEkf, ObservableModeEkf
from vinkit.studies.ekf_scenarios import fnt_scenario, icra_scenario
from vinkit.studies.ekf_studies import run_filter

# The feature leaves the field of view in some runs: those frames are skipped with a warning.
pytestmark = pytest.mark.filterwarnings("ignore::vinkit.estimation.ekf.EkfInputWarning")


def _start_errors(ekf, sig: np.ndarray, rng: np.random.Generator) -> None:
    """Move the start of ``ekf`` by an error drawn from its own ``P0 = diag(sig^2)``."""
    dx = sig * rng.standard_normal(len(sig))
    if isinstance(ekf, FullStateEkf):
        ekf.x = ekf.inject(dx)
    else:
        ekf.inject(dx)


@pytest.mark.parametrize(
    ("protocol", "runs", "duration"),
    [("icra", 12, 8.0), ("fnt", 8, 4.0)],
)
def test_nees_in_the_95_percent_band(protocol, runs, duration):
    """Correctly initialized (start error drawn from P0), both filters are consistent.

    FnT runs without the deliberate camera-IMU extrinsic error of Sec. 3.3.2, which no filter here
    models (with it the NEES is about twice the dimension: see the init-study script).
    """
    rng = np.random.default_rng(5)
    nees = {"full": [], "observable": []}
    dims = {}
    for i in range(runs):
        sc = icra_scenario(200 + i, duration) if protocol == "icra" else fnt_scenario(200 + i, duration, extrinsic_error=False)
        n, bias = len(sc.features), protocol == "fnt"
        sig = np.r_[[0.05] * 6, [np.deg2rad(0.5)] * 3, [0.05] * 2 * (n >= 2),
                    [0.002] * 3 * bias, [np.deg2rad(0.05)] * 3 * bias]
        full = FullStateEkf(sc.truth_state(0), np.diag(sig**2), sc.noise, estimate_bias=bias)
        _start_errors(full, sig, rng)
        tm = sc.truth_modes(0)
        so = np.r_[[0.05] * (3 * n + 3), [0.01] * 2]
        chart = "m" if min(abs(tm.z[:2])) > 0.05 else "south"
        obs = ObservableModeEkf(tm, np.diag(so**2), sc.noise, P0_chart=chart)
        _start_errors(obs, so, rng)
        for name, ekf in (("full", full), ("observable", obs)):
            tr = run_filter(ekf, sc)
            assert tr.stopped is None
            nees[name].append(tr.nees)
            dims[name] = ekf.dim
    for name, values in nees.items():
        mean_t = np.mean(values, axis=0)  # Monte Carlo average at each camera time
        d = dims[name]
        lo, hi = chi2.ppf([0.025, 0.975], runs * d) / runs
        inside = np.mean((mean_t > lo) & (mean_t < hi))
        assert inside >= 0.8, (name, inside, mean_t.mean(), d)
        assert 0.8 * d < mean_t.mean() < 1.2 * d, (name, mean_t.mean(), d)


def test_both_filters_estimate_the_same_observable_modes():
    """From the same start, the two parametrizations (ICRA Sec. II vs Sec. V) agree on the
    observable modes up to linearization effects: their difference is far below their error."""
    from vinkit.studies.ekf_studies import compare_trial, errors

    trial = compare_trial("icra", 7, 8.0)
    ef, eo = errors(trial.full, trial.scenario), errors(trial.observable, trial.scenario)
    gap = np.abs(np.linalg.norm(trial.full.F0, axis=1) - np.linalg.norm(trial.observable.F0, axis=1))
    assert np.max(gap) < 0.1 * np.max(ef["dist"]) and np.max(gap) < 0.1 * np.max(eo["dist"])
    tilt_gap = np.degrees(np.arccos(np.clip(np.sum(trial.full.z * trial.observable.z, axis=1), -1, 1)))
    assert np.max(tilt_gap) < 0.2 * np.max(ef["roll_pitch_deg"])
