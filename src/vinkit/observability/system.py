"""System descriptions for the observability analysis, from sympy or from a YAML file.

A system is ``dx/dt = f(x, u)``, ``y = h(x)`` (FnT eq. 2.10) with inputs split into *known* and
*unknown* ones (FnT Sec. 2.5).  The dynamics must be affine in the inputs:
``f = f_0(x) + sum_i f_i(x) u_i``; the fields ``f_0, f_i`` are extracted automatically by
differentiation and anything else is rejected with a message naming the offending field.

YAML layout (every expression is a string parsed by sympy; ``^`` means power)::

    name: unicycle_gps
    description: ...                  # optional
    state: [x, y, theta]
    inputs: {known: [v, omega], unknown: []}
    parameters: {g: 9.81}             # optional known constants, substituted exactly
    definitions: {c: "cos(theta)"}    # optional scalar shorthands, in order; may use earlier ones
    dynamics: {x: "v*c", y: "v*sin(theta)", theta: "omega"}
    outputs: [x, y]                   # or a mapping name -> expression
    checks: {heading: theta}          # optional functions to test for observability
    max_order: 3                      # optional default for the Lie-derivative order

Expressions may use ``+ - * / ^ **`` (any exponent), numbers, ``pi``, ``E`` and the elementary
functions of :data:`vinkit.observability._elementary.ACCEPTED` (``exp``, ``log``, ``sqrt``, the
trigonometric and hyperbolic functions and their inverses, ``atan2``, ``Abs``, ``sign``); anything
else (``floor``, ``Piecewise``, an undefined function) is an error naming it.  They are parsed with
sympy (which evaluates Python), so only load files you trust.  Outputs may depend on
known inputs (e.g. a camera velocity that contains the gyro rate, FnT eq.
2.25); the analysis then treats those inputs as measured states.  They may not depend on unknown
inputs.
"""

from __future__ import annotations

import keyword
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import sympy as sp
from sympy.parsing.sympy_parser import convert_xor, parse_expr, standard_transformations

from vinkit.errors import VinkitError
from vinkit.observability._elementary import ACCEPTED, UnsupportedExpressionError, check_supported

_TRANSFORMS = standard_transformations + (convert_xor,)


@dataclass(frozen=True)
class ControlSystem:
    """A validated control-affine system ``dx/dt = f_0 + sum_i f_i u_i``, ``y = h(x[, u_known])``.

    Build it with :func:`from_sympy`, :func:`from_dict` or :func:`load_system`; the constructor does
    no checking.
    """

    name: str
    state: tuple[sp.Symbol, ...]
    known_inputs: tuple[sp.Symbol, ...]
    unknown_inputs: tuple[sp.Symbol, ...]
    dynamics: tuple[sp.Expr, ...]
    outputs: tuple[sp.Expr, ...]
    output_names: tuple[str, ...]
    description: str = ""
    checks: tuple[tuple[str, sp.Expr], ...] = ()
    max_order: int | None = None
    source: str | None = field(default=None, compare=False)

    @property
    def n(self) -> int:
        """State dimension."""
        return len(self.state)

    @cached_property
    def f0(self) -> tuple[sp.Expr, ...]:
        """Drift ``f_0(x)``: the dynamics with every input set to zero (FnT Sec. 2.3.1)."""
        zero = {u: 0 for u in self.known_inputs + self.unknown_inputs}
        return tuple(sp.expand(e.subs(zero)) for e in self.dynamics)

    def input_field(self, u: sp.Symbol) -> tuple[sp.Expr, ...]:
        """``f_u(x) = d f / d u`` (input-free by construction)."""
        return tuple(sp.expand(sp.diff(e, u)) for e in self.dynamics)

    def fields(self) -> list[tuple[str, tuple[sp.Expr, ...]]]:
        """``[("f0", f_0), ("f[u]", f_u), ...]``: drift, then known and unknown inputs in order.

        Index ``i`` of this list is field ``i`` of a Lie-derivative sequence
        (:func:`vinkit.observability.lie.lie_derivative`), as in FnT eq. 2.10.
        """
        inputs = self.known_inputs + self.unknown_inputs
        return [("f0", self.f0)] + [(f"f[{u}]", self.input_field(u)) for u in inputs]

    def parse(self, text: str, what: str = "expression") -> sp.Expr:
        """Parse a user expression over this system's state (e.g. a ``--check`` argument)."""
        namespace = {str(s): s for s in self.state}
        expr = _parse(text, namespace, what)
        _supported(expr, what)
        extra = expr.free_symbols - set(self.state)
        if extra:
            raise VinkitError(f"{what}: unknown symbol(s) {_names(extra)}; the state is {_names(self.state)}")
        return expr


