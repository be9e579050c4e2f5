"""Monte Carlo engine: a function over seeded trials and parameter grids, locally or on Dask.

::

    result = run_trials(fn, params={"noise": ["euroc", "xsens"], "duration": [5, 10]}, seeds=100)
    result.table        # pandas DataFrame, one row per trial: trial, seed, params..., results..., error
    result.summary()    # mean/std/min/percentiles/max per result column (per parameter set)
    result.to_json()

``fn(seed=seed, **params)`` returns a mapping of scalars (or one scalar, stored as ``value``). A
trial that raises is kept, with ``error = "ExceptionType: message"`` and NaN results. Trials run
on a local process pool (``workers`` processes, ``forkserver`` start method) or, with ``scheduler``
(a ``tcp://host:port`` address or a ``distributed.Client``), on a Dask cluster; each trial
depends only on its seed and parameters, so both executors give the same numbers. ``fn`` must be
importable by the workers (a module-level function or a ``functools.partial`` of one).
"""

from __future__ import annotations

import itertools
import json
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vinkit.errors import VinkitError
from vinkit.progress import progress_bar

#: Columns of :attr:`MonteCarloResult.table` that are not results.
META_COLUMNS = ("trial", "seed", "error", "wall_s")
PERCENTILES = (5, 25, 50, 75, 95)


@dataclass(frozen=True)
class Trial:
    """One call ``fn(seed=seed, **params)``; ``index`` orders the table."""

    index: int
    seed: int
    params: dict


def expand_params(params: Mapping[str, Iterable] | Iterable[Mapping] | None) -> list[dict]:
    """Parameter sets: a list of dicts as given, or the Cartesian product of a dict of lists."""
    if params is None:
        return [{}]
    if isinstance(params, Mapping):
        keys = list(params)
        values = []
        for k in keys:
            v = params[k]
            values.append(list(v) if isinstance(v, list | tuple | np.ndarray | range) else [v])
        return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*values)]
    sets = [dict(p) for p in params]
    if not sets:
        raise VinkitError("expected at least one parameter set", source="params")
    return sets


def make_trials(params: Mapping | Iterable[Mapping] | None, seeds: int | Iterable[int]) -> list[Trial]:
    """Every (parameter set, seed) pair, parameter-major."""
    if isinstance(seeds, int | np.integer):
        if seeds < 1:
            raise VinkitError(f"expected a positive number of seeds, got {seeds}", source="seeds")
        seeds = range(int(seeds))
    seed_list = [int(s) for s in seeds]
    if not seed_list:
        raise VinkitError("expected at least one seed", source="seeds")
    sets = expand_params(params)
    return [Trial(i, s, p) for i, (p, s) in enumerate(itertools.product(sets, seed_list))]


_THREADS_LIMITED = False


def run_trial(fn: Callable[..., Any], trial: Trial) -> dict:
    """Run one trial; exceptions become the ``error`` column instead of propagating.

    The first trial of a process (pool or Dask worker) limits its compute threads
    (:func:`vinkit.threads.limit_threads`: one, or ``$VINKIT_THREADS``), so that workers do not
    oversubscribe the cores.
    """
    global _THREADS_LIMITED
    if not _THREADS_LIMITED:
        from vinkit.threads import limit_threads

        limit_threads()
        _THREADS_LIMITED = True
    record: dict[str, Any] = {"trial": trial.index, "seed": trial.seed, **trial.params}
    start = time.perf_counter()
    try:
        out = fn(seed=trial.seed, **trial.params)
        results = dict(out) if isinstance(out, Mapping) else {"value": out}
        clash = sorted(set(results) & (set(record) | set(META_COLUMNS)))
        if clash:
            raise VinkitError(f"result keys {clash} clash with the table's columns", source="fn")
        record.update(results)
        record["error"] = None
    except Exception as exc:  # a failed trial is data, not a crash of the whole study
        last = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
        where = f" ({last.filename.rsplit('/', 1)[-1]}:{last.lineno})" if last else ""
        record["error"] = f"{type(exc).__name__}: {exc}{where}"
    record["wall_s"] = time.perf_counter() - start
    return record


@dataclass
class MonteCarloResult:
    """Trials table and its summaries."""

    table: pd.DataFrame
    param_names: list[str]

    @property
    def result_columns(self) -> list[str]:
        """Numeric result columns (not trial/seed/params/error/wall_s)."""
        skip = set(META_COLUMNS) | set(self.param_names)
        return [c for c in self.table.columns
                if c not in skip and pd.api.types.is_numeric_dtype(self.table[c])]

    @property
    def failures(self) -> pd.DataFrame:
        """Rows of the trials that raised."""
        return self.table[self.table["error"].notna()]

    def summary(self, by: list[str] | None = None) -> pd.DataFrame:
        """Statistics of each result column over the successful trials.

        Rows: one per (parameter set, result column), grouped by ``by`` (default: the parameters
        that vary). Columns: ``count, failed, mean, std, min, p5, p25, median, p75, p95, max``.
        """
        if by is None:
            by = [p for p in self.param_names if self.table[p].astype(str).nunique() > 1]
        groups = self.table.groupby(by, sort=False, dropna=False) if by else [((), self.table)]
        rows = []
        for key, group in groups:
            key = key if isinstance(key, tuple) else (key,)
            ok = group[group["error"].isna()]
            for col in self.result_columns:
                x = ok[col].to_numpy(dtype=float)
                x = x[np.isfinite(x)]
                q = np.percentile(x, PERCENTILES) if x.size else [np.nan] * len(PERCENTILES)
                rows.append({**dict(zip(by, key, strict=True)), "metric": col, "count": x.size,
                             "failed": int(group["error"].notna().sum()),
                             "mean": x.mean() if x.size else np.nan,
                             "std": x.std(ddof=1) if x.size > 1 else np.nan,
                             "min": x.min() if x.size else np.nan,
                             **{("median" if p == 50 else f"p{p}"): v
                                for p, v in zip(PERCENTILES, q, strict=True)},
                             "max": x.max() if x.size else np.nan})
        return pd.DataFrame(rows)

    def to_json(self, include_trials: bool = True) -> str:
        """JSON with ``n_trials``, ``n_failed``, ``summary`` records and (optionally) every trial."""
        doc = {"n_trials": len(self.table), "n_failed": len(self.failures),
               "params": self.param_names,
               "summary": json.loads(self.summary().to_json(orient="records"))}
        if include_trials:
            doc["trials"] = json.loads(self.table.to_json(orient="records"))
        return json.dumps(doc, indent=2)


