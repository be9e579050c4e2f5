"""The numba SO(3) maps equal the numpy ones (``vinkit.geometry.so3``), near 0 and pi included."""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.geometry import Exp, Jr, Jr_inv, Log, skew
from vinkit.geometry.so3_nb import Exp_nb, Jr_inv_nb, Jr_nb, Log_nb, mm, mtm, skew_nb

PHIS = [np.array([1e-7, -2e-7, 3e-8]), np.array([0.3, -0.2, 0.1]), np.array([0.0, 0.0, np.pi - 1e-4]),
        np.array([2.0, -1.0, 0.5])]


@pytest.mark.parametrize("phi", PHIS)
def test_maps_match_numpy(phi):
    np.testing.assert_allclose(Exp_nb(phi), Exp(phi), atol=1e-14)
    np.testing.assert_allclose(Log_nb(Exp(phi)), Log(Exp(phi)), atol=1e-12)
    np.testing.assert_allclose(Jr_nb(phi), Jr(phi), atol=1e-13)
    np.testing.assert_allclose(Jr_inv_nb(phi), Jr_inv(phi), atol=1e-12)
    np.testing.assert_allclose(skew_nb(phi), skew(phi), atol=0)


def test_products():
    rng = np.random.default_rng(0)
    A, B = rng.normal(size=(3, 3)), rng.normal(size=(3, 5))
    np.testing.assert_allclose(mm(A, B), A @ B, atol=1e-14)
    np.testing.assert_allclose(mtm(A, B), A.T @ B, atol=1e-14)
