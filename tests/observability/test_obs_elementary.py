"""Elementary functions in the exact engine (issue 17): jets and ranks against plain sympy, the
bearing-only unicycle with atan2, the CLI, unsupported and dependent functions, unlucky points."""

from __future__ import annotations

import json
from fractions import Fraction

import mpmath
import numpy as np
import pytest
import sympy as sp

from vinkit.cli.main import main
from vinkit.errors import VinkitError
from vinkit.observability import analyze, from_sympy, lie_derivative
from vinkit.observability._elementary import ACCEPTED
from vinkit.observability.lie import LieEvaluator, sequences
from vinkit.observability.rank import P, to_mod
from vinkit.observability.symmetry import _draw

x, y, z, th = sp.symbols("x y z theta", real=True)
u, w, v, om = sp.symbols("u w v omega", real=True)


def _no_delta(e: sp.Expr) -> sp.Expr:
    """sympy's derivative of sign (2 DiracDelta, or left unevaluated) is zero away from the kink."""
    return e.replace(lambda a: isinstance(a, sp.DiracDelta) or isinstance(a, sp.Derivative) and isinstance(a.expr, sp.sign),
                     lambda a: sp.Integer(0))


def _reference_rank(system, order: int, points: int = 2) -> int:
    """Plain sympy: symbolic Lie derivatives up to ``order`` along the drift and the input fields,
    their Jacobian, its rank at random rational points of (0, 1)^n (exact substitution, then 60
    digits and singular values: entries are values of transcendental functions)."""
    fields = [system.f0] + [system.input_field(q) for q in system.known_inputs]
    rows = [[_no_delta(sp.diff(lie_derivative(h, fields, system.state, s), q)) for q in system.state]
            for k in range(order + 1) for s in sequences(range(len(fields)), k) for h in system.outputs]
    rng = np.random.default_rng(1)
    best = 0
    with mpmath.workdps(60):
        for _ in range(points):
            pt = {q: sp.Rational(int(rng.integers(5, 95)), 100) for q in system.state}
            M = mpmath.matrix([[mpmath.mpf(sp.N(e.xreplace(pt), 60)) for e in row] for row in rows])
            sv = mpmath.svd_r(M, compute_uv=False)
            best = max(best, sum(1 for s in sv if s > mpmath.mpf(10) ** -40 * max(sv)))
    return best


SYSTEMS = {
    # y - exp(x) is constant along both fields: rank 2 of 3
    "exp": ([x, y, z], {x: u, y: sp.exp(x) * u, z: w}, [y - sp.exp(x), z], 2),
    "log": ([x, y], {x: x * u, y: u}, [sp.log(x) - y], 1),
    "tanh": ([x, y], {x: u, y: (1 - sp.tanh(x) ** 2) * u}, [y - sp.tanh(x)], 1),
    "atan": ([x, y], {x: (1 + x**2) * u, y: u}, [sp.atan(x) - y], 1),
    "Abs": ([x, y], {x: u, y: u}, [sp.Abs(x - y)], 1),  # translation along (1, 1)
    "Abs-observable": ([x, y], {x: u, y: w * x}, [sp.Abs(x) + y], 2),
    "atan2+exp": ([x, y, z], {x: u, y: w, z: x * u}, [sp.atan2(y, x), sp.exp(z) * (x**2 + y**2)], 3),
    "mixed": ([x, y, z], {x: sp.exp(z) * u, y: sp.atan(x) * w, z: u + y * w},
              [sp.log(1 + x**2) + sp.tanh(y), sp.Abs(z) * sp.atan2(x, y)], 3),
}


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_rank_equals_plain_sympy_reference(name):
    state, dyn, outputs, expected = SYSTEMS[name]
    system = from_sympy(state, dyn, outputs, known_inputs=[u, w], name=name)
    res = analyze(system)
    assert res.rank == res.steps[-1].rank == _reference_rank(system, len(state) - 1) == expected


def _first_integral(name: str):
    """``h = y - F(x)`` with ``dx/dt = u``, ``dy/dt = F'(x) u`` (sympy's derivative): ``h`` is constant
    along the only field, so the rank is 1 exactly when the engine's derivatives of ``F`` (its jets,
    to the order the gradients need) agree with sympy's."""
    f = ACCEPTED[name]
    inside = (x + 2) / (x + 3) if name not in ("acosh", "asec", "acsc", "acoth") else (x + 3) / (x + 2)
    F = f(inside, x) if name == "atan2" else x * f(x - 2) if name == "sign" else f(inside)
    return from_sympy([x, y], {x: u, y: _no_delta(sp.diff(F, x)) * u}, [y - F], known_inputs=[u], name=name)


