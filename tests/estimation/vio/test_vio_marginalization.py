"""Marginalization (CPI eq. 25–35) against a dense Schur complement computed by hand."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from vinkit.errors import DegenerateProblemError
from vinkit.estimation.vio.factors import L, R, V
from vinkit.estimation.vio.marginalization import marginalize
from vinkit.estimation.vio.window import put_square, take_square


def linear_factor(keys, A_blocks, b):
    """Whitened linear residual ``sum_i A_i x_i - b`` on 3-vector keys (exactly Gaussian)."""

    def err(this, values, H):
        r = sum(A @ values.atVector(k) for k, A in zip(keys, A_blocks, strict=True)) - b
        if H is not None:
            for i, A in enumerate(A_blocks):
                H[i] = A
        return r

    return gtsam.CustomFactor(gtsam.noiseModel.Unit.Create(len(b)), gtsam.KeyVector(keys), err)


def _keys_list(f) -> list[int]:
    keys = f.keys()  # a gtsam KeyVector, not a dict
    return list(keys)


def _keys(f) -> set[int]:
    return set(_keys_list(f))


def problem(rng):
    keys = [V(0), V(1), L(2), L(3)]
    values = gtsam.Values()
    for k in keys:
        values.insert(k, rng.normal(size=3))
    factors = [linear_factor([keys[i]], [rng.normal(size=(3, 3))], rng.normal(size=3)) for i in range(4)]
    pairs = [(0, 1), (1, 2), (0, 2), (2, 3), (1, 3)]
    factors += [linear_factor([keys[i], keys[j]], [rng.normal(size=(4, 3)), rng.normal(size=(4, 3))],
                              rng.normal(size=4)) for i, j in pairs]
    return keys, values, factors


def dense_system(factors, values, keys):
    """Information matrix and gradient ``(H, g)`` of ``0.5 |r|^2`` at ``values``, blocks in ``keys`` order."""
    idx = {k: i for i, k in enumerate(keys)}
    H = np.zeros((3 * len(keys), 3 * len(keys)))
    g = np.zeros(3 * len(keys))
    for f in factors:
        lin = f.linearize(values)
        J, b = lin.jacobian()  # residual J dx - b, so r = -b at dx = 0
        r = -b
        cols = np.concatenate([np.arange(3 * idx[k], 3 * idx[k] + 3) for k in _keys_list(lin)])
        H[np.ix_(cols, cols)] += J.T @ J
        g[cols] += J.T @ r
    return H, g


def test_prior_equals_the_dense_schur_complement():
    rng = np.random.default_rng(0)
    keys, values, factors = problem(rng)
    priors = marginalize(factors, values, [V(0), L(2)])
    kept = [V(1), L(3)]
    H, g = dense_system(factors, values, [V(0), L(2), V(1), L(3)])
    m, r = slice(0, 6), slice(6, 12)
    H_marg = H[r, r] - H[r, m] @ np.linalg.solve(H[m, m], H[m, r])  # eq. 28
    g_marg = g[r] - H[r, m] @ np.linalg.solve(H[m, m], g[m])
    Hp, gp = dense_system(priors, values, kept)
    np.testing.assert_allclose(Hp, H_marg, atol=1e-9 * np.abs(H_marg).max())
    np.testing.assert_allclose(gp, g_marg, atol=1e-9 * np.abs(g_marg).max())


def test_sequential_marginalization_absorbs_the_old_prior():
    """Marginalizing V0 then L2 (the second step sees the first prior) equals doing both at once."""
    rng = np.random.default_rng(1)
    keys, values, factors = problem(rng)
    first = marginalize([f for f in factors if V(0) in _keys(f)], values, [V(0)])
    rest = [f for f in factors if V(0) not in _keys(f)] + first
    second = marginalize([f for f in rest if L(2) in _keys(f)], values, [L(2)])
    final = [f for f in rest if L(2) not in _keys(f)] + second
    joint = [f for f in factors if not {V(0), L(2)} & set(f.keys())]
    joint += marginalize([f for f in factors if {V(0), L(2)} & set(f.keys())], values, [V(0), L(2)])
    kept = [V(1), L(3)]
    np.testing.assert_allclose(dense_system(final, values, kept)[0], dense_system(joint, values, kept)[0],
                               atol=1e-8)


def test_unconstrained_variable_is_reported():
    values = gtsam.Values()
    values.insert(R(0), gtsam.Rot3())
    values.insert(V(0), np.zeros(3))
    f = linear_factor([V(0)], [np.array([[1.0, 0, 0], [0, 1.0, 0]])], np.zeros(2))  # rank 2 of 3
    with pytest.raises(DegenerateProblemError, match="singular"):
        marginalize([f], values, [V(0)])


@pytest.mark.parametrize("rows", [np.r_[0:6, 15:30, 36:51, 60:90], np.r_[40:70, 0:9, 90:93],
                                  np.arange(0, 60, 2), np.zeros(0, np.int64)])
def test_square_gather_and_scatter_by_runs_equal_fancy_indexing(rows):
    """``take_square`` / ``put_square`` (slices over contiguous runs, or fancy indexing past 8
    cuts) read and write exactly ``H[np.ix_(rows, rows)]``, runs in any order included."""
    rng = np.random.default_rng(1)
    H = rng.standard_normal((93, 93))
    np.testing.assert_array_equal(take_square(H, rows), H[np.ix_(rows, rows)])
    B = rng.standard_normal((len(rows), len(rows)))
    got, want = H.copy(), H.copy()
    put_square(got, rows, B)
    want[np.ix_(rows, rows)] = B
    np.testing.assert_array_equal(got, want)
