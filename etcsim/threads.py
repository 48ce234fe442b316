"""One BLAS/OpenMP thread per process, unless the user's environment says otherwise.

A simulation's matrices are small; threaded BLAS only adds synchronisation, and two OpenBLAS
copies (numpy's and scipy's, CasADi's under IPOPT) each starting a thread per core fight over
the cores (measured: Mission A used 20 s of CPU for 11 s of wall time on 2 cores). Every entry
point (the command line, the Python API, sweep workers, the benchmarks) goes through this
module. A variable in `THREAD_VARIABLES` that the user set is left as it is and wins.

A library reads these variables once, when it is loaded. `use_one_thread` sets them for the
libraries loaded later and for child processes; `limit_threads` also limits, at run time
through `threadpoolctl`, the pools of libraries already loaded (numpy in a notebook).
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Iterator

__all__ = ["THREAD_VARIABLES", "limit_threads", "one_thread_environment", "use_one_thread"]

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""The variables set to ``1`` where the user has not set them."""


def use_one_thread() -> None:
    """Set each of `THREAD_VARIABLES` the user has not set to ``1``, for the whole process."""
    for name in THREAD_VARIABLES:
        os.environ.setdefault(name, "1")


@contextlib.contextmanager
def one_thread_environment() -> Iterator[None]:
    """`use_one_thread` inside the block; the environment as it was afterwards."""
    saved = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    use_one_thread()
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _runtime_limits() -> dict[str, int]:
    """``threadpoolctl`` limits by API, leaving out each API whose variable the user set."""
    limits = {}
    if "OMP_NUM_THREADS" not in os.environ:
        limits["openmp"] = 1
    if "OPENBLAS_NUM_THREADS" not in os.environ and "MKL_NUM_THREADS" not in os.environ:
        limits["blas"] = 1
    return limits


@functools.cache
def _see_casadi_openblas() -> None:
    """Let ``threadpoolctl`` find CasADi's own OpenBLAS copy, which it misses by file name.

    CasADi ships ``libcasadi-tp-openblas.so``, loaded with its IPOPT plug-in; it exports the
    usual ``openblas_set_num_threads``, so threadpoolctl's OpenBLAS controller drives it.
    """
    import threadpoolctl

    class CasadiOpenBLASController(threadpoolctl.OpenBLASController):
        filename_prefixes = ("libcasadi-tp-openblas",)

    threadpoolctl.register(CasadiOpenBLASController)


@contextlib.contextmanager
def limit_threads() -> Iterator[None]:
    """One thread inside the block, for libraries loaded before it and during it.

    Pools already loaded are limited with ``threadpoolctl`` and given back their sizes
    afterwards; libraries loaded inside the block read `THREAD_VARIABLES`, which are set for
    its duration. The user's own variables win in both cases.
    """
    limits = _runtime_limits()  # before one_thread_environment fills in the variables
    with one_thread_environment():
        if not limits:
            yield
            return
        from threadpoolctl import threadpool_limits

        _see_casadi_openblas()
        with threadpool_limits(limits=limits):
            yield
