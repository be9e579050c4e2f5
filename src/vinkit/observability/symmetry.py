"""Observability rank criterion, continuous symmetries and observable modes (FnT Ch. 2, ICRA Sec. III).

:func:`analyze` runs the whole method on a :class:`~vinkit.observability.system.ControlSystem`:

1. *Rank criterion* (Hermann–Krener, FnT Sec. 2.3.2): gradients of the Lie derivatives of every
   output along every usable field, order by order, evaluated exactly at random points of GF(p)^n
   (:mod:`vinkit.observability.rank`).  Each new gradient is quasi-projected (FnT Prop. 3) on the
   null space of the accepted ones, so the working dimension shrinks as the rank grows.  Orders stop
   when the rank stops growing (the filtration of codistributions is then stable) or is full; by
   Remark 1 order ``n - 1`` always suffices.
2. *Unknown inputs* (FnT Sec. 2.5): unknown inputs and their time derivatives join the state
   (eq. 2.16); a Lie derivative of output ``h`` is *usable* up to the order ``k`` for which all Lie
   derivatives of lower order along at least one unknown direction vanish identically.  Each step adds
   the next derivative of the inputs that block at the lowest order — the procedure of FnT
   Sec. 2.6.1–2.6.3 — until the original state is observable or ``max_order`` is reached.  The
   result is then the sufficient condition of Prop. 2.
3. *Continuous symmetries* (Def. 1): the null space of the codistribution, projected on the original
   state.  Closed-form vector fields are found by fitting polynomial fields of low degree to the
   null spaces at several random points (exact linear algebra; constant, then linear, affine and
   quadratic fields), then verified at fresh points.
4. *Observable modes* (Prop. 1–2): ``g(x)`` is observable iff its gradient is orthogonal to all
   symmetries.

Fields, outputs and checks may use elementary functions (exp, log, atan2, Abs, tanh, ...): they are
auxiliary Pfaffian states of the exact engine (:mod:`vinkit.observability._elementary`), so every
rank and symmetry above is one of the original state.  A random point where some expression is
undefined is replaced by another one, :data:`_TRIES` times at most.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np
import sympy as sp

from vinkit.errors import VinkitError
from vinkit.observability import _jet
from vinkit.observability._elementary import UnsupportedExpressionError
from vinkit.observability.lie import LieEvaluator, Seq
from vinkit.observability.rank import (
    P,
    QuasiProjector,
    matmul_mod,
    nullspace_mod,
    rank_mod,
    rational_reconstruct,
    rref_mod,
    schwartz_zippel_bound,
    to_mod,
)
from vinkit.observability.system import ControlSystem

Label = tuple[int, Seq]  # (output index, field sequence)


@dataclass
class Extension:
    """The system with unknown inputs (and measured known inputs) appended to the state (eq. 2.16)."""

    state: list[sp.Symbol]
    n_orig: int
    fields: list[list[sp.Expr]]  # usable (known) directions; fields[0] is the drift f_0^e
    field_names: list[str]
    unknown_dirs: list[tuple[str, int | None, list[sp.Expr] | None]]  # (input, component, field)
    outputs: list[sp.Expr]
    output_names: list[str]


def build_extension(system: ControlSystem, counts: dict[sp.Symbol, int]) -> Extension:
    """Extended system with ``counts[w]`` derivatives ``w, w^(1), ..`` of each unknown input ``w``.

    Known inputs that appear in an output (FnT eq. 2.25: the camera speed contains the angular
    speed) follow the paper's convention: they join the state as measured quantities held constant
    while the output is differentiated, and keep their field ``f_u`` as a usable direction.  This is
    exact for piecewise-constant known inputs; a time-varying input would add ``dh/du du/dt`` terms.
    """
    n = system.n
    measured = [u for u in system.known_inputs if any(u in h.free_symbols for h in system.outputs)]
    chains = {w: [w] + [sp.Symbol(f"{w}^({k})") for k in range(1, counts.get(w, 0))]
              for w in system.unknown_inputs if counts.get(w, 0) > 0}
    extra = measured + [s for chain in chains.values() for s in chain]
    state = list(system.state) + extra
    n_ext = len(state)
    pad = [sp.Integer(0)] * (n_ext - n)

    drift = list(system.f0)
    for u in chains:
        fu = system.input_field(u)
        drift = [a + b * u for a, b in zip(drift, fu, strict=True)]
    tail: list[sp.Expr] = [sp.Integer(0)] * len(measured)
    for chain in chains.values():
        tail += chain[1:] + [sp.Integer(0)]
    fields = [drift + tail]
    names = ["f0"]
    for u in system.known_inputs:
        fields.append(list(system.input_field(u)) + pad)
        names.append(f"f[{u}]")
    unknown_dirs: list[tuple[str, int | None, list[sp.Expr] | None]] = []
    for w in system.unknown_inputs:
        if w in chains:
            unknown_dirs.append((str(chains[w][-1]), state.index(chains[w][-1]), None))
        else:
            unknown_dirs.append((str(w), None, list(system.input_field(w)) + pad))
    outputs = list(system.outputs) + list(measured)
    out_names = list(system.output_names) + [str(u) for u in measured]
    return Extension(state, n, fields, names, unknown_dirs, outputs, out_names)


@dataclass
class _Scan:
    """Codistribution at one point: rank, null-space basis and the independent Lie derivatives."""

    rank: int
    phi: np.ndarray  # (n_ext, n_ext - rank) basis of the symmetries at the point
    independent: list[Label]
    usable: list[int]  # highest usable order per output
    levels: dict[int, int]  # unknown direction -> lowest blocking order
    orders: int  # highest order computed
    tests: int = 0  # probabilistic zero tests made (row independence, blocking directions)


def _scan(ev: LieEvaluator, ext: Extension, point: _jet.Point, cap: int, known_only: bool,
          usable_cap: list[int] | None = None) -> _Scan:
    """Accumulate Lie-derivative gradients order by order at ``point`` (see module docstring)."""
    n_out, m = len(ext.outputs), len(ext.fields)
    usable = list(usable_cap) if usable_cap is not None else [cap] * n_out
    active = [True] * n_out
    levels: dict[int, int] = {}
    dirs = []
    extra = len(ext.fields)  # unknown-input fields are compiled after the usable ones
    for j, (_, comp, _f) in enumerate(ext.unknown_dirs):
        if comp is None:
            dirs.append((j, ev.field_values(point, extra)))
            extra += 1
        else:
            e = np.zeros(ev.n, dtype=np.int64)
            e[comp] = 1
            dirs.append((j, e))
    qp = QuasiProjector(ev.n, ev.p)
    own = [QuasiProjector(ev.n, ev.p) for _ in range(n_out)]  # per-output bases (unknown inputs)
    k_done = tests = 0
    frontier: list[Label] = [(j, ()) for j in range(n_out)]
    for k in range(cap + 1):
        frontier = [(j, s) for j, s in frontier if active[j] and usable[j] >= k]
        if not frontier:
            break
        grads = ev.gradients(point, {s for _, s in frontier})
        k_done = k
        accepted: list[Label] = []
        for j in range(n_out):
            labels = [lab for lab in frontier if lab[0] == j]
            if not labels:
                continue
            rows = np.stack([grads[s][j] for _, s in labels])
            tests += len(rows) * (1 + len(dirs))
            new = qp.add(rows, labels)
            accepted += new if known_only else own[j].add(rows, labels)
            if not rows.any():
                active[j] = False  # every order-k Lie derivative is constant: nothing further
            for dj, dvec in dirs:  # L_w L_sigma h != 0: order k + 1 of h is not usable
                if (matmul_mod(rows, dvec[:, None], ev.p) != 0).any():
                    levels[dj] = min(levels.get(dj, k), k)
                    usable[j] = min(usable[j], k)
        if qp.rank == ev.n:
            break
        # Omega_{k+1} = Omega_k + span d(L_f phi) over a basis phi of Omega_k: only the functions that
        # were independent need differentiating again, the others are combinations of them.  With
        # unknown inputs each output has its own usable order, so each keeps its own basis.
        frontier = [(j, s + (i,)) for j, s in accepted for i in range(m)]
    return _Scan(qp.rank, qp.phi, qp.accepted, [min(u, k_done) for u in usable], levels, k_done, tests)


def _evaluator(ext: Extension, checks: dict[str, sp.Expr]) -> LieEvaluator:
    extra = [f for _, comp, f in ext.unknown_dirs if comp is None]
    try:
        ev = LieEvaluator(ext.state, ext.fields + extra, ext.outputs,
                          ext.field_names + [f"f[{w}]" for w, c, _ in ext.unknown_dirs if c is None],
                          ext.output_names, extra=checks)
    except UnsupportedExpressionError as exc:
        raise VinkitError(str(exc)) from None
    return ev


_TRIES = 5
"""Random points tried for one evaluation before giving up.  A generic point fails (hits a pole)
with probability about ``degree / p`` (below 1e-4), so five failures mean that an expression is
undefined almost everywhere modulo p."""


def _draw(ev: LieEvaluator, rng: np.random.Generator, fn):
    """Run ``fn(point)`` at fresh random points (up to :data:`_TRIES`) until it avoids every pole."""
    reason = ""
    for _ in range(_TRIES):
        try:
            point = ev.random_point(rng)
            return point, fn(point)
        except _jet.NonGenericPointError as exc:
            reason = str(exc)
    raise VinkitError(f"no regular random point in {_TRIES} tries (last one: {reason}): an expression of "
                      "the system is undefined at generic points modulo p")


def _check_independent(ev: LieEvaluator, rng: np.random.Generator) -> None:
    """Reject log-like atoms that are not algebraically independent (:meth:`Atoms.logarithmic`).

    Their gradients are evaluated at ``m // n + 2`` random points; a constant linear relation among
    them at all of these is a relation of the functions (one-sided: independent functions pass
    except with probability about ``degree / p``).
    """
    members = ev.atoms.logarithmic()
    if len(members) < 2:
        return
    prog = ev.compile([ev.atoms.atoms[k].symbols[0] for k in members], [ev.atoms.atoms[k].label for k in members])
    alg = _jet.Algebra(0, ev.n, ev.p)

    def gradients(point):
        outs = _jet.run(prog, alg, _jet.state_jets(alg, point), point)
        return np.stack([_jet.as_jet(alg, o, 1)[0, 0, 1:] for o in outs], axis=1)

    null = nullspace_mod(np.concatenate([_draw(ev, rng, gradients)[1] for _ in range(len(members) // ev.n + 2)]), ev.p)
    if null.shape[1]:
        names = ", ".join(ev.atoms.atoms[members[i]].label for i in np.nonzero(null[:, 0])[0])
        raise VinkitError(f"{names} are functionally dependent (a combination of them with constant "
                          "coefficients is constant); the exact engine needs independent functions: "
                          "write the system with fewer of them")


@dataclass
class Step:
    """One step of the extended criterion (one step only when all inputs are known)."""

    extended_state: list[str]
    fields: list[str]  # names of the usable fields: index i in a sequence means fields[i]
    usable_orders: dict[str, int]
    rank: int
    independent: list[str]
    symmetry_dim: int  # dimension of the symmetries projected on the original state


@dataclass
class ObservabilityResult:
    """What :func:`analyze` found; ``to_dict`` gives the CLI's JSON."""

    name: str
    state: list[str]
    rank: int  # n - number of independent symmetries on the original state
    observable: bool
    symmetries: list[list[sp.Expr]]  # closed-form fields, one expression per state component
    symmetry_dim: int
    closed_form: bool  # the symmetries span the whole symmetry space
    checks: dict[str, bool]
    steps: list[Step]
    failure_probability: float
    seconds: float
    sufficient_only: bool  # unknown inputs: "observable" is proven, "not observable" is not

    @property
    def state_dim(self) -> int:
        return len(self.state)

    def to_dict(self) -> dict:
        """JSON-ready summary (keys ``state_dim``, ``rank``, ``observable``, ``symmetries``, ...)."""
        last = self.steps[-1]
        return {
            "name": self.name,
            "state": self.state,
            "state_dim": self.state_dim,
            "rank": self.rank,
            "observable": self.observable,
            "symmetries": [[str(c) for c in w] for w in self.symmetries],
            "symmetry_dim": self.symmetry_dim,
            "symmetries_closed_form": self.closed_form,
            "checks": self.checks,
            "extended_state_dim": len(last.extended_state),
            "codistribution_rank": last.rank,
            "independent_lie_derivatives": last.independent,
            "fields": last.fields,
            "steps": [{"extended_state_dim": len(s.extended_state), "usable_orders": s.usable_orders,
                       "rank": s.rank, "symmetry_dim": s.symmetry_dim} for s in self.steps],
            "sufficient_condition_only": self.sufficient_only,
            "failure_probability_bound": self.failure_probability,
            "seconds": self.seconds,
        }