def _supported(expr: sp.Expr, label: str) -> None:
    try:
        check_supported(expr, label)
    except UnsupportedExpressionError as exc:
        raise VinkitError(str(exc)) from None


def _names(symbols) -> str:
    return ", ".join(sorted(str(s) for s in symbols))


def _parse(text: Any, namespace: dict[str, Any], what: str) -> sp.Expr:
    """Parse ``text`` with only the declared names and a few functions; floats become exact."""
    if isinstance(text, bool) or not isinstance(text, str | int | float):
        raise VinkitError(f"{what}: expected an expression string, got {text!r}")
    if "__" in str(text) or any(word in str(text).split() for word in ("lambda", "import")):
        # parse_expr evaluates Python; keep it to arithmetic on declared names
        raise VinkitError(f"{what}: {text!r} is not an arithmetic expression")
    # Function: other names called like functions parse as undefined ones, rejected by name later
    globals_ = {"__builtins__": {}, "Symbol": sp.Symbol, "Integer": sp.Integer, "Function": sp.Function,
                "Float": sp.Float, "Rational": sp.Rational, **ACCEPTED}
    try:
        expr = parse_expr(str(text), local_dict=dict(namespace), global_dict=globals_,
                          transformations=_TRANSFORMS)
    except Exception as exc:  # sympy raises many types for bad syntax
        raise VinkitError(f"{what}: cannot parse {text!r} ({type(exc).__name__}: {exc})") from None
    if not isinstance(expr, sp.Expr):
        raise VinkitError(f"{what}: {text!r} is not a scalar expression")
    return sp.expand_trig(sp.nsimplify(expr, rational=True))


def _symbols(names: Sequence[Any], what: str) -> tuple[sp.Symbol, ...]:
    out = []
    for i, name in enumerate(names):
        if isinstance(name, sp.Symbol):
            out.append(name)
            continue
        if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name):
            raise VinkitError(f"{what}[{i}]: expected a variable name (identifier), got {name!r}")
        out.append(sp.Symbol(name))
    return tuple(out)


def from_sympy(state: Sequence[sp.Symbol], dynamics: Mapping[sp.Symbol, sp.Expr] | Sequence[sp.Expr],
               outputs: Mapping[str, sp.Expr] | Sequence[sp.Expr], known_inputs: Sequence[sp.Symbol] = (),
               unknown_inputs: Sequence[sp.Symbol] = (), name: str = "system", description: str = "",
               checks: Mapping[str, sp.Expr] | None = None, max_order: int | None = None,
               source: str | None = None) -> ControlSystem:
    """Validate a system given as sympy objects.

    ``dynamics`` maps each state symbol to its time derivative (or lists them in state order);
    ``outputs`` lists the output functions (or maps names to them).  Raises :class:`VinkitError`
    naming the field for unknown symbols, dimension mismatches, outputs that depend on unknown
    inputs and dynamics that are not affine in the inputs.
    """
    where = f"{source}: " if source else ""
    state = tuple(state)
    known, unknown = tuple(known_inputs), tuple(unknown_inputs)
    _check_distinct(state, known, unknown, where)
    if isinstance(dynamics, Mapping):
        missing = [s for s in state if s not in dynamics]
        extra = [k for k in dynamics if k not in state]
        if missing or extra:
            raise VinkitError(f"{where}dynamics: dimension mismatch with the state ({len(state)} variables): "
                              + (f"missing {_names(missing)}" if missing else "")
                              + ("; " if missing and extra else "")
                              + (f"not state variables: {_names(extra)}" if extra else ""))
        dyn = tuple(sp.sympify(dynamics[s]) for s in state)
    else:
        dyn = tuple(sp.sympify(e) for e in dynamics)
        if len(dyn) != len(state):
            raise VinkitError(f"{where}dynamics: dimension mismatch: {len(dyn)} expressions for "
                              f"{len(state)} state variables")
    if isinstance(outputs, Mapping):
        out_names, outs = tuple(str(k) for k in outputs), tuple(sp.sympify(v) for v in outputs.values())
    else:
        outs = tuple(sp.sympify(e) for e in outputs)
        out_names = tuple(f"h{i}" for i in range(len(outs)))
    if not outs:
        raise VinkitError(f"{where}outputs: at least one output is required")
    allowed = set(state) | set(known) | set(unknown)
    for s, e in zip(state, dyn, strict=True):
        _supported(e, f"{where}dynamics.{s}")
        _check_symbols(e, allowed, f"{where}dynamics.{s}", state, known, unknown)
        _check_affine(e, known + unknown, f"{where}dynamics.{s}")
    for i, (nm, e) in enumerate(zip(out_names, outs, strict=True)):
        label = f"{where}outputs[{i}] ({nm})"
        _supported(e, label)
        _check_symbols(e, allowed, label, state, known, unknown)
        bad = e.free_symbols & set(unknown)
        if bad:
            raise VinkitError(f"{label}: an output cannot depend on the unknown input(s) {_names(bad)}")
    check_items = tuple((str(k), sp.sympify(v)) for k, v in (checks or {}).items())
    for nm, e in check_items:
        _supported(e, f"{where}checks.{nm}")
        _check_symbols(e, set(state), f"{where}checks.{nm}", state, (), ())
    if max_order is not None and (not isinstance(max_order, int) or max_order < 0):
        raise VinkitError(f"{where}max_order: expected a non-negative integer, got {max_order!r}")
    return ControlSystem(name, state, known, unknown, dyn, outs, out_names, description, check_items,
                         max_order, source)


