"""Wall time of ``vinkit.observability.analyze`` per catalog entry, and the ratio to a naive fully
symbolic rank computation (sympy) on the smaller systems, measured in the same run.

The naive baseline computes every Lie derivative up to the order the rank needs (the highest order
among the independent Lie derivatives found), the
symbolic Jacobian, and its exact rank over the field of rational functions (sympy ``DomainMatrix``),
in a subprocess with a time limit (reported as a lower bound when it runs out).  The FnT paper
(Sec. 2.4) reports 101,734 s (rank) + 127,683 s (null space) in Matlab for Theorem 2.

    .venv/bin/python benchmarks/observability_bench.py [--naive-timeout 60] [--repeat 1]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time

NAIVE = ["unicycle-gps", "range-2d", "icra2011", "fnt-thm1"]


def _naive(name: str, order: int, queue) -> None:
    import sympy as sp
    from sympy.polys.matrices import DomainMatrix

    from vinkit.observability import lie_derivative, load_catalog
    from vinkit.observability.lie import sequences

    system = load_catalog(name)
    t0 = time.perf_counter()
    fields = [system.f0] + [system.input_field(u) for u in system.known_inputs]
    rows = []
    for k in range(order + 1):
        for s in sequences(range(len(fields)), k):
            for h in system.outputs:
                L = lie_derivative(h, fields, system.state, s)
                rows.append([sp.diff(L, z) for z in system.state])
    rank = DomainMatrix.from_Matrix(sp.Matrix(rows)).rank()
    queue.put((time.perf_counter() - t0, rank))


def naive_rank(name: str, order: int, timeout: float) -> tuple[float | None, int | None]:
    """(seconds, rank) of the naive symbolic computation, or (None, None) past ``timeout``."""
    queue = mp.get_context("fork").Queue()
    proc = mp.get_context("fork").Process(target=_naive, args=(name, order, queue))
    proc.start()
    proc.join(timeout)
    if proc.is_alive():
        proc.terminate()
        proc.join()
        return None, None
    return queue.get() if not queue.empty() else (None, None)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--naive-timeout", type=float, default=60.0, help="seconds per naive run")
    parser.add_argument("--repeat", type=int, default=1, help="runs per entry (the minimum is shown)")
    args = parser.parse_args()

    from vinkit.observability import analyze, catalog_names, load_catalog

    print(f"{'system':24s} {'n':>3s} {'rank':>4s} {'sym':>3s} {'order':>5s} {'time [s]':>9s} "
          f"{'naive [s]':>10s} {'naive/ours':>10s}")
    total = 0.0
    for name in catalog_names():
        system = load_catalog(name)
        best = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = analyze(system)
            best = min(best, time.perf_counter() - t0)
        total += best
        # the order the rank needs: the highest order among the independent Lie derivatives
        order = max(int(lab[2:].split("_")[0].split(" ")[0]) for lab in res.steps[-1].independent)
        naive_s, ratio = "-", "-"
        if name in NAIVE:
            seconds, rank = naive_rank(name, order, args.naive_timeout)
            if seconds is None:
                naive_s, ratio = f">{args.naive_timeout:.0f}", f">{args.naive_timeout / best:.0f}"
            else:
                agree = "" if rank == res.steps[-1].rank else f" (rank {rank}!)"
                naive_s, ratio = f"{seconds:.2f}{agree}", f"{seconds / best:.1f}"
        print(f"{name:24s} {system.n:3d} {res.rank:4d} {res.symmetry_dim:3d} {order:5d} {best:9.2f} "
              f"{naive_s:>10s} {ratio:>10s}", flush=True)
    print(f"whole catalog: {total:.2f} s (target < 60 s); Theorem 2 target < 10 s "
          "(paper: 101,734 s + 127,683 s symbolic in Matlab)")


if __name__ == "__main__":
    main()