def _label_str(ext: Extension, label: Label) -> str:
    j, s = label
    return f"L^{len(s)}_{{{','.join(str(i) for i in s)}}} {ext.output_names[j]}" if s else f"L^0 {ext.output_names[j]}"


def _degree_bound(ev: LieEvaluator, ext: Extension, order: int, rank: int) -> int:
    """Total-degree bound of a maximal minor's numerator (for the Schwartz–Zippel bound).

    With ``h = N/D`` (degrees ``a``, ``b``) and fields over a common denominator ``E`` (numerator
    degree ``c``, ``deg E = e``), ``L^k h`` has numerator degree at most ``a + k (b + c + e)`` over
    ``D^(k+1) E^(2k)``; a gradient row adds ``b + e``.  Elementary functions count through the
    auxiliary-state extension: their atoms are variables, their time derivatives extra field
    components (:meth:`Atoms.extension`), and the bound is multiplied by the degree of the variety
    their values are drawn on (:meth:`Atoms.degree_factor`).
    """
    table = ev.atoms

    def degs(e: sp.Expr) -> tuple[int, int]:
        gens = sorted(e.free_symbols, key=str) or [sp.Dummy()]
        if e.is_polynomial(*gens):  # the common case; together() is slow on large polynomials
            return sp.Poly(e, *gens).total_degree(), 0
        num, den = sp.fraction(sp.together(e))
        return sp.Poly(num, *gens).total_degree(), sp.Poly(den, *gens).total_degree()

    out = [degs(table.translate(h)) for h in ext.outputs]
    a, b = max(d[0] for d in out), max(d[1] for d in out)
    c, dens = 0, set()
    for f in ext.fields + [f for _, comp, f in ext.unknown_dirs if comp is None]:
        for comp in [table.translate(x) for x in f] + table.extension(f):
            num_deg, den_deg = degs(comp)
            c = max(c, num_deg)
            if den_deg:
                dens.add(sp.fraction(sp.together(comp))[1])
    e = sum(degs(d)[0] for d in dens)
    row = a + order * (b + c + e) + b + e
    return max(1, rank) * max(1, row) * table.degree_factor()