def run_trials(
    fn: Callable[..., Any],
    params: Mapping[str, Iterable] | Iterable[Mapping] | None = None,
    seeds: int | Iterable[int] = 10,
    workers: int = 2,
    scheduler: Any = None,
    progress: bool = True,
) -> MonteCarloResult:
    """Run ``fn(seed=s, **p)`` for every parameter set ``p`` and seed ``s``.

    Args:
        fn: the trial; returns a mapping of scalars or a scalar.
        params: list of dicts, or a dict of lists (grid: Cartesian product), or None.
        seeds: number of seeds (``0..n-1``) or the seeds themselves.
        workers: local processes (1 runs in this process); ignored with ``scheduler``.
        scheduler: Dask scheduler address (``tcp://host:port``) or a ``distributed.Client``.
        progress: show a tqdm bar on stderr (hidden when not a TTY).
    """
    trials = make_trials(params, seeds)
    if int(workers) != workers or workers < 1:
        raise VinkitError(f"expected a whole number >= 1, got {workers!r}", source="workers")
    records: list[dict] = []
    with progress_bar(len(trials), "trials", progress) as bar:
        for record in _execute(fn, trials, int(workers), scheduler):
            records.append(record)
            bar.update()
    table = pd.DataFrame(records).sort_values("trial", kind="stable").reset_index(drop=True)
    names = list(dict.fromkeys(k for t in trials for k in t.params))
    front = ["trial", "seed", *names]
    table = table[front + [c for c in table.columns if c not in front]]
    return MonteCarloResult(table, names)


def _mp_context(fn: Callable):
    """``forkserver`` context whose server pre-imports vinkit.sim (and ``fn``'s module) once.

    Unlike ``fork`` it is safe with the threads of OpenCV/numba/tqdm in this process; unlike
    ``spawn`` later pools start in milliseconds because the server keeps the imports.
    """
    import sys

    ctx = get_context("forkserver")
    module = getattr(fn, "__module__", None) or getattr(getattr(fn, "func", None), "__module__", None)
    main_file = getattr(sys.modules["__main__"], "__file__", None)
    if module == "__main__" and not (main_file and Path(main_file).is_file()):
        raise VinkitError("the trial function is defined interactively (stdin/REPL), so worker "
                          "processes cannot import it; define it in a module or use workers=1",
                          source="fn")
    preload = ["vinkit.sim", "vinkit.sim.montecarlo"]
    if module and module != "__main__":
        preload.append(module)
    ctx.set_forkserver_preload(preload)  # takes effect when the server first starts
    return ctx


def _execute(fn: Callable, trials: list[Trial], workers: int, scheduler: Any):
    if scheduler is not None:
        yield from _execute_dask(fn, trials, scheduler)
    elif workers == 1:
        for trial in trials:
            yield run_trial(fn, trial)
    else:
        with ProcessPoolExecutor(max_workers=workers, mp_context=_mp_context(fn)) as pool:
            futures = [pool.submit(run_trial, fn, t) for t in trials]
            for future in as_completed(futures):
                yield future.result()


def _execute_dask(fn: Callable, trials: list[Trial], scheduler: Any):
    from distributed import Client
    from distributed import as_completed as dask_completed

    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler, set_as_default=False) if own else scheduler
    except OSError as exc:
        raise VinkitError(f"cannot reach the Dask scheduler: {exc}", source=f"scheduler={scheduler}") from None
    try:
        futures = client.map(run_trial, [fn] * len(trials), trials, pure=False)
        for future in dask_completed(futures, loop=client.loop):
            yield future.result()
    finally:
        if own:
            client.close()


def simulation_trial(seed: int, **config: Any) -> dict:
    """Simulate one recording (:class:`vinkit.sim.dataset.SimConfig` fields) and report its statistics.

    Returns observation counts and the realized noise: features per cam0 frame, stereo match
    ratio, gyro/accel white-noise std [rad/s, m/s^2] and final bias norms.
    """
    from vinkit.sim.dataset import SimConfig, simulate_dataset

    data = simulate_dataset(SimConfig(seed=seed, **config))
    tracks = data.tracks
    cam0 = tracks.cam_id == 0
    frames = max(1, len(np.unique(tracks.t_ns[cam0])))
    st = data.trajectory.state(data.imu.t)
    n_g = data.imu.gyro - st.omega_B - data.ground_truth.bg
    n_a = data.imu.accel - st.specific_force_B(data.config.gravity) - data.ground_truth.ba
    return {
        "observations": len(tracks),
        "features_per_frame": cam0.sum() / frames,
        "stereo_ratio": (~cam0).sum() / max(1, cam0.sum()),
        "gyro_noise_std": float(n_g.std()),
        "accel_noise_std": float(n_a.std()),
        "bg_final": float(np.linalg.norm(data.ground_truth.bg[-1])),
        "ba_final": float(np.linalg.norm(data.ground_truth.ba[-1])),
    }
