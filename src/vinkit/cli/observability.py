"""``vinkit observability NAME|FILE.yaml``: rank criterion, continuous symmetries, observable modes."""

from __future__ import annotations

import argparse


class _Help(argparse.Action):
    """``-h``: the help with the accepted functions, looked up only then (the engine loads sympy)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from vinkit.observability._elementary import ACCEPTED_TEXT

        parser.epilog = f"Expressions (YAML files and --check) may use: {ACCEPTED_TEXT}."
        parser.print_help()
        parser.exit()


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "observability", help="nonlinear observability: rank, continuous symmetries, observable modes",
        description="Observability analysis of a control-affine system (Martinelli, FnT 2013 Ch. 2): "
        "Lie-derivative rank criterion, continuous symmetries as vector fields, observable-mode "
        "checks, extended criterion for unknown inputs.  SYSTEM is a catalog name (see --list) or a "
        "YAML file (layout: vinkit.observability.system).  Ranks are exact at random points of "
        "GF(p), elementary functions included (as auxiliary Pfaffian states); the failure "
        "probability bound is printed.", add_help=False)
    p.add_argument("-h", "--help", action=_Help, help="show this help message and exit")
    p.add_argument("system", nargs="?", help="catalog name or YAML file")
    p.add_argument("--list", action="store_true", help="list the catalog systems and exit")
    p.add_argument("--check", action="append", default=[], metavar="EXPR",
                   help="function of the state to test as an observable mode (repeatable; the "
                   "functions accepted are listed below)")
    p.add_argument("--max-order", type=int, metavar="K",
                   help="highest Lie-derivative order (default: the system's, else n-1 / 4 with unknown inputs)")
    p.add_argument("--points", type=int, default=3, help="independent random points (default 3)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--latex", action="store_true", help="print the symmetries and checks as LaTeX")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def _load(spec: str):
    from pathlib import Path

    from vinkit.observability import load_catalog, load_system

    if spec.endswith((".yaml", ".yml")) or Path(spec).is_file():
        return load_system(spec)
    return load_catalog(spec)


def _latex(result, system) -> str:
    import sympy as sp

    lines = []
    for k, w in enumerate(result.symmetries, 1):
        body = r" \\ ".join(sp.latex(c) for c in w)
        lines.append(rf"\mathbf{{w}}_{k} = \begin{{bmatrix}} {body} \end{{bmatrix}}")
    state = ", ".join(sp.latex(s) for s in system.state)
    lines.insert(0, rf"\mathbf{{x}} = [{state}]^T")
    for name, ok in result.checks.items():
        label = name.replace("\\", "").replace("_", r"\_").replace("^", r"\^{}")
        verdict = "observable" if ok else ("not shown observable" if result.sufficient_only else "not observable")
        lines.append(rf"\text{{{label}}}: \text{{{verdict}}}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from vinkit.cli._common import emit_json
    from vinkit.errors import VinkitError
    from vinkit.observability import analyze, catalog_names, load_catalog

    if args.list:
        rows = [(name, load_catalog(name)) for name in catalog_names()]
        if args.json:
            emit_json([{"name": n, "state_dim": s.n, "description": s.description} for n, s in rows])
        else:
            for name, s in rows:
                print(f"{name:24s} n={s.n:<3d} {s.description}")
        return 0
    if not args.system:
        raise VinkitError("SYSTEM: give a catalog name or a YAML file (or --list)")
    if args.max_order is not None and args.max_order < 0:
        raise VinkitError(f"--max-order: expected a non-negative integer, got {args.max_order}")
    if args.points < 1:
        raise VinkitError(f"--points: expected a positive integer, got {args.points}")
    system = _load(args.system)
    checks = {text: system.parse(text, f"--check {text!r}") for text in args.check}
    result = analyze(system, max_order=args.max_order, checks=checks, points=args.points, seed=args.seed)
    out = result.to_dict()
    if args.latex:
        out["latex"] = _latex(result, system)
    if args.json:
        emit_json(out)
        return 0
    print(f"{system.name}: {system.description}".rstrip(": "))
    print(f"state ({result.state_dim}): {', '.join(result.state)}")
    for k, step in enumerate(result.steps, 1):
        if len(result.steps) > 1:
            print(f"step {k}: extended state {len(step.extended_state)}, usable orders "
                  f"{max(step.usable_orders.values())}, rank {step.rank}, symmetries {step.symmetry_dim}")
    verdict = "observable" if result.observable else "NOT observable"
    if result.sufficient_only and not result.observable:
        verdict = "not shown observable (unknown inputs: sufficient condition only)"
    print(f"rank {result.rank} / {result.state_dim}: {verdict}")
    for k, w in enumerate(result.symmetries, 1):
        parts = [f"{s}: {c}" for s, c in zip(result.state, w, strict=True) if str(c) != "0"]
        print(f"symmetry w{k}: " + ", ".join(parts))
    if result.symmetry_dim and not result.closed_form:
        print(f"({result.symmetry_dim - len(result.symmetries)} symmetries have no low-degree polynomial form)")
    negative = "not shown observable" if result.sufficient_only else "not observable"
    for name, ok in result.checks.items():
        print(f"  {'observable' if ok else negative:20s}  {name}")
    if args.latex:
        print(out["latex"])
    print(f"failure probability <= {result.failure_probability:.1e}, {result.seconds:.2f} s")
    return 0
