"""Exact Lie-derivative gradients and modular ranks against symbolic truth; own known-answer systems."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import sympy as sp

from vinkit.observability import analyze, from_sympy, lie_derivative
from vinkit.observability._jet import NonGenericPointError
from vinkit.observability.lie import LieEvaluator, sequences
from vinkit.observability.rank import (
    P,
    QuasiProjector,
    matmul_mod,
    nullspace_mod,
    rank_mod,
    rational_reconstruct,
    to_mod,
)

x, y, th, v = sp.symbols("x y theta v")
STATE = [x, y, th, v]
FIELDS = [[v * sp.cos(th), v * sp.sin(th), 0, 0], [0, 0, 1, 0], [x * y, 1 / (1 + x**2), sp.sqrt(x), y]]
OUTPUTS = [x / (y + th), x**2 + sp.sin(th) * y]


def _mod_value(expr: sp.Expr, point, ev: LieEvaluator) -> int:
    """Exact value of ``expr`` at the evaluator's point: sin/cos/sqrt replaced by their residues."""
    atoms = {a.kind: value for a, value in zip(ev.atoms.atoms, point.atoms, strict=True)}
    c0, s0 = atoms["angle"]  # (cos, sin) of theta
    (root,) = atoms["root"]  # sqrt(x)
    assert root * root % P == point.values[0]
    C, S, R = sp.symbols("C S R")
    e = sp.together(expr.subs({sp.cos(th): C, sp.sin(th): S}))
    e = e.replace(lambda a: a.is_Pow and a.base == x and a.exp.q == 2, lambda a: R ** a.exp.p)
    vals = dict(zip([x, y, th, v], map(int, point.values), strict=True)) | {C: c0, S: s0, R: root}
    num, den = sp.fraction(e)

    def ev(poly):
        total = 0
        for mono, co in sp.Poly(sp.expand(poly), *vals).terms():
            term = to_mod(Fraction(int(sp.Rational(co).p), int(sp.Rational(co).q)))
            for var, k in zip(vals, mono, strict=True):
                term = term * pow(vals[var], k, P) % P
            total = (total + term) % P
        return total

    return ev(num) * pow(ev(den), -1, P) % P


def test_jet_gradients_equal_symbolic_lie_derivatives():
    ev = LieEvaluator(STATE, FIELDS, OUTPUTS, ["f0", "f1", "f2"], ["h1", "h2"])
    rng = np.random.default_rng(3)
    seqs = [s for k in range(3) for s in sequences(range(3), k)]
    for _ in range(50):
        point = ev.random_point(rng)
        try:
            grads = ev.gradients(point, seqs)
            break
        except NonGenericPointError:
            continue
    for s in [(), (0,), (2,), (0, 1), (1, 0), (2, 2), (0, 2)]:
        for j, h in enumerate(OUTPUTS):
            L = lie_derivative(h, FIELDS, STATE, s)
            assert [int(g) for g in grads[s][j]] == [_mod_value(sp.diff(L, z), point, ev) for z in STATE], (s, j)


def test_lie_derivative_order_convention():
    # FnT Sec. 2.3.2: L^2_{a,b} h = grad(L^1_a h) . f_b, the first index first
    f = [[y, 0], [0, x]]
    assert sp.expand(lie_derivative(x * y, f, [x, y], (0, 1))) == sp.expand(sp.diff(y**2, y) * x)


def test_modular_rank_and_nullspace_match_sympy():
    rng = np.random.default_rng(0)
    for rows, cols, r in [(5, 7, 3), (8, 4, 4), (6, 6, 2)]:
        A = rng.integers(-5, 6, (rows, r)) @ rng.integers(-5, 6, (r, cols))
        assert rank_mod(A % P) == sp.Matrix(A).rank()
        N = nullspace_mod(A % P)
        assert N.shape[1] == cols - sp.Matrix(A).rank()
        assert not matmul_mod(A % P, N).any()


