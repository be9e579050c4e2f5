"""Lie derivatives along field sequences: symbolic (sympy) and exact gradients at a point (GF(p)).

Notation of the FnT paper (Sec. 2.3.2): ``L^0 h = h`` and
``L^{k+1}_{i_1..i_k i_{k+1}} h = grad(L^k_{i_1..i_k} h) . f_{i_{k+1}}`` — the first index is applied
first.  A sequence is a tuple of field indices ``(i_1, ..., i_k)`` into the list of fields
``[f_0, f_1, ...]``.

The numeric evaluator never builds the (huge) symbolic Lie derivatives: ``L_sigma h(x0)`` is the
coefficient of ``s_1 ... s_k`` in ``h(y_1)`` with ``y_k = x0 + s_k f_{i_k}(x0)`` and
``y_j = y_{j+1} + s_j f_{i_j}(y_{j+1})`` (nested first-order flows, ``s_j**2 = 0``), and its
gradient rides along as a dual part.  Sequences share their tails, so the flows are evaluated once per
node of a suffix tree.  Elementary functions (exp, sin, atan2, ...) are atoms whose jets are composed
with the jets of their arguments (:mod:`vinkit.observability._elementary`): the flows stay in the
original state space and every gradient is with respect to the original state.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import sympy as sp

from vinkit.observability import _jet
from vinkit.observability._elementary import Atoms

Seq = tuple[int, ...]


def lie_derivative(h: sp.Expr, fields: Sequence[Sequence[sp.Expr]], state: Sequence[sp.Symbol],
                   sequence: Iterable[int]) -> sp.Expr:
    """Symbolic ``L_{i_1..i_k} h`` (FnT Sec. 2.3.2): differentiate along ``fields[i_1]`` first."""
    expr = sp.sympify(h)
    for i in sequence:
        f = fields[i]
        expr = sum((sp.diff(expr, x) * fx for x, fx in zip(state, f, strict=True)), sp.Integer(0))
    return expr


def sequences(n_fields: Iterable[int], order: int) -> list[Seq]:
    """All sequences of exactly ``order`` indices drawn from ``n_fields`` (an iterable of indices)."""
    idx = list(n_fields)
    out: list[Seq] = [()]
    for _ in range(order):
        out = [s + (i,) for s in out for i in idx]
    return out


class LieEvaluator:
    """Exact values and gradients of ``L_sigma h`` at points of GF(p)^n for compiled fields/outputs.

    ``extra`` names further expressions that will be evaluated at the same points (observable-mode
    checks, :meth:`compile`): the elementary functions of all of them share one table of atoms
    (:class:`vinkit.observability._elementary.Atoms`).  The modulus ``p`` defaults to
    :func:`vinkit.observability._jet.prime_for` the atoms (``P`` unless a constant root needs another).
    """

    def __init__(self, state: Sequence[sp.Symbol], fields: Sequence[Sequence[sp.Expr]],
                 outputs: Sequence[sp.Expr], field_names: Sequence[str], output_names: Sequence[str],
                 p: int | None = None, extra: Mapping[str, sp.Expr] | None = None):
        self.state = list(state)
        self.n = len(self.state)
        extra = extra or {}
        self.atoms = Atoms([c for f in fields for c in f] + list(outputs) + list(extra.values()), self.state,
                           [f"{name}[{x}]" for name in field_names for x in self.state] + list(output_names)
                           + [f"check {name}" for name in extra])
        self.p = _jet.prime_for(self.atoms) if p is None else p
        self.fields = [self.compile(list(f), [f"{name}[{x}]" for x in self.state])
                       for f, name in zip(fields, field_names, strict=True)]
        self.outputs = self.compile(list(outputs), list(output_names))
        self._radicands = {k: self.compile([a.args[0]], [a.label])
                           for k, a in enumerate(self.atoms.atoms) if a.kind == "root"}

    def compile(self, exprs: Sequence[sp.Expr], where: Sequence[str]) -> _jet.Program:
        """A program for ``exprs`` (the evaluator's fields, outputs or ``extra``) over the state."""
        return _jet.compile_exprs(list(exprs), self.state, list(where), self.atoms, self.p)

    def random_point(self, rng: np.random.Generator) -> _jet.Point:
        """A uniform random point with the values of the atoms there (angles on the rational circle)."""
        return _jet.random_point(self.n, self.atoms, self._radicands, rng, self.p)

    def field_values(self, point: _jet.Point, i: int) -> np.ndarray:
        """``f_i(x0)`` as an ``(n,)`` array over GF(p)."""
        alg = _jet.Algebra(0, self.n, self.p)
        vals = _jet.run(self.fields[i], alg, _jet.state_jets(alg, point), point)
        return np.array([v if isinstance(v, int) else int(v[0, 0, 0]) for v in vals], dtype=np.int64)

    def gradients(self, point: _jet.Point, wanted: Iterable[Seq]) -> dict[Seq, np.ndarray]:
        """For each wanted sequence ``sigma``: an ``(n_outputs, n)`` array of ``grad L_sigma h_j(x0)``.

        Raises :class:`_jet.NonGenericPointError` when the point is a pole of some expression.
        """
        wanted = set(wanted)
        needed = {s[k:] for s in wanted for k in range(len(s) + 1)}
        result: dict[Seq, np.ndarray] = {}
        alg0 = _jet.Algebra(0, self.n, self.p)
        self._visit([()], _jet.state_jets(alg0, point), 0, point, wanted, needed, result)
        return result

    def _visit(self, tails: list[Seq], Y: list[np.ndarray], d: int, point, wanted, needed, result) -> None:
        """Process one batch of suffix-tree nodes (all of depth ``d``) and recurse on their children."""
        alg = _jet.Algebra(d, self.n, self.p)
        idx = [b for b, t in enumerate(tails) if t in wanted]
        if idx:
            outs = _jet.run(self.outputs, alg, [y[idx] for y in Y], point)
            outs = [_jet.as_jet(alg, o, len(idx))[:, -1, 1:] for o in outs]  # top coefficient
            for k, b in enumerate(idx):
                result[tails[b]] = np.stack([o[k] for o in outs])
        child_tails: list[Seq] = []
        child_Y: list[list[np.ndarray]] = []
        for i, prog in enumerate(self.fields):
            parents = [b for b, t in enumerate(tails) if (i,) + t in needed]
            if not parents:
                continue
            Yp = [y[parents] for y in Y]
            F = _jet.run(prog, alg, Yp, point)
            # the new flow parameter takes the top bit: y_new = y + s_new * f_i(y)
            child_Y.append([np.concatenate([y, _jet.as_jet(alg, f, len(parents))], axis=1)
                            for y, f in zip(Yp, F, strict=True)])
            child_tails += [(i,) + tails[b] for b in parents]
        if not child_tails:
            return
        Yc = [np.concatenate([c[k] for c in child_Y]) for k in range(self.n)]
        node_bytes = 2 ** (d + 1) * (self.n + 1) * self.n * 8
        chunk = max(1, _BATCH_BYTES // node_bytes)
        for start in range(0, len(child_tails), chunk):
            sl = slice(start, start + chunk)
            self._visit(child_tails[sl], [y[sl] for y in Yc], d + 1, point, wanted, needed, result)


_BATCH_BYTES = 64 * 2**20
"""Memory for one batch of jets (all state variables): bounds peak memory on deep trees."""
