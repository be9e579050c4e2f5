"""Exact truncated-Taylor arithmetic over GF(p) used to evaluate Lie-derivative gradients at a point.

An element is ``sum_S c_S s^S`` over subsets ``S`` of ``d`` nilpotent flow parameters (``s_i**2 = 0``),
whose coefficients ``c_S = (value, gradient)`` are dual numbers in the ``n`` state directions
(first order only).  Stored as an ``int64`` array of shape ``(2**d, n + 1)``: column 0 the value,
columns 1..n the gradient with respect to the initial state.

Sympy expressions are compiled once into a straight-line program (:func:`compile_exprs`) and then run
on jets.  Supported: rational constants, ``+``, ``*``, integer and half-integer powers, and
``sin``/``cos`` of a single state variable (evaluated at points where both are rational, i.e. on the
circle ``c**2 + s**2 = 1`` over GF(p)).  Anything else is rejected at compile time.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from math import factorial

import numpy as np
import sympy as sp
from sympy.ntheory import sqrt_mod

from vinkit.observability.rank import P, inv_mod, to_mod


class NonGenericPointError(ArithmeticError):
    """The random point hit a pole (zero denominator) or a non-square radicand: draw another one."""


class UnsupportedExpressionError(ValueError):
    """An expression uses an operation the exact evaluator cannot handle."""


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

    def sqrt(self, x):
        p = self.p
        a0 = x if isinstance(x, int) else int(x[0, 0, 0])
        root = sqrt_mod(a0 % p, p) if a0 % p else None
        if root is None:
            raise NonGenericPointError("radicand is not a nonzero square")
        if isinstance(x, int):
            return int(root)
        # sqrt(a0 + e) = r * sum_k binom(1/2, k) (e/a0)^k
        e = x.copy()
        e[:, 0, 0] = 0
        t = self.mul(e, inv_mod(a0, p))
        coeffs = [to_mod(_binom_half(k), p) for k in range(self._order() + 1)]
        return self.mul(self._series(t, coeffs), int(root))

    def sincos(self, x, c0: int, s0: int, theta0: int):
        """``(sin x, cos x)`` for the jet of a state angle with value ``theta0``, ``cos/sin = c0/s0``."""
        p = self.p
        e = x.copy()
        e[:, 0, 0] = (e[:, 0, 0] - theta0) % p
        order = self._order() + 1
        sin_e = self._series(e, [_trig_coeff(k, True) for k in range(order)])
        cos_e = self._series(e, [_trig_coeff(k, False) for k in range(order)])
        s = self.add(self.mul(sin_e, c0), self.mul(cos_e, s0))
        c = self.add(self.mul(cos_e, c0), self.mul(sin_e, (-s0) % p))
        return s, c


def _binom_half(k: int) -> sp.Rational:
    return sp.binomial(sp.Rational(1, 2), k)


def _trig_coeff(k: int, sine: bool) -> int:
    """Taylor coefficient of ``x**k`` in ``sin x`` (``sine``) or ``cos x``, as an element of GF(p)."""
    if (k % 2 == 1) != sine:
        return 0
    sign = -1 if (k // 2) % 2 else 1
    return to_mod(sp.Rational(sign, factorial(k)))


@dataclass(frozen=True)
class Program:
    """A straight-line program computing a list of expressions from the state variables."""

    instructions: tuple  # (op, args) in evaluation order; registers are instruction indices
    outputs: tuple[int, ...]
    n_vars: int


def compile_exprs(exprs: list[sp.Expr], variables: list[sp.Symbol], where: list[str]) -> Program:
    """Compile ``exprs`` (over ``variables``) into a :class:`Program`; ``where`` names each expr."""
    index = {v: i for i, v in enumerate(variables)}
    instructions: list[tuple] = []
    memo: dict[sp.Expr, int] = {}

    def emit(ins: tuple) -> int:
        instructions.append(ins)
        return len(instructions) - 1

    def visit(e: sp.Expr, label: str) -> int:
        if e in memo:
            return memo[e]
        if e.is_Symbol:
            if e not in index:
                raise UnsupportedExpressionError(f"{label}: unknown symbol {e}")
            reg = emit(("var", index[e]))
        elif e.is_Rational:
            reg = emit(("const", to_mod(sp.Rational(e))))
        elif e.is_Add:
            reg = emit(("add", tuple(visit(a, label) for a in e.args)))
        elif e.is_Mul:
            reg = emit(("mul", tuple(visit(a, label) for a in e.args)))
        elif e.is_Pow:
            base, ex = e.args
            if ex.is_Integer:
                reg = emit(("pow", visit(base, label), int(ex)))
            elif ex.is_Rational and ex.q == 2:
                root = emit(("sqrt", visit(base, label)))
                reg = emit(("pow", root, int(ex.p)))
            else:
                raise UnsupportedExpressionError(f"{label}: only integer and half-integer powers are supported, got {e}")
        elif isinstance(e, sp.sin | sp.cos):
            arg = e.args[0]
            if arg not in index:
                raise UnsupportedExpressionError(f"{label}: sin/cos need a single state variable as argument, got {e}")
            reg = emit(("sin" if isinstance(e, sp.sin) else "cos", index[arg]))
        else:
            raise UnsupportedExpressionError(f"{label}: unsupported operation {type(e).__name__} in {e}")
        memo[e] = reg
        return reg

    outputs = tuple(visit(sp.sympify(e), label) for e, label in zip(exprs, where, strict=True))
    return Program(tuple(instructions), outputs, len(variables))


def trig_variables(program: Program) -> set[int]:
    """Indices of the variables that appear inside ``sin``/``cos``."""
    return {ins[1] for ins in program.instructions if ins[0] in ("sin", "cos")}


@dataclass
class Point:
    """A random point of GF(p)^n plus the (cos, sin) values of the angle variables."""

    values: np.ndarray  # (n,) int64
    trig: dict[int, tuple[int, int]]  # var index -> (cos, sin), c**2 + s**2 = 1


def random_point(n: int, angles: set[int], rng: np.random.Generator, p: int = P) -> Point:
    """Uniform point of GF(p)^n; each angle gets a uniform rational point of the circle."""
    values = rng.integers(1, p, size=n, dtype=np.int64)
    trig = {}
    for k in angles:
        while True:
            t = int(rng.integers(0, p))
            den = (1 + t * t) % p
            if den:
                break
        iden = inv_mod(den, p)
        trig[k] = ((1 - t * t) % p * iden % p, 2 * t % p * iden % p)
    return Point(values, trig)


def run(program: Program, alg: Algebra, inputs: list, point: Point) -> list:
    """Evaluate ``program`` on jets ``inputs`` (one per variable); returns the output jets/ints."""
    regs: list = []
    sincos_cache: dict[int, tuple] = {}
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
        elif op == "sqrt":
            val = alg.sqrt(regs[ins[1]])
        else:  # sin / cos
            k = ins[1]
            if k not in sincos_cache:
                c0, s0 = point.trig[k]
                sincos_cache[k] = alg.sincos(inputs[k], c0, s0, int(point.values[k]))
            val = sincos_cache[k][0 if op == "sin" else 1]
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