_MAX_STEPS = 64
"""Steps of the extended criterion before giving up (each adds input derivatives to the state)."""


def analyze(system: ControlSystem, max_order: int | None = None, checks: dict[str, sp.Expr] | None = None,
            points: int = 3, seed: int = 0, find_fields: bool = True) -> ObservabilityResult:
    """Observability analysis of ``system`` (see the module docstring).

    ``max_order`` caps the Lie-derivative order (default: the system's ``max_order``, else
    ``n - 1`` (Remark 1) with known inputs and 4 with unknown inputs).  ``checks`` maps names to
    functions of the state to test as observable modes (the system's own checks are added).
    ``points`` independent random points make the failure probability ``bound**points``.
    """
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    all_checks = dict(system.checks)
    all_checks.update(checks or {})
    for name, g in all_checks.items():
        extra = sp.sympify(g).free_symbols - set(system.state)
        if extra:
            raise VinkitError(f"check {name}: unknown symbol(s) {', '.join(sorted(map(str, extra)))}")
    has_unknown = bool(system.unknown_inputs)
    cap = max_order if max_order is not None else system.max_order
    counts = {w: 0 for w in system.unknown_inputs}
    steps: list[Step] = []
    decisions = 0
    for _ in range(_MAX_STEPS):
        ext = build_extension(system, counts)
        ev = _evaluator(ext, all_checks)
        if not steps:
            _check_independent(ev, rng)
        order_cap = cap if cap is not None else (4 if has_unknown else max(len(ext.state) - 1, 1))
        best, scans, pts = _scan_points(ev, ext, rng, order_cap, points, known_only=not has_unknown)
        n_o = system.n
        sym_dim = max(rank_mod(s.phi[:n_o], ev.p) for s in scans) if best.phi.shape[1] else 0
        decisions += best.tests
        steps.append(Step([str(s) for s in ext.state], list(ext.field_names), dict(zip(ext.output_names, best.usable, strict=True)),
                          best.rank, [_label_str(ext, lab) for lab in best.independent], sym_dim))
        if not has_unknown or sym_dim == 0 or min(best.usable) >= order_cap:
            break
        blocking = best.levels
        if not blocking:
            break
        low = min(blocking.values())
        for j, lvl in blocking.items():
            if lvl == low:
                counts[system.unknown_inputs[j]] += 1
    bound = schwartz_zippel_bound(_degree_bound(ev, ext, best.orders, best.rank), points, ev.p)
    check_results = {name: _is_observable(ev, ext, best, sp.sympify(g), pts, scans, rng)
                     for name, g in all_checks.items()}
    decisions += len(check_results)
    fields: list[list[sp.Expr]] = []
    if sym_dim and find_fields:
        fields = _symmetry_fields(ev, system, ext, best, scans, pts, sym_dim, rng, points)
        decisions += 1
    return ObservabilityResult(
        name=system.name, state=[str(s) for s in system.state], rank=system.n - sym_dim,
        observable=sym_dim == 0, symmetries=fields, symmetry_dim=sym_dim,
        closed_form=len(fields) == sym_dim, checks=check_results, steps=steps,
        failure_probability=min(1.0, decisions * bound), seconds=time.perf_counter() - t0,
        sufficient_only=has_unknown)


