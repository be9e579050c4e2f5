"""Exact truncated-Taylor arithmetic over GF(p) used to evaluate Lie-derivative gradients at a point.

An element is ``sum_S c_S s^S`` over subsets ``S`` of ``d`` nilpotent flow parameters (``s_i**2 = 0``),
whose coefficients ``c_S = (value, gradient)`` are dual numbers in the ``n`` state directions
(first order only).  Stored as an ``int64`` array of shape ``(2**d, n + 1)``: column 0 the value,
columns 1..n the gradient with respect to the initial state.

Sympy expressions are rewritten as rational functions of the state and the atoms of
:mod:`vinkit.observability._elementary` (exp, sin/cos, log, atan2, roots, pi), compiled once into a
straight-line program (:func:`compile_exprs`) and then run on jets.  An atom's jet is its Taylor
series around its value at the point, composed with the jet of its argument: with ``e`` the part of
the argument that vanishes at the point, ``exp(a0 + e) = u0 exp(e)``,
``log(a0 + e) = u0 + log(1 + e/a0)``, ``(a0 + e)^(1/q) = u0 (1 + e/a0)^(1/q)``, sine and cosine by
the addition theorem, and ``atan2(y, x) = u0 + atan((x0 y - y0 x)/(x0 x + y0 y))``; the series stop
at the nilpotency order.  The values ``u0`` are part of the random :class:`Point`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from math import factorial

import numpy as np
import sympy as sp
from sympy.ntheory import nthroot_mod

from vinkit.observability._elementary import Atoms, UnsupportedExpressionError
from vinkit.observability.rank import P, inv_mod, to_mod


class NonGenericPointError(ArithmeticError):
    """The random point hit a pole (zero denominator) or a radicand without a root: draw another one."""


@cache
def _subset_tables(d: int) -> tuple[np.ndarray, np.ndarray]:
    """``S ^ T`` and the mask ``T ⊆ S`` for all pairs of subsets of ``{0..d-1}`` (as bit masks)."""
    S = np.arange(2**d)[:, None]
    T = np.arange(2**d)[None, :]
    return S ^ T, (S & T) == T


class Algebra:
    """Batches of jets with ``d`` nilpotent flow parameters and ``n`` gradient directions over GF(p).

    A jet batch is an ``int64`` array ``(B, 2**d, n + 1)``; plain ints are constants.  The
    coefficient at the empty set (value and gradient at ``x0``) is the same for every jet of a batch,
    because all of them are one function evaluated on flows that start at ``x0``.
    """

    def __init__(self, d: int, n: int, p: int = P):
        self.d, self.n, self.p = d, n, p
        self.size = 2**d
        self.xor, self.subset = _subset_tables(d)

    def add(self, x, y):
        if isinstance(x, int) and isinstance(y, int):
            return (x + y) % self.p
        if isinstance(x, int):
            x, y = y, x
        if isinstance(y, int):
            out = x.copy()
            out[:, 0, 0] = (out[:, 0, 0] + y) % self.p
            return out
        return (x + y) % self.p

    def mul(self, x, y):
        p = self.p
        if isinstance(x, int) and isinstance(y, int):
            return x * y % p
        if isinstance(x, int):
            x, y = y, x
        if isinstance(y, int):
            return x * y % p
        if self.d == 0:
            prod = np.empty(np.broadcast_shapes(x.shape, y.shape), dtype=np.int64)
            prod[..., 0] = x[..., 0] * y[..., 0] % p
            prod[..., 1:] = (x[..., :1] * y[..., 1:] % p + x[..., 1:] * y[..., :1] % p) % p
            return prod
        # (x y)_S = sum_{T ⊆ S} x_{S\T} y_T: a matrix M(x)[S, T] = x_{S^T} (T ⊆ S) times y.  For the
        # dual parts: value M(x0) y0, gradient M(x0) y_grad + M(y0) x_grad.  Entries are below
        # p < 2**23, so the float64 (BLAS) sums of 2**d <= 128 products stay exact below 2**53.
        out = np.matmul(self._conv(x[..., 0]), y.astype(np.float64)).astype(np.int64)
        out[..., 1:] += np.matmul(self._conv(y[..., 0]), x[..., 1:].astype(np.float64)).astype(np.int64)
        return out % p

    def _conv(self, v: np.ndarray) -> np.ndarray:
        """Batch of subset-convolution matrices ``M(v)[S, T] = v[S ^ T]`` if ``T ⊆ S`` else 0."""
        return np.where(self.subset, v[:, self.xor], 0).astype(np.float64)

    def _series(self, x: np.ndarray, coeffs: list[int]) -> np.ndarray:
        """``sum_k coeffs[k] * x**k`` for a jet ``x`` with zero value part (so ``x**(d+2) = 0``)."""
        out: int | np.ndarray = 0
        power: int | np.ndarray = 1
        for k, c in enumerate(coeffs):
            if k:
                power = self.mul(power, x)
            if c:
                out = self.add(out, self.mul(power, c))
        return out

    def _order(self) -> int:
        return self.d + 1  # nilpotent degree bound including the eps direction

    def inv(self, x):
        p = self.p
        if isinstance(x, int):
            if x % p == 0:
                raise NonGenericPointError("division by zero")
            return inv_mod(x, p)
        a0 = int(x[0, 0, 0])
        if a0 == 0:
            raise NonGenericPointError("division by zero")
        ia = inv_mod(a0, p)
        # 1/(a0 + e) = (1/a0) * sum_k (-e/a0)^k with e = everything but the value a0
        e = x.copy()
        e[:, 0, 0] = 0
        t = self.mul(e, (-ia) % p)
        return self.mul(self._series(t, [1] * (self._order() + 1)), ia)

    def pow(self, x, k: int):
        if k < 0:
            return self.pow(self.inv(x), -k)
        result = 1
        base = x
        while k:
            if k & 1:
                result = self.mul(result, base)
            k >>= 1
            if k:
                base = self.mul(base, base)
        return result

    def _offset(self, x: np.ndarray) -> np.ndarray:
        """The part of a jet that vanishes at the point (its value set to zero)."""
        e = x.copy()
        e[:, 0, 0] = 0
        return e

    def _coeffs(self, kind: str, q: int = 1) -> list[int]:
        return _series_coeffs(kind, self._order() + 1, q, self.p)

    def elementary(self, kind: str, args: list, base: tuple[int, ...], order: int):
        """The jet of an atom (:mod:`vinkit.observability._elementary`) from the jets of its
        arguments and its value(s) ``base`` at the point; plain ints give the value."""
        if kind == "atan2":
            return self.atan2(args[0], args[1], base[0])
        if kind == "const" or isinstance(args[0], int):
            return base if kind == "angle" else base[0]
        x, p = args[0], self.p
        if kind == "angle":
            return self.sincos(x, *base)
        if kind == "exp":
            return self.mul(self._series(self._offset(x), self._coeffs("exp")), base[0])
        a0 = int(x[0, 0, 0])
        if a0 == 0:
            raise NonGenericPointError(f"{kind} of zero")
        t = self.mul(self._offset(x), inv_mod(a0, p))
        if kind == "log":
            return self.add(self._series(t, self._coeffs("log")), base[0])
        return self.mul(self._series(t, self._coeffs("root", order)), base[0])  # root

    def atan2(self, y, x, a0: int):
        """``atan2(y, x)`` with value ``a0`` at the point: ``a0 + atan((x0 y - y0 x)/(x0 x + y0 y))``."""
        p = self.p
        if isinstance(x, int) and isinstance(y, int):
            return a0
        x0 = x if isinstance(x, int) else int(x[0, 0, 0])
        y0 = y if isinstance(y, int) else int(y[0, 0, 0])
        if (x0 * x0 + y0 * y0) % p == 0:
            raise NonGenericPointError("atan2 at x^2 + y^2 = 0")
        num = self.add(self.mul(y, x0), self.mul(x, (-y0) % p))  # zero at the point
        t = self.mul(num, self.inv(self.add(self.mul(x, x0), self.mul(y, y0))))
        return self.add(self._series(t, self._coeffs("atan")), a0)

    def sincos(self, x, c0: int, s0: int):
        """``(cos x, sin x)`` for a jet whose value has cosine ``c0`` and sine ``s0``."""
        p = self.p
        e = self._offset(x)
        sin_e = self._series(e, self._coeffs("sin"))
        cos_e = self._series(e, self._coeffs("cos"))
        s = self.add(self.mul(sin_e, c0), self.mul(cos_e, s0))
        c = self.add(self.mul(cos_e, c0), self.mul(sin_e, (-s0) % p))
        return c, s


@cache
def _series_coeffs(kind: str, length: int, q: int, p: int) -> list[int]:
    """Taylor coefficients of ``x**0 .. x**(length-1)`` over GF(p): ``exp``, ``sin``, ``cos``,
    ``log`` (of ``1 + x``), ``atan``, ``root`` (``(1 + x)**(1/q)``)."""
    def coeff(k: int) -> sp.Rational:
        if kind == "exp":
            return sp.Rational(1, factorial(k))
        if kind in ("sin", "cos"):
            if (k % 2 == 1) != (kind == "sin"):
                return sp.Integer(0)
            return sp.Rational(-1 if (k // 2) % 2 else 1, factorial(k))
        if kind == "log":
            return sp.Rational((-1) ** (k + 1), k) if k else sp.Integer(0)
        if kind == "atan":
            return sp.Rational((-1) ** (k // 2), k) if k % 2 else sp.Integer(0)
        return sp.binomial(sp.Rational(1, q), k)

    return [to_mod(coeff(k), p) for k in range(length)]


@dataclass(frozen=True)
class Program:
    """A straight-line program computing a list of expressions from the state variables."""

    instructions: tuple  # (op, args) in evaluation order; registers are instruction indices
    outputs: tuple[int, ...]
    n_vars: int


def compile_exprs(exprs: list[sp.Expr], variables: list[sp.Symbol], where: list[str], atoms: Atoms,
                  p: int = P) -> Program:
    """Compile ``exprs`` (over ``variables``) into a :class:`Program`; ``where`` names each expr.

    ``atoms`` rewrites them as rational functions of the variables and its atoms (it must have been
    built from these expressions or from a superset of their atoms); constants are taken mod ``p``.
    """
    index = {v: i for i, v in enumerate(variables)}
    instructions: list[tuple] = []
    memo: dict[sp.Expr, int] = {}
    atom_regs: dict[int, int] = {}

    def emit(ins: tuple) -> int:
        instructions.append(ins)
        return len(instructions) - 1

    def atom(k: int, label: str) -> int:
        if k not in atom_regs:
            a = atoms.atoms[k]
            atom_regs[k] = emit(("atom", k, a.kind, tuple(visit(x, label) for x in a.args), a.order))
        return atom_regs[k]

    def visit(e: sp.Expr, label: str) -> int:
        if e in memo:
            return memo[e]
        if e.is_Symbol:
            owner = atoms.owner(e)
            if owner is not None:
                k, part = owner
                reg = atom(k, label)
                if atoms.atoms[k].kind == "angle":
                    reg = emit(("part", reg, part))
            elif e in index:
                reg = emit(("var", index[e]))
            else:
                raise UnsupportedExpressionError(f"{label}: unknown symbol {e}")
        elif e.is_Rational:
            reg = emit(("const", to_mod(sp.Rational(e), p)))
        elif e.is_Add:
            reg = emit(("add", tuple(visit(a, label) for a in e.args)))
        elif e.is_Mul:
            reg = emit(("mul", tuple(visit(a, label) for a in e.args)))
        elif e.is_Pow and e.exp.is_Integer:
            reg = emit(("pow", visit(e.base, label), int(e.exp)))
        else:  # not produced by Atoms.translate
            raise UnsupportedExpressionError(f"{label}: unsupported operation {type(e).__name__} in {e}")
        memo[e] = reg
        return reg

    def translate(e: sp.Expr, label: str) -> sp.Expr:
        try:
            return atoms.translate(e)
        except UnsupportedExpressionError as exc:
            raise UnsupportedExpressionError(f"{label}: {exc}") from None

    outputs = tuple(visit(translate(e, label), label) for e, label in zip(exprs, where, strict=True))
    return Program(tuple(instructions), outputs, len(variables))


def prime_for(atoms: Atoms) -> int:
    """The largest prime ``p <= P`` in which every rational constant under a root (``sqrt(3)``, from
    ``cos(pi/6)`` say) has a root: the exact engine needs that algebraic number in GF(p).  ``P``
    itself when there is none (a prime is found within a few hundred below ``P``)."""
    constants = [(sp.Rational(a.args[0]), a.order) for a in atoms.atoms
                 if a.kind == "root" and a.args[0].is_Rational]
    p = P
    while any(nthroot_mod(to_mod(c, p), q, p) is None for c, q in constants):
        p = sp.prevprime(p)
    return p


@dataclass
class Point:
    """A random point of GF(p)^n plus the value of every atom there (``(cos, sin)`` for angles)."""

    values: np.ndarray  # (n,) int64
    atoms: list[tuple[int, ...]]


def random_point(n: int, atoms: Atoms, radicands: dict[int, Program], rng: np.random.Generator,
                 p: int = P) -> Point:
    """Uniform point of GF(p)^n with its atom values (see :mod:`vinkit.observability._elementary`).

    Free atoms get uniform values (angles a uniform rational point of the circle); a root takes a
    q-th root of its radicand (``radicands[k]`` computes it), and where there is none the whole point
    is drawn again, up to ``32 * prod(q)`` times (each root exists with probability about ``1/q``).
    """
    alg = Algebra(0, 0, p)
    tries = 32 * math.prod(a.order for a in atoms.atoms if a.kind == "root")
    for _ in range(tries):
        point = Point(rng.integers(1, p, size=n, dtype=np.int64), [])
        for k, a in enumerate(atoms.atoms):
            if a.kind == "root":
                try:
                    value = run(radicands[k], alg, [int(v) for v in point.values], point)[0] % p
                except NonGenericPointError:
                    break
                root = nthroot_mod(value, a.order, p) if value else None
                if root is None:
                    break
                point.atoms.append((int(root),))
            elif a.kind == "angle":
                t = int(rng.integers(0, p))
                den = (1 + t * t) % p
                if not den:
                    break
                iden = inv_mod(den, p)
                point.atoms.append(((1 - t * t) % p * iden % p, 2 * t % p * iden % p))
            else:
                point.atoms.append((int(rng.integers(1 if a.kind == "exp" else 0, p)),))
        else:
            return point
    raise NonGenericPointError(f"{a.label} has no value modulo p at {tries} random points")


def run(program: Program, alg: Algebra, inputs: list, point: Point) -> list:
    """Evaluate ``program`` on jets ``inputs`` (one per variable); returns the output jets/ints."""
    regs: list = []
    for ins in program.instructions:
        op = ins[0]
        if op == "var":
            val = inputs[ins[1]]
        elif op == "const":
            val = ins[1]
        elif op == "add":
            val = regs[ins[1][0]]
            for r in ins[1][1:]:
                val = alg.add(val, regs[r])
        elif op == "mul":
            val = regs[ins[1][0]]
            for r in ins[1][1:]:
                val = alg.mul(val, regs[r])
        elif op == "pow":
            val = alg.pow(regs[ins[1]], ins[2])
        elif op == "atom":
            _, k, kind, args, order = ins
            val = alg.elementary(kind, [regs[r] for r in args], point.atoms[k], order)
        else:  # part: cos or sin of an angle
            val = regs[ins[1]][ins[2]]
        regs.append(val)
    return [regs[r] for r in program.outputs]


def state_jets(alg: Algebra, point: Point) -> list[np.ndarray]:
    """The state variables as a batch of one jet: value ``x0_i``, gradient ``e_i``, no flow part."""
    jets = []
    for i, v in enumerate(point.values):
        x = np.zeros((1, alg.size, alg.n + 1), dtype=np.int64)
        x[0, 0, 0] = int(v)
        x[0, 0, i + 1] = 1
        jets.append(x)
    return jets


def as_jet(alg: Algebra, value, batch: int) -> np.ndarray:
    """An output that may be a plain int (a constant expression) as a batch of jets."""
    if isinstance(value, int):
        x = np.zeros((batch, alg.size, alg.n + 1), dtype=np.int64)
        x[:, 0, 0] = value
        return x
    return np.broadcast_to(value, (batch,) + value.shape[1:])
