"""Histogram voting (FnT Sec. 4.1) and track windows."""

from __future__ import annotations

import numpy as np
import pytest
from _init_motion import exact_problem, varying

from vinkit.datasets import FeatureTracks
from vinkit.errors import VinkitError
from vinkit.init import ClosedFormSolver
from vinkit.init.outliers import ATTITUDE, SPEED, detect_outliers, histogram_vote
from vinkit.init.windows import track_window


def test_voting_flags_wrong_last_image_associations():
    terms, bearings, _ = exact_problem(varying, 8, 20, duration=1.5, seed=1)
    rng = np.random.default_rng(0)
    bearings = bearings + np.deg2rad(0.05) * rng.standard_normal(bearings.shape)
    wrong = np.array([2, 7, 11, 16])
    last = bearings[-1].copy()
    last[wrong] = bearings[-1, np.roll(wrong, 1)]  # swap associations among the wrong ones
    bearings[-1] = last
    vote = detect_outliers(ClosedFormSolver(), terms, bearings)
    assert not vote.inliers[wrong].any()
    assert vote.inliers.sum() >= 12  # most of the 16 inliers kept
    for use in (SPEED, ATTITUDE):
        v = histogram_vote(vote.values, vote.solved, use)
        assert v.inliers.sum() >= vote.inliers.sum()  # fewer histograms: never fewer inliers


def test_vote_window_is_the_densest_bin():
    values = np.zeros((9, 5))
    values[:6] = 1.0 + 0.01 * np.arange(6)[:, None]
    values[6:] = [[5.0] * 5, [-3.0] * 5, [9.0] * 5]
    vote = histogram_vote(values, widths=np.full(5, 0.2))
    assert vote.inliers.tolist() == [True] * 6 + [False] * 3
    with pytest.raises(VinkitError, match="use"):
        histogram_vote(values, use=("yaw",))
    with pytest.raises(VinkitError, match="shape"):
        histogram_vote(values[:, :3])


def test_voting_needs_five_images():
    terms, bearings, _ = exact_problem(varying, 4, 5)
    with pytest.raises(VinkitError, match="n_i >= 5"):
        detect_outliers(ClosedFormSolver(), terms, bearings)


def _tracks():
    # 5 frames at 10 Hz; feature 1 everywhere, feature 2 missing in frame 3, feature 3 only in 0-1.
    rows = []
    for j in range(5):
        for f in (1, 2, 3):
            if (f == 2 and j == 3) or (f == 3 and j > 1):
                continue
            rows.append((j * 100_000_000, f, 0.1 * f + 0.01 * j, -0.05 * f))
    t_ns, fid, x, y = (np.array(c) for c in zip(*rows, strict=True))
    return FeatureTracks(t_ns.astype(np.int64), np.zeros(len(t_ns), int), fid.astype(np.int64),
                         np.full((len(t_ns), 2), np.nan), np.column_stack([x, y]))


def test_track_window_keeps_complete_tracks():
    tr = _tracks()
    win = track_window(tr, 0, 0.0, 0.45)
    assert win.feature_ids.tolist() == [1]
    assert np.allclose(win.t_images, np.arange(5) * 0.1)
    assert np.allclose(win.xy[:, 0, 0], 0.1 + 0.01 * np.arange(5))
    win2 = track_window(tr, 0, 0.0, 0.25)
    assert win2.feature_ids.tolist() == [1, 2]
    win3 = track_window(tr, 0, 0.0, 0.45, max_images=3)
    assert np.allclose(win3.t_images, [0.0, 0.2, 0.4])
    with pytest.raises(VinkitError, match="frame"):
        track_window(tr, 0, 10.0, 1.0)
    with pytest.raises(VinkitError, match="duration"):
        track_window(tr, 0, 0.0, 0.0)