def _scan_points(ev, ext, rng, cap, points, known_only):
    """Scan at ``points`` random points; the usable orders are the minimum over them (one-sided)."""
    scans, pts = [], []
    for _ in range(points):
        pt, sc = _draw(ev, rng, lambda p: _scan(ev, ext, p, cap, known_only))
        scans.append(sc)
        pts.append(pt)
    usable = [min(s.usable[j] for s in scans) for j in range(len(ext.outputs))]
    for i, sc in enumerate(scans):
        if sc.usable != usable:  # another point found an extra blocking direction
            scans[i] = _scan(ev, ext, pts[i], cap, known_only, usable)
    levels: dict[int, int] = {}
    for sc in scans:
        for j, lvl in sc.levels.items():
            levels[j] = min(levels.get(j, lvl), lvl)
    best = max(scans, key=lambda s: s.rank)
    best.levels = levels
    keep = [i for i, s in enumerate(scans) if s.rank == best.rank]
    return best, [scans[i] for i in keep], [pts[i] for i in keep]


def _gradient_at(ev: LieEvaluator, g: sp.Expr, point: _jet.Point, n_orig: int) -> np.ndarray:
    prog = ev.compile([g], ["check"])
    alg = _jet.Algebra(0, ev.n, ev.p)
    val = _jet.as_jet(alg, _jet.run(prog, alg, _jet.state_jets(alg, point), point)[0], 1)
    return val[0, 0, 1 : n_orig + 1]


