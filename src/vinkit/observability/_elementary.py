"""Elementary functions in the exact engine: every expression becomes rational in the state and a
few *atoms* (auxiliary Pfaffian states) whose Taylor jets are known.

Why this way.  The rank engine (:mod:`vinkit.observability._jet`) is exact and fast because it
only adds, multiplies and divides over GF(p).  Any elementary function ``u = f(g(x))`` whose
derivative is rational in ``u`` and ``g`` (a Pfaffian function) can join it: ``du = R(u, g) dg``
fixes every Taylor coefficient of ``u`` at a point from its value there, so ``u`` rides along the
jets like a state of the auxiliary-state extension ``dx/dt = f(x)``, ``du/dt = R(u, g) dg/dt``,
without enlarging the state: the jet of ``u`` is computed from the jet of its argument, its gradient
is the chain rule ``du/dx`` and every rank and symmetry stays one of the *original* state.  The
value of a transcendental atom at the point is a free random element of GF(p): on the graph
``u = f(g(x))`` the atom is algebraically independent of ``x`` and of the other atoms (checked, see
below), so a uniform ``(x0, u0)`` is a uniform point of the extended space and the Schwartz–Zippel
argument of :mod:`vinkit.observability.rank` holds with the atoms counted as variables.  A
floating-point fallback would have needed a tolerance; it was not needed for any function below.

Atoms (``a`` is the argument; the value at a point in brackets):

======== ============================== ======================= ===============================
kind     stands for                     derivative              value at a random point
======== ============================== ======================= ===============================
exp      ``exp(a)``                     ``u da``                free, nonzero
angle    ``(cos a, sin a)``             ``(-s da, c da)``       free point of ``c^2 + s^2 = 1``
log      ``log(a)``                     ``da / a``              free
atan2    ``atan2(y, x)``                ``(x dy - y dx)/r^2``   free
root     ``a^(1/q)``                    ``u da / (q a)``        a q-th root of ``a`` mod p
const    ``pi``                         0                       free
======== ============================== ======================= ===============================

Every accepted function (:data:`ACCEPTED`) is rewritten in terms of these (exactly, on the stated
branch): ``tan = sin/cos`` (and cot, sec, csc), hyperbolic functions through ``exp``, inverse
hyperbolic ones through ``log`` and ``sqrt``, ``atan(g) = atan2(g, 1)``,
``asin(g) = atan2(g, sqrt(1 - g^2))``, ``acos = pi/2 - asin``, ``acot(g) = atan(1/g)``, ``asec``,
``acsc`` through ``acos``, ``asin``, ``x^a`` with a non-rational exponent as ``exp(a log x)``,
``E = exp(1)``.  ``Abs(g)`` and ``sign(g)`` are analytic away from ``g = 0`` and are taken on the
branch ``g > 0`` (``Abs(g) = g``, ``sign(g) = 1``), as are ``log(x y) = log x + log y``,
``sqrt(x^2) = x`` and ``atan2(k y, k x) = atan2(y, x)`` (so ``atan(y/x) = atan2(y, x)``, on
``x > 0``): the rank is a generic property of an open region, and on a region where some
``g < 0`` it is that of the system with ``-g`` there.

Consistency of the atoms.  The values of all atoms at a point must lie on the graph, so related
functions share atoms: ``exp(c m)`` for the rational multiples ``c`` of a monomial ``m`` (over the
state and inner atoms) are integer powers of one atom ``exp(m / L)`` (``L`` the lcm of the
denominators), sines and cosines of ``c m`` are polynomials in one angle atom, powers ``b^(k/q)`` of
one base are powers of ``b^(1/L)``, and ``exp(c log b) = b^c``, ``cos/sin(k atan2(y, x))`` are
algebraic.  Radicands are split into their irreducible factors
(``sqrt(1 - x^2) = sqrt(-1) sqrt(x - 1) sqrt(x + 1)``), whose roots are independent, so any choice of
the roots mod p is a conjugate of the true one; a rational constant under a root is an algebraic
number that the prime is chosen for (:func:`vinkit.observability._jet.prime_for`).  Log-like atoms
(log, atan2) whose gradients have a linear relation with constant coefficients (``atan(x)`` and
``atan(1/x)``: a combination of them is constant) are rejected before the analysis with a message
naming them (:meth:`Atoms.logarithmic`), since independent values would be off the graph.
Constants (``pi``, ``log 2``, ``exp(1)``) are independent indeterminates; a sine or cosine of a
rational multiple of ``pi`` that sympy leaves unevaluated is rejected.  Not detected: relations that
sympy's factoring cannot see because it treats ``exp(2 x)`` and ``exp(x)`` as unrelated generators,
and functional relations with the other atoms (``atan(tan(x)) = x``): keep such compositions out of
a system.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp


class UnsupportedExpressionError(ValueError):
    """An expression uses an operation the exact evaluator cannot handle."""


ACCEPTED: dict[str, object] = {
    "exp": sp.exp, "log": sp.log, "ln": sp.log, "sqrt": sp.sqrt, "cbrt": sp.cbrt,
    "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "cot": sp.cot, "sec": sp.sec, "csc": sp.csc,
    "asin": sp.asin, "acos": sp.acos, "atan": sp.atan, "acot": sp.acot, "asec": sp.asec,
    "acsc": sp.acsc, "atan2": sp.atan2,
    "sinh": sp.sinh, "cosh": sp.cosh, "tanh": sp.tanh, "coth": sp.coth, "sech": sp.sech,
    "csch": sp.csch, "asinh": sp.asinh, "acosh": sp.acosh, "atanh": sp.atanh, "acoth": sp.acoth,
    "asech": sp.asech, "acsch": sp.acsch, "Abs": sp.Abs, "abs": sp.Abs, "sign": sp.sign,
    "pi": sp.pi, "E": sp.E,
}
"""Names an expression may use (YAML specs, ``--check``): sympy functions and constants."""

ACCEPTED_TEXT = (", ".join(n for n in ACCEPTED if n not in ("pi", "E"))
                 + "; + - * / and ^ (any exponent); numbers and the constants pi, E")
"""The accepted functions as one line, for messages and ``vinkit observability --help``."""

_FUNCTION_CLASSES = tuple({f for f in ACCEPTED.values() if isinstance(f, type)})


class _Atan2(sp.Function):
    """``atan2(y, x)`` kept as written (sympy turns ``atan2(y, 1)`` into ``atan(y)``)."""

    nargs = 2

    def _sympystr(self, printer) -> str:
        return f"atan2({printer._print(self.args[0])}, {printer._print(self.args[1])})"


def _atan2(y: sp.Expr, x: sp.Expr) -> _Atan2:
    """``atan2(y, x)`` with both arguments divided by their common (positive) factors:
    ``atan(y/x) = atan2(y/x, 1) = atan2(y, x)`` on ``x > 0``."""
    ny, dy = sp.fraction(sp.together(y))
    nx, dx = sp.fraction(sp.together(x))
    y, x = ny * dx, nx * dy
    common = sp.gcd(y, x)
    if common.is_Number:
        common = abs(common)
    return _Atan2(sp.cancel(y / common), sp.cancel(x / common))


def check_supported(expr: sp.Expr, label: str) -> None:
    """Raise :class:`UnsupportedExpressionError` naming the first operation of ``expr`` that is not
    an accepted function (:data:`ACCEPTED`), arithmetic, a real number, ``pi`` or ``E``."""
    for node in sp.preorder_traversal(sp.sympify(expr)):
        _check_node(node, label, expr)


def _check_node(node: sp.Basic, label: str, expr: sp.Expr) -> None:
    if node.is_Symbol or node.is_Add or node.is_Mul or node.is_Pow or node in (sp.pi, sp.E):
        return
    if (node.is_Number and node.is_finite and node.is_real) or isinstance(node, _FUNCTION_CLASSES):
        return
    what = f"function {node.func.__name__}" if isinstance(node, sp.Function) else f"term {node}"
    raise UnsupportedExpressionError(f"{label}: unsupported {what} in {expr}; accepted: {ACCEPTED_TEXT}")


def _elementary_free(expr: sp.Expr) -> bool:
    """Only rational numbers, symbols, ``+``, ``*`` and integer powers (nothing to rewrite)."""
    return all(n.is_Symbol or n.is_Rational or n.is_Add or n.is_Mul or (n.is_Pow and n.exp.is_Integer)
               for n in sp.preorder_traversal(expr))


def _terms(arg: sp.Expr) -> list[tuple[sp.Expr, sp.Rational]]:
    """``arg`` as ``sum c_i m_i``: monomials ``m_i`` (``1`` for the constant) with rational ``c_i``."""
    expanded = sp.expand(arg, power_exp=False, power_base=False, log=False)
    out: dict[sp.Expr, sp.Rational] = {}
    for term in sp.Add.make_args(expanded):
        c, m = term.as_coeff_Mul(rational=True)
        out[m] = out.get(m, sp.Integer(0)) + c
    return [(m, c) for m, c in out.items() if c != 0]


def _rotate(a: tuple[sp.Expr, sp.Expr], b: tuple[sp.Expr, sp.Expr]) -> tuple[sp.Expr, sp.Expr]:
    """``(cos, sin)`` of the sum of two angles given by their ``(cos, sin)``."""
    return a[0] * b[0] - a[1] * b[1], a[1] * b[0] + a[0] * b[1]


def _power(cs: tuple[sp.Expr, sp.Expr], k: int) -> tuple[sp.Expr, sp.Expr]:
    """``(cos, sin)`` of ``k`` times the angle ``cs`` (de Moivre, square and multiply)."""
    if k < 0:
        cs, k = (cs[0], -cs[1]), -k
    out: tuple[sp.Expr, sp.Expr] = (sp.Integer(1), sp.Integer(0))
    while k:
        if k & 1:
            out = _rotate(out, cs)
        k >>= 1
        if k:
            cs = _rotate(cs, cs)
    return out


@dataclass(frozen=True)
class Atom:
    """One auxiliary Pfaffian state (see the module docstring's table)."""

    kind: str  # exp, angle, log, atan2, root, const
    label: str  # what it stands for, for messages
    symbols: tuple[sp.Dummy, ...]  # its value, or (cos, sin) for an angle
    args: tuple[sp.Expr, ...]  # arguments over the variables and earlier atoms
    order: int = 1  # root: q of a^(1/q)
    constant: bool = False  # argument free of the variables


class Atoms:
    """The atoms of a set of expressions over ``variables`` and the rewriting into them.

    Built once from every expression that will be evaluated at the same points (fields, outputs,
    checks), because atoms of related functions share values; :meth:`translate` then rewrites any
    of those expressions as a rational function of the variables and the atoms' symbols.
    """

    def __init__(self, exprs: Sequence[sp.Expr], variables: Sequence[sp.Symbol],
                 labels: Sequence[str] | None = None):
        self.variables = list(variables)
        self._frozen = False
        self.atoms: list[Atom] = []
        self._owner: dict[sp.Symbol, tuple[int, int]] = {}
        self._keys: dict[tuple, int] = {}
        self._core_memo: dict[sp.Expr, sp.Expr] = {}
        self._memo: dict[tuple[sp.Expr, bool], sp.Expr] = {}
        self._lcm: dict[tuple[str, sp.Expr], int] = {}
        labels = list(labels) if labels is not None else [str(e) for e in exprs]
        for build in (False, True):  # first the denominators of every power, then the atoms
            for e, label in zip(exprs, labels, strict=True):
                e = sp.sympify(e)
                if not _elementary_free(e):
                    try:
                        self._walk(self._core(e), build)
                    except UnsupportedExpressionError as exc:
                        raise UnsupportedExpressionError(f"{label}: {exc}") from None
        self._frozen = True

    def owner(self, symbol: sp.Symbol) -> tuple[int, int] | None:
        """``(atom index, part)`` of an atom symbol (part 1 is the sine of an angle), else None."""
        return self._owner.get(symbol)

    def translate(self, expr: sp.Expr) -> sp.Expr:
        """``expr`` as a rational function of the variables and the atom symbols."""
        expr = sp.sympify(expr)
        if _elementary_free(expr):
            return expr
        return self._walk(self._core(expr), True)

    # -- rewriting into exp, log, sin, cos, atan2, rational powers, pi --------------------------

    def _core(self, e: sp.Expr) -> sp.Expr:
        if e in self._core_memo:
            return self._core_memo[e]
        out = self._core_uncached(e)
        self._core_memo[e] = out
        return out

    def _core_uncached(self, e: sp.Expr) -> sp.Expr:
        if e.is_Symbol or e.is_Rational or e in (sp.pi, sp.E):
            return e
        if e.is_Float:
            return sp.nsimplify(e, rational=True)
        if isinstance(e, _Atan2):  # produced by a rewrite below
            return _atan2(*[self._core(a) for a in e.args])
        _check_node(e, "expression", e)
        args = [self._core(a) for a in e.args]
        f = e.func
        if e.is_Add or e.is_Mul:
            return f(*args)
        if e.is_Pow:
            base, ex = args
            if ex.is_Rational and not ex.is_Integer:  # (b^k)^r = b^(k r), exp(a)^r = exp(r a)
                if base.is_Pow:
                    return self._core(base.base ** (base.exp * ex))
                if isinstance(base, sp.exp):
                    return self._core(sp.exp(base.args[0] * ex))
            return base**ex
        g = args[0]
        if f is sp.exp:
            factor, rest = sp.Integer(1), sp.Integer(0)
            for m, c in _terms(g):  # exp(c log b) = b^c
                if isinstance(m, sp.log):
                    factor *= self._core(m.args[0] ** c)
                else:
                    rest += c * m
            return factor * sp.exp(rest)
        if f in (sp.sin, sp.cos):
            return self._core_trig(f, g)
        if f is sp.log:
            return self._log(g)
        if f is sp.atan2:
            return _atan2(*args)
        rewrites = {
            sp.tan: lambda: sp.sin(g) / sp.cos(g), sp.cot: lambda: sp.cos(g) / sp.sin(g),
            sp.sec: lambda: 1 / sp.cos(g), sp.csc: lambda: 1 / sp.sin(g),
            sp.atan: lambda: _Atan2(g, sp.Integer(1)), sp.acot: lambda: _Atan2(1 / g, sp.Integer(1)),
            sp.asin: lambda: _Atan2(g, sp.sqrt(1 - g**2)), sp.acos: lambda: sp.pi / 2 - sp.asin(g),
            sp.asec: lambda: sp.acos(1 / g), sp.acsc: lambda: sp.asin(1 / g),
            sp.Abs: lambda: g, sp.sign: lambda: sp.Integer(1),
        }
        if f in rewrites:
            return self._core(rewrites[f]())
        if f in (sp.sinh, sp.cosh, sp.tanh, sp.coth, sp.sech, sp.csch):
            return self._core(f(g).rewrite(sp.exp))
        return self._core(f(g).rewrite(sp.log))  # inverse hyperbolic (check_supported passed)

    def _log(self, g: sp.Expr) -> sp.Expr:
        """``log`` of a product as a sum of logs (``log x^k = k log x``, ``log exp(a) = a``); a
        negative constant factor stays with the first factor (``log(-2 x) = log 2 + log(-x)``)."""
        c, factors = g.as_coeff_mul(rational=True)
        if not factors:
            if c <= 0:
                raise UnsupportedExpressionError(f"log({g}): the logarithm of a number <= 0 is not real")
            return sum((k * sp.log(q) for q, k in sp.factorrat(c).items()), sp.Integer(0))  # log 6 = log 2 + log 3
        out = self._log(abs(c)) if abs(c) != 1 else sp.Integer(0)
        for i, fac in enumerate(factors):
            if i == 0 and c < 0:
                out += sp.log(-fac)
            elif isinstance(fac, sp.exp):
                out += fac.args[0]
            elif fac.is_Pow:
                out += fac.exp * self._log(fac.base)
            else:
                out += sp.log(fac)
        return out

    def _core_trig(self, f, g: sp.Expr) -> sp.Expr:
        """``sin``/``cos`` with the integer multiples of ``atan2`` atoms in ``g`` made algebraic."""
        inverse = [(m, c) for m, c in _terms(g) if isinstance(m, _Atan2)]
        if not inverse:
            return f(g)
        rest = g
        cs: tuple[sp.Expr, sp.Expr] = (sp.Integer(1), sp.Integer(0))
        for m, c in inverse:
            if not c.is_Integer:
                raise UnsupportedExpressionError(
                    f"{f.__name__}({g}): a non-integer multiple of an inverse trigonometric function "
                    "inside sin/cos is not supported")
            y, x = m.args
            r = sp.sqrt(x**2 + y**2)
            cs = _rotate(cs, _power((x / r, y / r), int(c)))
            rest -= c * m
        cs = _rotate(cs, (sp.cos(rest), sp.sin(rest)))
        return self._core(cs[1] if f is sp.sin else cs[0])

    # -- atoms ----------------------------------------------------------------------------------

    def _walk(self, e: sp.Expr, build: bool) -> sp.Expr:
        """Translate a core expression (``build``) or only record the power denominators."""
        key = (e, build)
        if key not in self._memo:
            self._memo[key] = self._walk_uncached(e, build)
        return self._memo[key]

    def _walk_uncached(self, e: sp.Expr, build: bool) -> sp.Expr:
        if e.is_Symbol:
            if e not in self.variables and e not in self._owner:
                raise UnsupportedExpressionError(f"unknown symbol {e}")
            return e
        if e.is_Rational:
            return e
        if e is sp.pi:
            return self._atom("const", "pi", (), build, constant=True)[0]
        if e is sp.E:
            return self._exp([(sp.Integer(1), sp.Integer(1))], build)
        if e.is_Add or e.is_Mul:
            return e.func(*[self._walk(a, build) for a in e.args])
        if e.is_Pow:
            base, ex = e.args
            if ex.is_Integer:
                return self._walk(base, build) ** ex
            if ex.is_Rational:
                return self._root(base, ex, build)
            return self._exp(_terms(ex * self._core(sp.log(base))), build)
        if isinstance(e, sp.exp):
            return self._exp(_terms(e.args[0]), build)
        if isinstance(e, sp.sin | sp.cos):
            c, s = self._angle(_terms(e.args[0]), build)
            return s if isinstance(e, sp.sin) else c
        if isinstance(e, sp.log):
            return self._atom("log", str(e), (e.args[0],), build)[0]
        if isinstance(e, _Atan2):
            return self._atom("atan2", str(e), e.args, build)[0]
        raise UnsupportedExpressionError(f"unsupported operation {type(e).__name__} in {e}")

    def _denominator(self, kind: str, m: sp.Expr, q: int, build: bool) -> int:
        key = (kind, m)
        if not build:
            self._lcm[key] = math.lcm(self._lcm.get(key, 1), q)
        elif key not in self._lcm:
            raise UnsupportedExpressionError(f"{kind} of {m} was not among the expressions the atoms were built from")
        return self._lcm[key]

    def _root(self, base: sp.Expr, ex: sp.Rational, build: bool) -> sp.Expr:
        """``base**ex`` over the roots of the irreducible factors of ``base`` (and of its constant)."""
        num, den = sp.fraction(sp.together(base))
        (cn, fn), (cd, fd) = sp.factor_list(num), sp.factor_list(den)
        if not (cn.is_Rational and cd.is_Rational):  # an irrational content: no splitting
            return self._root_atom(base, ex, build)
        c = sp.Rational(cn, cd)
        factors = fn + [(f, -k) for f, k in fd]
        if not factors:  # a constant: its own atom, after the sign (sympy took out the powers)
            out = self._root_atom(sp.Integer(-1), ex, build) if c < 0 else sp.Integer(1)
            return out if abs(c) == 1 else out * self._root_atom(abs(c), ex, build)
        out = self._walk(self._core(c**ex), build) if c > 0 else self._root(c, ex, build)
        for f, k in factors:
            out *= self._root_atom(f, k * ex, build) if not (k * ex).is_Integer else self._walk(f, build) ** (k * ex)
        return out

    def _root_atom(self, base: sp.Expr, ex: sp.Rational, build: bool) -> sp.Expr:
        L = self._denominator("root", base, int(ex.q), build)
        label = str(sp.Pow(base, sp.Rational(1, L), evaluate=False))
        (u,) = self._atom("root", label, (base,), build, order=L)
        return u ** int(ex * L)

    def _exp(self, terms, build: bool) -> sp.Expr:
        out = sp.Integer(1)
        for m, c in terms:
            L = self._denominator("exp", m, int(c.q), build)
            (u,) = self._atom("exp", f"exp({m / L})", (m / L,), build)
            out *= u ** int(c * L)
        return out

    def _angle(self, terms, build: bool) -> tuple[sp.Expr, sp.Expr]:
        cs: tuple[sp.Expr, sp.Expr] = (sp.Integer(1), sp.Integer(0))
        for m, c in terms:
            if m == sp.pi:
                raise UnsupportedExpressionError(
                    f"sin/cos of {c * m}: an unevaluated rational multiple of pi (an algebraic number) "
                    "is not supported")
            L = self._denominator("angle", m, int(c.q), build)
            atom = self._atom("angle", f"(cos, sin)({m / L})", (m / L,), build)
            cs = _rotate(cs, _power(atom, int(c * L)))
        return cs

    def _atom(self, kind: str, label: str, args: tuple, build: bool, order: int = 1,
              constant: bool | None = None) -> tuple[sp.Expr, ...]:
        """The symbols of the atom ``kind(args)``, created on first use (after its arguments)."""
        walked = tuple(self._walk(a, build) for a in args)
        if not build:
            return (sp.Integer(1), sp.Integer(0)) if kind == "angle" else (sp.Integer(1),)
        key = (kind, args, order)
        if key not in self._keys:
            if self._frozen:
                raise UnsupportedExpressionError(f"{label} was not among the expressions the atoms were built from")
            names = ("cos", "sin") if kind == "angle" else (kind,)
            k = len(self.atoms)
            symbols = tuple(sp.Dummy(f"{n}{k}") for n in names)
            if constant is None:
                constant = not any(a.free_symbols for a in args)
            self.atoms.append(Atom(kind, label, symbols, walked, order, constant))
            for part, s in enumerate(symbols):
                self._owner[s] = (k, part)
            self._keys[key] = k
        return self.atoms[self._keys[key]].symbols

    # -- what the analysis needs besides evaluation ----------------------------------------------

    def extension(self, field: Sequence[sp.Expr]) -> list[sp.Expr]:
        """Components of the auxiliary-state extension of ``field`` (one per variable): the time
        derivatives ``du/dt`` of the atom symbols along it, from the table's derivative rules."""
        rates: dict[sp.Symbol, sp.Expr] = dict(zip(self.variables, (self.translate(c) for c in field), strict=True))
        out: list[sp.Expr] = []

        def along(a: sp.Expr) -> sp.Expr:
            return sum((sp.diff(a, s) * r for s, r in rates.items()), sp.Integer(0))

        for atom in self.atoms:
            u = atom.symbols[0]
            d = [along(a) for a in atom.args]
            if atom.kind == "exp":
                new = [u * d[0]]
            elif atom.kind == "angle":
                c, s = atom.symbols
                new = [-s * d[0], c * d[0]]
            elif atom.kind == "log":
                new = [d[0] / atom.args[0]]
            elif atom.kind == "atan2":
                y, x = atom.args
                new = [(x * d[0] - y * d[1]) / (x**2 + y**2)]
            elif atom.kind == "root":
                new = [u * d[0] / (atom.order * atom.args[0])]
            else:
                new = [sp.Integer(0)]
            rates.update(zip(atom.symbols, new, strict=True))
            out += new
        return out

    def degree_factor(self) -> int:
        """Degree of the variety the atom values are drawn on, per unit of the extended space:
        2 per angle (the circle), ``q`` per root."""
        return math.prod(2 if a.kind == "angle" else a.order for a in self.atoms)

    def logarithmic(self) -> list[int]:
        """The non-constant log-like atoms (log, atan2): algebraically independent iff their
        gradients have no linear relation with constant coefficients (Ostrowski's theorem)."""
        return [k for k, a in enumerate(self.atoms) if a.kind in ("log", "atan2") and not a.constant]