@pytest.mark.parametrize("name", sorted(n for n in ACCEPTED if n not in ("pi", "E")))
def test_every_accepted_function_differentiates_like_sympy(name):
    system = _first_integral(name)
    res = analyze(system, max_order=3)
    assert res.rank == 1 == _reference_rank(system, 1, points=1)


def _mod_value(expr: sp.Expr, ev: LieEvaluator, point) -> int:
    """A sympy expression at the evaluator's point: rewritten over its atoms, then evaluated mod p
    node by node (rational arithmetic only)."""
    values = dict(zip(ev.state, map(int, point.values), strict=True))
    for a, vals in zip(ev.atoms.atoms, point.atoms, strict=True):
        values.update(zip(a.symbols, vals, strict=True))
    memo: dict[sp.Expr, int] = {}

    def at(e: sp.Expr) -> int:
        if e not in memo:
            if e.is_Symbol:
                memo[e] = values[e] % P
            elif e.is_Rational:
                memo[e] = to_mod(Fraction(int(e.p), int(e.q)))
            elif e.is_Add:
                memo[e] = sum(at(t) for t in e.args) % P
            elif e.is_Mul:
                memo[e] = int(np.prod([at(t) for t in e.args], dtype=object)) % P
            else:  # integer power
                memo[e] = pow(at(e.base), int(e.exp), P)
        return memo[e]

    return at(ev.atoms.translate(_no_delta(expr)))


def test_jets_of_elementary_functions_equal_symbolic_lie_derivatives_to_order_3():
    # every atom kind, nested (exp of atan2, log of a root, sine of a log), up to order-3 sequences
    state = [x, y, th]
    fields = [[sp.exp(sp.atan2(y, x)), sp.tanh(th), 1], [sp.log(1 + sp.sqrt(x)), sp.sin(sp.log(y)), x * y]]
    outputs = [sp.atan(x * th) + sp.Abs(y) * sp.cos(2 * th), sp.exp(x / 2) * sp.asin(y / (1 + y**2))]
    ev = LieEvaluator(state, fields, outputs, ["f0", "f1"], ["h1", "h2"])
    assert {a.kind for a in ev.atoms.atoms} == {"exp", "angle", "log", "atan2", "root"}
    seqs = [s for k in range(4) for s in sequences(range(2), k)]
    point, grads = _draw(ev, np.random.default_rng(5), lambda pt: ev.gradients(pt, seqs))
    for s in [(), (0,), (1,), (0, 1), (1, 1), (0, 1, 0)]:
        for j, h in enumerate(outputs):
            L = lie_derivative(h, fields, state, s)
            assert [int(g) for g in grads[s][j]] == [_mod_value(sp.diff(L, q), ev, point) for q in state], (s, j)


def test_bearing_only_unicycle_rotation_about_the_landmark():
    # Known answer, by hand: the body-frame bearing h = atan2(y, x) - theta of a landmark at the
    # origin, with known speed v and turn rate omega.  Rotating the plane about the landmark by a,
    # (x, y, theta) -> (R_a (x, y), theta + a), maps trajectories to trajectories
    # (d/dt R_a p = v (cos(theta + a), sin(theta + a))) and leaves h unchanged, so w = [-y, x, 1] is
    # a symmetry; range and relative heading are observable from the bearing history, so it is the
    # only one (rank 2).  Scaling (x, y) keeps h too but changes the travelled distance: with
    # unknown speed the symmetries span [-y, x, 1] and [x, y, 0].
    dyn = {x: v * sp.cos(th), y: v * sp.sin(th), th: om}
    system = from_sympy([x, y, th], dyn, {"bearing": sp.atan2(y, x) - th}, known_inputs=[v, om])
    res = analyze(system, checks={"range": sp.sqrt(x**2 + y**2), "heading": th,
                                  "relative": sp.atan2(y, x) - th, "x": x})
    assert res.rank == 2 == _reference_rank(system, 2)
    assert len(res.symmetries) == 1
    w1 = res.symmetries[0]
    assert all(sp.expand(w1[i] * r[j] - w1[j] * r[i]) == 0
               for r in [[-y, x, 1]] for i in range(3) for j in range(3))
    assert res.checks == {"range": True, "heading": False, "relative": True, "x": False}
    unknown = analyze(from_sympy([x, y, th], dyn, {"bearing": sp.atan2(y, x) - th}, known_inputs=[om],
                                 unknown_inputs=[v]), max_order=4)
    assert unknown.symmetry_dim == 2 and len(unknown.symmetries) == 2
    for wk in unknown.symmetries:
        assert sp.Matrix([[-y, x, 1], [x, y, 0], wk]).det().expand() == 0