def _is_observable(ev, ext, best, g, pts, scans, rng) -> bool:
    """Prop. 1/2: ``grad g`` orthogonal to the (projected) symmetries at generic points.

    Uses the scan points; where ``g`` is undefined there (a pole mod p) a fresh point is drawn and
    the null space recomputed from the independent derivatives.
    """
    n_o = ext.n_orig
    for pt, sc in zip(pts, scans, strict=True):
        if not sc.phi.shape[1]:
            continue
        try:
            grad, phi = _gradient_at(ev, g, pt, n_o), sc.phi
        except _jet.NonGenericPointError:
            _, (grad, phi) = _draw(ev, rng, lambda q: (_gradient_at(ev, g, q, n_o), _phi_at(ev, ext, best, q)))
        if (matmul_mod(grad[None, :], phi[:n_o], ev.p) != 0).any():
            return False
    return True


def _annihilator(phi_orig: np.ndarray, p: int = P) -> np.ndarray:
    """Rows spanning the vectors orthogonal to the columns of ``phi_orig``."""
    return nullspace_mod(phi_orig.T % p, p).T


def _phi_at(ev, ext, best: _Scan, point) -> np.ndarray:
    """Null-space basis at a new point from the independent Lie derivatives only."""
    grads = ev.gradients(point, {s for _, s in best.independent})
    qp = QuasiProjector(ev.n, ev.p)
    qp.add(np.stack([grads[s][j] for j, s in best.independent]))
    if qp.rank != best.rank:
        raise _jet.NonGenericPointError("rank drop")
    return qp.phi


def _monomial_sets(support: list[int], n_orig: int):
    """Ansätze tried in turn: constant, linear, affine in all variables, quadratic fields."""
    yield [()]
    yield [(i,) for i in support]
    yield [()] + [(i,) for i in range(n_orig)]
    yield [()] + [(i,) for i in support] + list(itertools.combinations_with_replacement(support, 2))


_MAX_UNKNOWNS = 400
"""Largest polynomial ansatz tried for the symmetry fields (its linear algebra is cubic in this)."""