def _check_distinct(state, known, unknown, where: str) -> None:
    seen: dict[str, str] = {}
    for group, syms in (("state", state), ("inputs.known", known), ("inputs.unknown", unknown)):
        for s in syms:
            if str(s) in seen:
                raise VinkitError(f"{where}{group}: {s} is declared twice (also in {seen[str(s)]})")
            seen[str(s)] = group
    if not state:
        raise VinkitError(f"{where}state: at least one state variable is required")


def _check_symbols(expr: sp.Expr, allowed: set, label: str, state, known, unknown) -> None:
    extra = expr.free_symbols - allowed
    if extra:
        raise VinkitError(f"{label}: unknown symbol(s) {_names(extra)}; declared state: {_names(state)}"
                          + (f", known inputs: {_names(known)}" if known else "")
                          + (f", unknown inputs: {_names(unknown)}" if unknown else ""))


def _check_affine(expr: sp.Expr, inputs: tuple[sp.Symbol, ...], label: str) -> None:
    """Reject dynamics whose input derivatives still depend on an input (not control-affine)."""
    for u in inputs:
        coeff = sp.diff(expr, u)
        bad = coeff.free_symbols & set(inputs)
        if bad:
            raise VinkitError(f"{label}: not affine in the inputs: d/d{u} = {coeff} still depends on "
                              f"{_names(bad)} (the analysis needs f_0 + sum_i f_i u_i, FnT eq. 2.10)")


