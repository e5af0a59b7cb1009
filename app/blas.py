"""BLAS threads: one per process by default. Parallelism comes from processes (the
analysis workers, the app's instances); BLAS threads inside them would multiply by the
requests in flight and thrash the cores (on two busy cores a 10-body modal analysis took
914 ms with two BLAS threads against 13.5 ms with one). ``ANALYSIS_BLAS_THREADS`` raises
it for a large single analysis on an otherwise idle machine.

No numpy here: :func:`set_environment` must run before numpy is first imported (from
``app/__init__.py``), so the BLAS libraries start with that many threads."""

from __future__ import annotations

import os

#: The variables the BLAS and OpenMP runtimes read when they load.
ENV_VARS = (
    "OPENBLAS_NUM_THREADS",
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
)

#: The setting (an environment variable, as every setting in app.config).
SETTING = "ANALYSIS_BLAS_THREADS"
DEFAULT = 1


def configured() -> int:
    """``ANALYSIS_BLAS_THREADS`` from the environment, or 1 (a bad value: 1, and
    app.config reports it when the settings load)."""
    try:
        return max(1, int(os.environ.get(SETTING, DEFAULT)))
    except ValueError:
        return DEFAULT


def set_environment(threads: int | None = None) -> None:
    """Set the BLAS/OpenMP thread variables that are not set already (an explicit
    OPENBLAS_NUM_THREADS etc. wins until :func:`limit` runs)."""
    value = str(threads if threads is not None else configured())
    for name in ENV_VARS:
        os.environ.setdefault(name, value)


def limit(threads: int) -> None:
    """Limit every BLAS and OpenMP pool loaded in this process to ``threads`` (threadpoolctl;
    for the rest of the process's life)."""
    from threadpoolctl import threadpool_limits

    set_environment(threads)
    threadpool_limits(threads)