def _symmetry_fields(ev, system, ext, best, scans, pts, dim, rng, checks: int) -> list[list[sp.Expr]]:
    """Closed-form polynomial symmetry fields spanning the projected null space (or ``[]``).

    The fitted fields are verified at ``checks`` fresh random points.
    """
    n_o, p = system.n, ev.p
    support = sorted({i for sc in scans for i in np.nonzero(sc.phi[:n_o].any(axis=1))[0]})
    pool: list[tuple[_jet.Point, np.ndarray]] = [(pt, sc.phi[:n_o]) for pt, sc in zip(pts, scans, strict=True)]
    for monos in _monomial_sets(support, n_o):
        n_unk = len(support) * len(monos)
        if n_unk > _MAX_UNKNOWNS:
            continue
        per_point = len(support) - dim
        need = -(-n_unk // max(per_point, 1)) + 2
        while len(pool) < need + checks:
            pt, phi = _draw(ev, rng, lambda q: _phi_at(ev, ext, best, q))
            pool.append((pt, phi[:n_o]))
        coeff = _fit(pool[:need], support, monos, p)
        fields = _pick_fields(coeff, support, monos, system, pool[0][0], dim, p)
        if fields and all(_verify(fields, sample, system, p) for sample in pool[need : need + checks]):
            return fields
    return []


def _mono_values(point: _jet.Point, monos, p: int) -> np.ndarray:
    vals = []
    for m in monos:
        v = 1
        for i in m:
            v = v * int(point.values[i]) % p
        vals.append(v)
    return np.array(vals, dtype=np.int64)


def _fit(pool, support, monos, p) -> np.ndarray:
    """Null space of the linear conditions ``ann(x) . w(x) = 0`` on the field coefficients."""
    eqs = []
    for pt, phi in pool:
        ann = _annihilator(phi, p)[:, support]  # rows orthogonal to the symmetries, support part
        mv = _mono_values(pt, monos, p)
        eqs.append((ann[:, :, None] * mv[None, None, :] % p).reshape(len(ann), -1))
    return nullspace_mod(np.concatenate(eqs), p)


def _pick_fields(coeff, support, monos, system, point, dim, p) -> list[list[sp.Expr]]:
    """Turn a coefficient null space into ``dim`` sympy fields independent at ``point``."""
    if coeff.shape[1] < dim:
        return []
    R, _ = rref_mod(coeff.T, p)
    candidates = []
    for row in R:
        try:
            rat = [rational_reconstruct(int(c), p) for c in row]
        except ValueError:
            return []
        w = [sp.Integer(0)] * system.n
        for a, i in enumerate(support):
            w[i] = sum((sp.Rational(rat[a * len(monos) + b].numerator, rat[a * len(monos) + b].denominator)
                        * sp.Mul(*[system.state[k] for k in m]) for b, m in enumerate(monos)), sp.Integer(0))
        candidates.append(w)
    chosen, vecs = [], []
    for w in sorted(candidates, key=lambda w: max(sp.Poly(c, *system.state).total_degree() if c != 0 else 0 for c in w)):
        v = _field_at(w, system, point, p)
        if rank_mod(np.array(vecs + [v]), p) > len(vecs):
            chosen.append(_normalize(w, system.state))
            vecs.append(v)
        if len(chosen) == dim:
            return chosen
    return []


def _field_at(w, system, point, p) -> list[int]:
    subs = {s: int(v) for s, v in zip(system.state, point.values[: system.n], strict=True)}
    return [to_mod(sp.Rational(sp.sympify(c).xreplace(subs)), p) for c in w]


def _normalize(w: list[sp.Expr], state) -> list[sp.Expr]:
    """Scale a field so that its coefficients are coprime integers (sign of the first one kept)."""
    coeffs = [t for c in w if c != 0 for t in sp.Poly(c, *state).coeffs()]
    if not coeffs:
        return w
    den = math.lcm(*[int(sp.Rational(c).q) for c in coeffs])
    num = math.gcd(*[int(sp.Rational(c * den).p) for c in coeffs])
    return [sp.expand(c * den / num) for c in w]


def _verify(fields, sample, system, p) -> bool:
    pt, phi = sample
    ann = _annihilator(phi, p)
    return all(not (matmul_mod(ann, np.array(_field_at(w, system, pt, p))[:, None], p)).any() for w in fields)
