"""Worker processes that share a machine's cores: one BLAS thread each.

numpy's OpenBLAS starts a thread per core in every process, and its threads
busy-wait for work. Worker processes that already use every core (a
calibration's process pool, a probabilistic study's local pool, several
``trial_worker`` nodes on one host) then oversubscribe the cores: measured on
this 2-core machine, two concurrent evaluations of the calibration cost with
fibre-reinforced collaterals took 7.3 s each with the default BLAS threads and
2.0-2.4 s with one thread each, while one process alone takes 2.0-2.2 s either
way (the Newton settles' Jacobians are too small to gain from a second thread).

Not part of ``knee_solver.core``: it has no say in the physics or in a result.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context


def limit_blas_threads(threads: int = 1) -> None:
    """Limit this process's BLAS thread pools (OpenBLAS, MKL, BLIS) to ``threads``, from now on.

    Libraries loaded later (scipy's own OpenBLAS) read the environment variables set here;
    numpy's is loaded first so that the limit reaches it, and those already loaded are set
    through threadpoolctl.
    """
    n = int(threads)
    for var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
        os.environ[var] = str(n)
    import numpy  # noqa: F401

    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=n, user_api="blas")


def process_pool(workers: int, *, start_method: str | None = None) -> ProcessPoolExecutor:
    """A ``ProcessPoolExecutor`` of ``workers`` processes, each limited to one BLAS thread.

    ``start_method``: ``spawn``, ``fork`` or ``forkserver`` (None: the platform's default).
    """
    context = None if start_method is None else get_context(start_method)
    return ProcessPoolExecutor(max_workers=int(workers), mp_context=context, initializer=limit_blas_threads)
