"""The start of a fleet pool worker process: one thread for every numeric library, set before any of them loads.

A fleet runs one job per core: a worker whose libraries start threads of their own (OpenBLAS for the descriptor
distances, OpenMP, MKL) competes with its neighbours for the same cores, and 2 workers on 2 cores then do little
more than 1. The thread counts of these libraries are read once, when they load, so they are set here, in the
pool's initializer, which imports nothing else (this module must stay free of numpy and OpenCV imports at the top;
``tests/test_fleet.py`` checks it). OpenCV's own threads are set per job (:func:`ptzcal.fleet.check_job`).

Dask workers get the same from Dask's nanny (``distributed.nanny.pre-spawn-environ`` sets ``OMP_NUM_THREADS``,
``MKL_NUM_THREADS`` and ``OPENBLAS_NUM_THREADS`` to 1 by default).
"""

from __future__ import annotations

import os
import signal
import sys

#: environment variables read by the numeric libraries when they load, set to 1 in every pool worker
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "VECLIB_MAXIMUM_THREADS",
                    "NUMEXPR_NUM_THREADS")


def init_pool_worker() -> None:
    """Initializer of a pool worker: single-threaded numeric libraries, and ^C left to the parent (it stops the
    pool)."""
    for name in THREAD_VARIABLES:
        os.environ[name] = "1"
    if "numpy" in sys.modules:  # loaded already (the parent's main module imported it): too late for the variable
        limit_openblas_threads(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


#: OpenBLAS's thread setters, as numpy's own build (scipy-openblas, 64-bit integers) and others export them
_OPENBLAS_SETTERS = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
                     "openblas_set_num_threads64_", "openblas_set_num_threads")


def limit_openblas_threads(n: int) -> int:
    """Set the thread count of every OpenBLAS loaded in this process (found in ``/proc/self/maps``; Linux) at run
    time, as threadpoolctl does; returns how many libraries were set (0 where this is not possible)."""
    import ctypes

    try:
        with open("/proc/self/maps") as fh:
            paths = {parts[-1] for parts in map(str.split, fh) if len(parts) >= 6}
    except OSError:
        return 0
    libs = [p for p in sorted(paths) if "openblas" in os.path.basename(p).lower() and ".so" in os.path.basename(p)]
    done = 0
    for path in libs:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        setter = next((getattr(lib, name) for name in _OPENBLAS_SETTERS if hasattr(lib, name)), None)
        if setter is not None:
            setter(int(n))
            done += 1
    return done


def worker_threads() -> dict:
    """What this process runs with: whether numpy was loaded before the initializer could set its threads, the
    thread variables (for the tests)."""
    return {"variables": {n: os.environ.get(n) for n in THREAD_VARIABLES}, "numpy_loaded_first": _NUMPY_AT_IMPORT}


_NUMPY_AT_IMPORT = "numpy" in sys.modules


__all__ = ["THREAD_VARIABLES", "init_pool_worker", "limit_openblas_threads", "worker_threads"]
