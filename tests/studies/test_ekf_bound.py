"""Posterior Cramer-Rao bound of the ICRA Sec. VI.C runs vs the Monte Carlo errors of the filters."""

import numpy as np

from vinkit.studies.ekf_studies import compare, errors


def test_bound_matches_the_monte_carlo_errors_while_the_problem_is_near_linear():
    # 5 s runs: the rig stays within a few metres of the feature, the filters are near-optimal,
    # so their mean absolute errors over many seeds must sit at the bound (not far below it,
    # which would make it no bound, nor far above, which would make it useless).
    _, runs, _ = compare("icra", trials=40, seed=100, duration=5.0)
    for key in ("dist", "speed"):
        bound = np.mean([r.bound[key] for r in runs], axis=0)
        for attr in ("full", "observable"):
            err = np.nanmean([errors(getattr(r, attr), r.scenario)[key] for r in runs], axis=0)
            ratio = err[5:].mean() / bound[5:].mean()
            assert 0.6 < ratio < 1.6, (key, attr, ratio)


def test_bound_starts_at_the_prior_and_is_reported_in_the_summary():
    summary, runs, _ = compare("icra", trials=2, seed=3, duration=2.0)
    assert set(summary["cramer_rao_bound"]) == {"dist_err_slope_m_per_s", "final_dist_err_m",
                                                "roll_pitch_err_slope_deg_per_s", "speed_err_slope_m_per_s"}
    sc = runs[0].scenario
    d = np.linalg.norm(sc.p_W[0] - sc.features[0])
    # ICRA_PRIOR: 3.2 % of the distance as the std of r (and of the feature), both radial.
    assert 0.5 * 0.032 * d < runs[0].bound["dist"][0] < 2.5 * 0.032 * d
