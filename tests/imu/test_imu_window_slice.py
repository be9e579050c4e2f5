"""``window_slice``: preintegrating the bracketing samples equals preintegrating the whole record."""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.errors import VinkitError
from vinkit.imu import preintegrate, window_slice


@pytest.mark.parametrize(("t0", "t1"), [(0.0123, 0.4567), (0.0, 0.1), (0.3, 0.995), (0.5, 0.5051)])
def test_slice_gives_the_same_preintegration(t0, t1):
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.004, 0.006, 200)) - 0.005
    t[0] = 0.0
    gyro, accel = rng.normal(size=(200, 3)), rng.normal(size=(200, 3)) + [0, 0, 9.81]
    sl = window_slice(t, t0, t1)
    full = preintegrate(t, gyro, accel, t0, t1, model="cpi1")
    part = preintegrate(t[sl], gyro[sl], accel[sl], t0, t1, model="cpi1")
    assert sl != slice(None) and t[sl][0] <= t0 and t[sl][-1] >= t1
    for a, b in ((full.dR, part.dR), (full.alpha, part.alpha), (full.cov, part.cov)):
        assert np.array_equal(a, b)


def test_window_outside_the_record_is_still_reported():
    t = np.linspace(0.0, 1.0, 201)
    sl = window_slice(t, 0.9, 1.5)
    assert sl == slice(None)
    with pytest.raises(VinkitError, match="outside"):
        preintegrate(t[sl], np.zeros((201, 3)), np.zeros((201, 3)), 0.9, 1.5)


def test_linear_sampling_holds_each_interval_at_its_midpoint():
    """Point samples of a linear signal: every held value is the signal at its interval's middle
    (partial first and last intervals included), so the integral of the held signal is exact."""
    import numpy as np

    from vinkit.imu import window_segments

    t = np.linspace(0.0, 1.0, 11)
    gyro = np.column_stack([t, 2 * t, -t]) + 0.3
    accel = np.column_stack([3 * t, t, t]) + [0.0, 0.0, 9.81]
    dts, W, A = window_segments(t, gyro, accel, 0.137, 0.861, sampling="linear")
    nodes = 0.137 + np.concatenate([[0.0], np.cumsum(dts)])
    mid = 0.5 * (nodes[:-1] + nodes[1:])
    np.testing.assert_allclose(W, np.column_stack([mid, 2 * mid, -mid]) + 0.3, atol=1e-12)
    np.testing.assert_allclose(A[:, 0], 3 * mid, atol=1e-12)
    exact = 0.5 * (0.861**2 - 0.137**2) + 0.3 * (0.861 - 0.137)
    assert dts @ W[:, 0] == np.float64(exact) or abs(dts @ W[:, 0] - exact) < 1e-12
    # The hold model reads the same signal at each interval's start instead.
    _, W_hold, _ = window_segments(t, gyro, accel, 0.137, 0.861)
    assert abs(dts @ W_hold[:, 0] - exact) > 1e-3
