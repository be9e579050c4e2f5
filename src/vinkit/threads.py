"""One compute thread per process by default: BLAS/OpenMP (threadpoolctl) and numba.

Why: vinkit's hot linear algebra is small (3x3 to ~150x150 systems, one per frame or per
Gauss–Newton step). A multi-threaded BLAS spends more on waking and synchronizing its threads
than on the arithmetic, and on a 2-core machine it fights the other process of a Monte Carlo pool
for the cores: a 128x128 ``np.linalg.solve`` measured 2.4–15.7 ms with the default thread pool
against 0.24 ms on one thread, and a whole VIO run was 2.4x faster on one thread with the same
trajectory. Parallelism comes from processes (Monte Carlo workers, Dask), one thread each.
``vinkit --threads N`` (or ``VINKIT_THREADS=N``) allows more, e.g. for one large study of big
dense matrices on a many-core machine.
"""

from __future__ import annotations

import os

from vinkit.errors import VinkitError

__all__ = ["ENV_VAR", "configured_threads", "limit_threads"]

ENV_VAR = "VINKIT_THREADS"
_LIMITER = None  # threadpoolctl's limiter, kept alive so that the limit holds for the process


def configured_threads(threads: int | None = None) -> int:
    """Thread count to use: ``threads`` if given, else ``$VINKIT_THREADS``, else 1.

    Raises :class:`VinkitError` (naming the argument or variable) for anything but an integer >= 1.
    """
    source = "--threads"
    if threads is None:
        text = os.environ.get(ENV_VAR)
        if not text:
            return 1
        source = ENV_VAR
        try:
            threads = int(text)
        except ValueError:
            raise VinkitError(f"{ENV_VAR} must be a whole number >= 1, got {text!r}") from None
    if isinstance(threads, bool) or int(threads) != threads or threads < 1:
        raise VinkitError(f"{source} must be a whole number >= 1, got {threads!r}")
    return int(threads)


def limit_threads(threads: int | None = None) -> int:
    """Limit the BLAS/OpenMP pools (threadpoolctl), numba's and OpenCV's to ``threads``.

    ``threads=None`` reads :func:`configured_threads`. Returns the count applied. Safe to call
    again (the newest limit wins); libraries loaded later are covered by the environment variables
    set here, which every BLAS reads when it starts.
    """
    global _LIMITER
    n = configured_threads(threads)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(n)
    import cv2
    import numba

    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
    cv2.setNumThreads(n)
    # Last, so that the pools loaded by the two imports above (numba's OpenMP layer) are covered.
    from threadpoolctl import threadpool_limits

    _LIMITER = threadpool_limits(limits=n)
    os.environ[ENV_VAR] = str(n)  # inherited by worker processes, which call this again
    return n