BEARING_YAML = """\
name: bearing
state: [x, y, theta]
inputs: {known: [v, omega]}
dynamics: {x: "v*cos(theta)", y: "v*sin(theta)", theta: omega}
outputs: {bearing: "atan2(y, x) - theta", glow: "exp(-(x^2 + y^2))"}
checks: {range: "log(x^2 + y^2)", heading: "tanh(theta)"}
"""


def test_cli_yaml_and_check_with_elementary_functions(tmp_path, capsys):
    path = tmp_path / "bearing.yaml"
    path.write_text(BEARING_YAML)
    assert main(["observability", str(path), "--check", "atan(y/x) - theta", "--check", "Abs(x)", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["rank"] == 2 and out["state_dim"] == 3 and out["observable"] is False
    assert out["checks"] == {"range": True, "heading": False, "atan(y/x) - theta": True, "Abs(x)": False}
    assert len(out["symmetries"]) == 1
    assert sp.Matrix([[-y, x, 1], [sp.sympify(c, {"x": x, "y": y}) for c in out["symmetries"][0]]]).rank() == 1


def test_help_lists_the_accepted_functions(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["observability", "--help"])
    assert stop.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "may use: exp, log, ln, sqrt" in text and "atan2" in text and "Abs" in text and "tanh" in text


def test_unsupported_function_exits_2_naming_it(tmp_path, capsys):
    assert main(["observability", "unicycle-gps", "--check", "floor(x)"]) == 2
    err = capsys.readouterr().err
    assert "--check 'floor(x)': unsupported function floor" in err and "accepted: exp, log" in err
    path = tmp_path / "pw.yaml"
    path.write_text(BEARING_YAML.replace('theta: omega}', 'theta: "Piecewise((omega, x > 0), (0, True))"}'))
    assert main(["observability", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}:4: dynamics.theta: unsupported function Piecewise" in err and "atan2" in err


def test_dependent_functions_are_rejected():
    # atan(x) + atan(1/x) = pi/2 on x > 0: independent values would be off the graph
    system = from_sympy([x, y], {x: u, y: w}, [sp.atan(x) * y, sp.atan(1 / x)], known_inputs=[u, w])
    with pytest.raises(VinkitError, match=r"atan2\(x, 1\), atan2\(1, x\) are functionally dependent"):
        analyze(system)
    # asin and acos share one atom (acos = pi/2 - asin) and are accepted together
    both = from_sympy([x, y], {x: u, y: w}, [sp.asin(x) * y + sp.acos(x)], known_inputs=[u, w])
    assert analyze(both).rank == 2


def test_unlucky_first_point_is_retried(monkeypatch):
    # a real pole: h = x + 1/(x - c) with c the first value the seed draws for x
    c = int(np.random.default_rng(0).integers(1, P, size=2)[0])
    system = from_sympy([x, y], {x: y, y: u}, [x + 1 / (x - c)], known_inputs=[u])
    drawn = []
    real = LieEvaluator.random_point

    def spy(self, rng):
        point = real(self, rng)
        drawn.append(int(point.values[0]))
        return point

    monkeypatch.setattr(LieEvaluator, "random_point", spy)
    res = analyze(system, points=1, seed=0)
    assert drawn[0] == c and len(drawn) >= 2 and drawn[1] != c
    assert res.observable and res.rank == 2


def test_undefined_everywhere_gives_up_with_a_clear_error():
    # x^p - x vanishes at every point of GF(p) (Fermat), so 1/(x^p - x) has a pole everywhere
    system = from_sympy([x], {x: u}, [1 / (x**P - x)], known_inputs=[u])
    with pytest.raises(VinkitError, match=r"no regular random point in 5 tries \(last one: division by zero\)"):
        analyze(system)


def test_rational_constant_under_a_root_gets_a_prime_with_that_root():
    # sqrt(3) (from cos(pi/6)) has no square root modulo P: the next prime that has one is used
    assert pow(3, (P - 1) // 2, P) == P - 1
    system = from_sympy([x, y], {x: u, y: sp.cos(sp.pi / 6) * u}, [y - sp.sqrt(3) * x / 2], known_inputs=[u])
    assert analyze(system).rank == 1
