"""Closed-form VI-SfM speed (issue 5 benchmark).

1. Solve time for ``N_f = 5``, ``n_i = 7`` from precomputed IMU terms: the closed form with the
   exact ``|G| = g`` constraint (``refine=False``), the same plus bearing refinement, and a plain
   ``numpy.linalg.lstsq`` of the full FnT eq. 3.9 system ``Xi X = S`` (the baseline, measured in
   the same run). Target: < 1 ms per closed-form solve on one core.
2. Monte Carlo throughput (FnT protocol trials per second) with 1 and 2 workers.

Usage: ``.venv/bin/python benchmarks/closed_form_bench.py [--mc-trials 24]``
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core, as the target says

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "init"))
from _init_motion import exact_problem, varying  # noqa: E402

from vinkit.init import ClosedFormSolver  # noqa: E402
from vinkit.init.system import build_system  # noqa: E402


def full_xi(system) -> tuple[np.ndarray, np.ndarray]:
    """FnT's un-reduced ``Xi`` (3 (n_i-1) N_f rows, 6 + N_f n_i columns) and ``S`` of the same problem."""
    rows = system.rows  # (n_i-1, N_f, 3, n+1) without the lambda_j columns
    n_j, n_f = rows.shape[:2]
    n = rows.shape[-1] - 1
    Xi = np.zeros((n_j * n_f * 3, n + n_j * n_f))
    S = np.zeros(n_j * n_f * 3)
    for j in range(n_j):
        for i in range(n_f):
            r = (j * n_f + i) * 3
            Xi[r:r + 3, :n] = rows[j, i, :, :-1]
            Xi[r:r + 3, n + j * n_f + i] = -system.mu[j + 1, i]
            S[r:r + 3] = rows[j, i, :, -1]
    return Xi, S


def best_of(fn, repeat: int = 5, number: int = 200) -> float:
    """Best mean time of ``fn`` [s] over ``repeat`` batches of ``number`` calls."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mc-trials", type=int, default=24)
    args = ap.parse_args()

    terms, bearings, _ = exact_problem(varying, 7, 5, seed=1)
    rng = np.random.default_rng(0)
    noisy = bearings + 1e-3 * rng.standard_normal(bearings.shape)
    plain = ClosedFormSolver(refine=False)
    refined = ClosedFormSolver()
    Xi, S = full_xi(build_system(terms, noisy / np.linalg.norm(noisy, axis=-1, keepdims=True)))
    t_lstsq = best_of(lambda: np.linalg.lstsq(Xi, S, rcond=None))
    t_plain = best_of(lambda: plain.solve_terms(terms, noisy))
    t_ref = best_of(lambda: refined.solve_terms(terms, noisy), number=50)
    print(f"N_f=5, n_i=7 (Xi {Xi.shape[0]}x{Xi.shape[1]}), one core:")
    print(f"  numpy.linalg.lstsq of Xi X = S (baseline) {t_lstsq * 1e3:8.3f} ms")
    print(f"  closed form, |G| = g exact, solvability  {t_plain * 1e3:8.3f} ms   ratio {t_plain / t_lstsq:6.2f}x")
    print(f"  closed form + bearing refinement         {t_ref * 1e3:8.3f} ms   ratio {t_ref / t_lstsq:6.2f}x")

    from functools import partial

    from vinkit.sim.montecarlo import run_trials
    from vinkit.studies.closed_form_protocols import run_trial

    fn = partial(run_trial, refine=True)
    params = {"protocol": ["fnt"], "n_features": [2]}
    run_trials(fn, params, seeds=2, workers=1, progress=False)  # warm-up (numba caches)
    rates = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        run_trials(fn, params, seeds=args.mc_trials, workers=workers, progress=False)
        rates[workers] = args.mc_trials / (time.perf_counter() - t0)
        print(f"  Monte Carlo (FnT, N_f=2) {workers} worker(s): {rates[workers]:6.2f} trials/s")
    print(f"  speed-up 2 vs 1 workers: {rates[2] / rates[1]:.2f}x (cores: {os.cpu_count()})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
