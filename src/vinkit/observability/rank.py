"""Exact generic rank over GF(p): quasi-projection (FnT Prop. 3), null spaces, rational reconstruction.

Why modular arithmetic: the observability codistribution of a 24-state system holds rational functions
far too large for a symbolic rank (the FnT paper, Sec. 2.4, reports 101,734 s in Matlab for Theorem 2).
Its *generic* rank equals the rank of the matrix evaluated at a random point of GF(p)^n except on the
zero set of a nonzero maximal minor.  By the Schwartz–Zippel lemma that happens with probability at
most ``D / p`` for a minor of numerator degree ``D`` (:func:`schwartz_zippel_bound`).  The error is
one-sided: a point can only make the rank too *small*, so the maximum over independent points is used
and the bound is raised to the number of points.  (As usual for modular methods this assumes that
``p`` does not divide every coefficient of the minor; the papers' systems have small rational
coefficients.)  A *full* rank found at any point is certain.

All arrays are ``int64`` with entries in ``[0, P)``.  ``P`` is the largest prime below ``2**23`` so
that the jet arithmetic (:mod:`vinkit.observability._jet`) can run its subset convolutions as exact
float64 matrix products (BLAS); the smaller field is compensated by more random points.  A system
with a rational constant under a root (``sqrt(3)``) uses the next smaller prime in which that root
exists (:func:`vinkit.observability._jet.prime_for`).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

P = 8388593
"""The prime modulus: the largest prime below ``2**23``."""


def inv_mod(a: int, p: int = P) -> int:
    """Inverse of ``a`` modulo ``p`` (``ZeroDivisionError`` when ``a % p == 0``)."""
    a %= p
    if a == 0:
        raise ZeroDivisionError("zero has no inverse modulo p")
    return pow(a, -1, p)


def to_mod(q: Fraction | int, p: int = P) -> int:
    """A rational number as an element of GF(p) (its denominator must be prime to ``p``)."""
    q = Fraction(q)
    return q.numerator % p * inv_mod(q.denominator, p) % p


def rational_reconstruct(a: int, p: int = P) -> Fraction:
    """The fraction ``n/d`` with ``|n|, d <= sqrt(p/2)`` congruent to ``a`` mod ``p`` (Wang's algorithm).

    Raises ``ValueError`` when no such small fraction exists.
    """
    bound = int((p // 2) ** 0.5)
    r0, r1, t0, t1 = p, a % p, 0, 1
    while r1 > bound:
        q = r0 // r1
        r0, r1, t0, t1 = r1, r0 - q * r1, t1, t0 - q * t1
    if t1 == 0 or abs(t1) > bound:
        raise ValueError(f"{a} has no small rational preimage modulo {p}")
    return Fraction(r1, t1) if t1 > 0 else Fraction(-r1, -t1)


def rref_mod(A: np.ndarray, p: int = P) -> tuple[np.ndarray, list[int]]:
    """Reduced row echelon form of ``A`` over GF(p) and its pivot columns."""
    R = np.array(A, dtype=np.int64) % p
    rows, cols = R.shape
    pivots: list[int] = []
    r = 0
    for c in range(cols):
        if r == rows:
            break
        nz = np.nonzero(R[r:, c])[0]
        if nz.size == 0:
            continue
        k = r + int(nz[0])
        if k != r:
            R[[r, k]] = R[[k, r]]
        R[r] = R[r] * inv_mod(int(R[r, c]), p) % p
        factors = R[:, c].copy()
        factors[r] = 0
        R = (R - (factors[:, None] * R[r][None, :]) % p) % p
        pivots.append(c)
        r += 1
    return R[:r], pivots


def rank_mod(A: np.ndarray, p: int = P) -> int:
    """Rank of ``A`` over GF(p)."""
    if A.size == 0:
        return 0
    return len(rref_mod(A, p)[1])


def nullspace_mod(A: np.ndarray, p: int = P) -> np.ndarray:
    """Basis of ``{x : A x = 0}`` over GF(p) as the columns of an ``n x (n - rank)`` array.

    The basis is the canonical one of the reduced echelon form: free variable ``k`` set to one.
    """
    n = A.shape[1]
    R, pivots = rref_mod(A, p) if A.shape[0] else (np.zeros((0, n), np.int64), [])
    free = [k for k in range(n) if k not in set(pivots)]
    N = np.zeros((n, len(free)), dtype=np.int64)
    for col, k in enumerate(free):
        N[k, col] = 1
        for row, c in enumerate(pivots):
            N[c, col] = (-R[row, k]) % p
    return N


class QuasiProjector:
    """Incremental rank of a codistribution by repeated quasi-projection (FnT Prop. 3, eq. 2.11).

    Holds ``Phi`` (``n x n'``): a basis of the vectors orthogonal to the gradients accepted so far.
    A new gradient ``g`` is independent of them iff its quasi-projection ``g @ Phi`` (an ``n'``-vector)
    is nonzero; accepting it replaces ``Phi`` by ``Phi @ N`` with ``N`` a basis of the null space of
    ``g @ Phi`` — the paper's quasi-projection matrix — so every later rank test works in the shrinking
    ``n'``-dimensional space instead of the full state space.
    """

    def __init__(self, n: int, p: int = P):
        self.n = n
        self.p = p
        self.phi = np.eye(n, dtype=np.int64)
        self.accepted: list[int] = []

    @property
    def rank(self) -> int:
        """Number of independent gradients accepted so far."""
        return self.n - self.phi.shape[1]

    def add(self, rows: np.ndarray, labels: list[int] | None = None) -> list[int]:
        """Quasi-project ``rows`` (``m x n``) in order; return the indices of the independent ones."""
        p = self.p
        rows = np.atleast_2d(np.asarray(rows, dtype=np.int64)) % p
        labels = list(range(len(rows))) if labels is None else labels
        V = matmul_mod(rows, self.phi, p)
        new: list[int] = []
        for i in range(len(rows)):
            if self.phi.shape[1] == 0:
                break
            nz = np.nonzero(V[i])[0]
            if nz.size == 0:
                continue
            j = int(nz[0])
            scale = V[i] * inv_mod(int(V[i, j]), p) % p  # v / v_j, pivot entry 1
            V = _eliminate(V, j, scale, p)
            self.phi = _eliminate(self.phi, j, scale, p)
            new.append(labels[i])
        self.accepted.extend(new)
        return new


def _eliminate(M: np.ndarray, j: int, scale: np.ndarray, p: int) -> np.ndarray:
    """``M @ N`` for the null-space basis ``N`` (columns ``e_k - scale_k e_j``, ``k != j``)."""
    keep = np.arange(M.shape[1]) != j
    return (M[:, keep] - (M[:, j : j + 1] * scale[None, keep]) % p) % p


def matmul_mod(A: np.ndarray, B: np.ndarray, p: int = P) -> np.ndarray:
    """``A @ B`` over GF(p): exact float64 products (entries below ``2**23``, 128 terms per chunk)."""
    A, B = np.asarray(A, dtype=np.int64) % p, np.asarray(B, dtype=np.int64) % p
    out = np.zeros((A.shape[0], B.shape[1]), dtype=np.int64)
    for k in range(0, A.shape[1], 128):
        part = np.matmul(A[:, k : k + 128].astype(np.float64), B[k : k + 128].astype(np.float64))
        out = (out + part.astype(np.int64)) % p
    return out


def schwartz_zippel_bound(degree: int, points: int, p: int = P) -> float:
    """Probability that ``points`` independent uniform points all hit the zero set of a nonzero
    polynomial of total degree ``degree`` over GF(p): ``(degree / p) ** points``."""
    return min(1.0, degree / p) ** points
