"""Small-N versions of the Monte Carlo studies (the 1000-trial runs are scripts/closed_form_mc.py)."""

from __future__ import annotations

import numpy as np

from vinkit.studies.closed_form_protocols import outlier_trial, run_trial, simulate_trial


def test_fnt_trial_truth_is_consistent():
    imu, t_images, bearings, truth = simulate_trial("fnt", 3, seed=5)
    assert bearings.shape == (t_images.size, 3, 3)
    assert abs(np.linalg.norm(truth["G"]) - 9.81) < 1e-12
    assert np.allclose(np.linalg.norm(bearings, axis=-1), 1.0)
    # Features fill the 1 m box around the start (FnT Sec. 3.3.3): ranges below sqrt(3) m at t0.
    assert np.all(truth["lambdas"][0] < np.sqrt(3.0))


def test_fnt_small_n_refinement_beats_plain_closed_form():
    seeds = range(4)
    refined = [run_trial("fnt", 2, s) for s in seeds]
    plain = [run_trial("fnt", 2, s, refine=False) for s in seeds]
    assert not any(r["failed"] for r in refined)
    mean = {k: np.mean([r[k] for r in refined]) for k in ("E_v", "E_scale_pct", "E_roll_deg", "E_pitch_deg")}
    assert mean["E_v"] < np.mean([r["E_v"] for r in plain])
    assert mean["E_scale_pct"] < np.mean([r["E_scale_pct"] for r in plain])
    # Roll/pitch at the level of FnT Table 3.2 for N_f = 1 (0.49 / 0.47 deg) or better.
    assert mean["E_roll_deg"] < 0.49 and mean["E_pitch_deg"] < 0.47


def test_outlier_trial_reports_rates():
    out = outlier_trial(0.4, seed=1, n_features=12, n_images=16)
    for k in ("MI_V", "MI_rp", "MI_all", "FI_V", "FI_rp", "FI_all"):
        assert 0.0 <= out[k] <= 100.0
    # Combining histograms can only reject more: fewer false inliers, more missed inliers.
    assert out["FI_all"] <= min(out["FI_V"], out["FI_rp"])
    assert out["MI_all"] >= max(out["MI_V"], out["MI_rp"])
