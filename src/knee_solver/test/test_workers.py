"""Worker processes get one BLAS thread each (knee_solver.workers)."""

import threadpoolctl

from knee_solver.workers import process_pool


def _blas_threads(infos):
    return [i["num_threads"] for i in infos if i["user_api"] == "blas"]


def test_process_pool_workers_run_numpys_blas_on_one_thread():
    for method in ("spawn", "fork"):
        with process_pool(2, start_method=method) as pool:
            infos = [f.result(timeout=60) for f in [pool.submit(threadpoolctl.threadpool_info) for _ in range(4)]]
        threads = [_blas_threads(i) for i in infos]
        assert all(t and set(t) == {1} for t in threads), (method, threads)


def test_the_pool_leaves_the_calling_process_alone():
    import numpy  # noqa: F401

    before = _blas_threads(threadpoolctl.threadpool_info())
    with process_pool(1) as pool:
        pool.submit(int, 1).result(timeout=60)
    assert _blas_threads(threadpoolctl.threadpool_info()) == before