def test_quasi_projection_proposition_3():
    # rank [D; E] = rank D + rank(E F) with F a basis orthogonal to the rows of D (FnT eq. 2.11)
    rng = np.random.default_rng(1)
    D = rng.integers(0, P, (4, 9))
    E = rng.integers(-3, 4, (3, 2)) @ rng.integers(-3, 4, (2, 9)) % P
    qp = QuasiProjector(9)
    assert qp.add(D) == [0, 1, 2, 3]
    F = qp.phi
    assert not matmul_mod(D, F).any() and F.shape == (9, 5)
    p_rank = rank_mod(matmul_mod(E, F))
    qp.add(E)
    assert qp.rank == 4 + p_rank == rank_mod(np.vstack([D, E]))


def test_rational_reconstruction():
    for q in (Fraction(1, 2), Fraction(-7, 3), Fraction(0), Fraction(123, 457)):
        assert rational_reconstruct(to_mod(q)) == q
    bound = int((P // 2) ** 0.5)
    for a in np.random.default_rng(0).integers(0, P, 200):
        try:
            q = rational_reconstruct(int(a))
        except ValueError:
            continue
        assert to_mod(q) == a and abs(q.numerator) <= bound and q.denominator <= bound


def _parallel(w, ref) -> bool:
    """``w`` is a nonzero multiple of ``ref`` (all 2x2 minors vanish)."""
    return any(sp.expand(c) != 0 for c in w) and all(
        sp.expand(w[i] * ref[j] - w[j] * ref[i]) == 0 for i in range(len(w)) for j in range(i + 1, len(w)))


def _naive_symbolic_rank(system, order: int) -> int:
    """Reference: sympy rank of the Jacobian of all Lie derivatives up to ``order`` (tiny systems)."""
    fields = [system.f0] + [system.input_field(u) for u in system.known_inputs]
    rows = []
    for k in range(order + 1):
        for s in sequences(range(len(fields)), k):
            for h in system.outputs:
                L = lie_derivative(h, fields, system.state, s)
                rows.append([sp.diff(L, z) for z in system.state])
    return sp.Matrix(rows).rank(simplify=True)


def test_range_only_unicycle_rotation_about_beacon():
    # Own known answer: range to a beacon at the origin is invariant under rotations of the plane
    # about the beacon, which turn the heading too: w = [-y, x, 1]; range and relative bearing observable.
    om = sp.Symbol("omega")
    system = from_sympy([x, y, th], {x: v * sp.cos(th), y: v * sp.sin(th), th: om}, {"r2": x**2 + y**2},
                        known_inputs=[v, om], name="range-only")
    res = analyze(system, checks={"range": sp.sqrt(x**2 + y**2), "rel": x * sp.cos(th) + y * sp.sin(th),
                                  "x": x, "heading": th})
    assert res.rank == 2 == _naive_symbolic_rank(system, 2)
    assert len(res.symmetries) == 1 and _parallel(res.symmetries[0], [-y, x, 1])
    assert res.checks == {"range": True, "rel": True, "x": False, "heading": False}


def test_bearing_only_with_unknown_speed_has_rotation_and_scale():
    # Own known answer: bearing to the origin, known turn rate, unknown speed.  Rotating the plane
    # about the beacon and scaling positions (with the speed) leave the bearing history unchanged, so
    # the projected symmetries span [-y, x, 1] and [x, y, 0]; with known speed the scale disappears.
    om = sp.Symbol("omega")
    bearing = (-x * sp.sin(th) + y * sp.cos(th)) / (x * sp.cos(th) + y * sp.sin(th))
    dyn = {x: v * sp.cos(th), y: v * sp.sin(th), th: om}
    unknown = from_sympy([x, y, th], dyn, {"b": bearing}, known_inputs=[om], unknown_inputs=[v])
    res = analyze(unknown, max_order=4)
    assert res.symmetry_dim == 2 and len(res.symmetries) == 2
    span = sp.Matrix([[-y, x, 1], [x, y, 0]])
    for w in res.symmetries:
        assert sp.simplify(sp.Matrix.vstack(span, sp.Matrix([w])).det()) == 0
    known = analyze(from_sympy([x, y, th], dyn, {"b": bearing}, known_inputs=[v, om]))
    assert known.symmetry_dim == 1 and known.rank == 2
    assert _parallel(known.symmetries[0], [-y, x, 1])