def from_dict(data: Any, source: str = "<dict>", lines: Mapping[tuple, int] | None = None) -> ControlSystem:
    """Build a system from the YAML layout above (already loaded); errors name ``source`` and key."""
    lines = lines or {}

    def err(msg: str, *path) -> VinkitError:
        return VinkitError(msg, source, lines.get(tuple(path)))

    if not isinstance(data, Mapping):
        raise err("expected a mapping with keys name, state, inputs, dynamics, outputs")
    allowed_keys = {"name", "description", "state", "inputs", "parameters", "definitions",
                    "dynamics", "outputs", "checks", "max_order"}
    unknown_keys = set(data) - allowed_keys
    if unknown_keys:
        key = sorted(map(str, unknown_keys))[0]
        raise err(f"unknown key {key!r}; expected some of {', '.join(sorted(allowed_keys))}", key)
    for key in ("state", "dynamics", "outputs"):
        if key not in data:
            raise err(f"missing required key {key!r}")
    if not isinstance(data["state"], list):
        raise err("state: expected a list of variable names", "state")
    state = _symbols(data["state"], "state")
    inputs = data.get("inputs") or {}
    if isinstance(inputs, list):
        inputs = {"known": inputs}
    if not isinstance(inputs, Mapping) or set(inputs) - {"known", "unknown"}:
        raise err("inputs: expected {known: [...], unknown: [...]}", "inputs")
    known = _symbols(inputs.get("known") or [], "inputs.known")
    unknown = _symbols(inputs.get("unknown") or [], "inputs.unknown")
    namespace: dict[str, Any] = {str(s): s for s in state + known + unknown}
    for key, section in (("parameters", data.get("parameters")), ("definitions", data.get("definitions")),
                         ("dynamics", data["dynamics"])):
        if section is not None and not isinstance(section, Mapping):
            raise err(f"{key}: expected a mapping name -> value", key)
    for name, value in (data.get("parameters") or {}).items():
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise err(f"parameters.{name}: expected a number, got {value!r}", "parameters", name)
        if str(name) in namespace:
            raise err(f"parameters.{name}: name already declared", "parameters", name)
        namespace[str(name)] = sp.nsimplify(str(value), rational=True)
    for name, text in (data.get("definitions") or {}).items():
        if str(name) in namespace:
            raise err(f"definitions.{name}: name already declared", "definitions", name)
        namespace[str(name)] = _parse(text, namespace, _where(source, lines, "definitions", name))
    dynamics = {}
    for key, text in data["dynamics"].items():
        sym = namespace.get(str(key))
        where = _where(source, lines, "dynamics", key)
        if sym not in state:
            raise VinkitError(f"dynamics.{key}: not a state variable (state: {_names(state)})", source,
                              lines.get(("dynamics", key)))
        dynamics[sym] = _parse(text, namespace, where)
    outputs_raw = data["outputs"]
    if isinstance(outputs_raw, Mapping):
        outputs = {str(k): _parse(v, namespace, _where(source, lines, "outputs", k)) for k, v in outputs_raw.items()}
    elif isinstance(outputs_raw, list):
        outputs = {str(v) if str(v).isidentifier() else f"h{i}": _parse(v, namespace, _where(source, lines, "outputs", i))
                   for i, v in enumerate(outputs_raw)}
        if len(outputs) != len(outputs_raw):
            raise err("outputs: duplicate output", "outputs")
    else:
        raise err("outputs: expected a list of expressions or a mapping name -> expression", "outputs")
    checks_raw = data.get("checks") or {}
    if not isinstance(checks_raw, Mapping):
        raise err("checks: expected a mapping name -> expression", "checks")
    checks = {str(k): _parse(v, namespace, _where(source, lines, "checks", k)) for k, v in checks_raw.items()}
    name = str(data.get("name", Path(source).stem))
    max_order = data.get("max_order")
    if max_order is not None and (isinstance(max_order, bool) or not isinstance(max_order, int) or max_order < 0):
        raise err(f"max_order: expected a non-negative integer, got {max_order!r}", "max_order")
    try:
        return from_sympy(state, dynamics, outputs, known, unknown, name, str(data.get("description", "")),
                          checks, max_order, None)
    except VinkitError as exc:
        raise VinkitError(str(exc), source, _line_of(str(exc), lines)) from None


def _where(source: str, lines: Mapping[tuple, int], *path) -> str:
    dotted = ".".join(str(p) if not isinstance(p, int) else f"[{p}]" for p in path).replace(".[", "[")
    line = lines.get(tuple(path))
    return f"{source}:{line}: {dotted}" if line else f"{source}: {dotted}"


def _line_of(message: str, lines: Mapping[tuple, int]) -> int | None:
    """Line of the YAML key a :func:`from_sympy` message starts with (``dynamics.x: ...``)."""
    head = message.split(":", 1)[0].strip()
    if head.startswith("outputs["):
        return lines.get(("outputs", int(head[8:head.index("]")])))
    parts = head.split(".", 1)
    return lines.get(tuple(parts)) if len(parts) == 2 else lines.get((head,))


def _yaml_lines(text: str) -> dict[tuple, int]:
    """1-based line of every mapping key / list item, by path (``("dynamics", "x")``)."""
    import yaml

    out: dict[tuple, int] = {}

    def walk(node, path: tuple) -> None:
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                key = k.value
                out[path + (key,)] = k.start_mark.line + 1
                walk(v, path + (key,))
        elif isinstance(node, yaml.SequenceNode):
            for i, v in enumerate(node.value):
                out[path + (i,)] = v.start_mark.line + 1
                walk(v, path + (i,))

    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return out
    if root is not None:
        walk(root, ())
    return out


def load_system(path: str | Path) -> ControlSystem:
    """Read a system description from a YAML file (see the module docstring)."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise VinkitError(f"cannot read system file ({exc.strerror})", path) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise VinkitError(f"invalid YAML: {getattr(exc, 'problem', exc)}", path,
                          mark.line + 1 if mark else None) from None
    return from_dict(data, str(path), _yaml_lines(text))
