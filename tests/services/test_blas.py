"""One BLAS thread per worker process by default, ANALYSIS_BLAS_THREADS when set: seen from
inside the workers with threadpoolctl."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from threadpoolctl import threadpool_info, threadpool_limits

from app import blas
from app.config import Settings
from app.services import workers


def blas_threads_in_worker(settings: Settings) -> list[int]:
    """Each BLAS library's thread count inside a worker of the settings' pool (the
    initializer has run and imported the core: numpy's and scipy's BLAS are loaded)."""
    future = workers.settings_pool(settings).schedule(threadpool_info)
    return [lib["num_threads"] for lib in future.result(timeout=120) if lib["user_api"] == "blas"]


@pytest.mark.parametrize("threads", [1, 2])
def test_workers_run_with_the_configured_blas_threads(threads):
    settings = Settings(analysis_workers=1, analysis_blas_threads=threads)
    seen = blas_threads_in_worker(settings)
    # at least numpy's OpenBLAS, every one at the setting: 1 fails if nothing limits the
    # workers (OpenBLAS's own default is the core count), 2 if the initializer ignores the
    # setting (the environment the workers inherit says 1)
    assert seen and all(n == threads for n in seen), seen


def test_the_default_is_one_thread():
    settings = Settings(analysis_workers=1)
    assert settings.analysis_blas_threads == 1
    seen = blas_threads_in_worker(settings)
    assert seen and all(n == 1 for n in seen), seen


def test_the_app_process_is_limited_at_start():
    """workers.start (the app's start-up, on the main thread under uvicorn) limits this
    process too: analyses run here when ANALYSIS_WORKERS is 0."""
    with threadpool_limits(4):  # whatever it was, start() sets it; restored after
        workers.start(Settings(analysis_workers=0, analysis_blas_threads=1))
        seen = [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]
    assert seen and all(n == 1 for n in seen), seen


@pytest.mark.parametrize(("setting", "threads"), [(None, 1), ("2", 2)])
def test_importing_app_sets_the_blas_environment_before_numpy(setting, threads):
    """A fresh interpreter that imports app, then numpy, starts numpy's BLAS with
    ANALYSIS_BLAS_THREADS threads (1 unset; OpenBLAS caps it at the core count, 2 here)."""
    env = {k: v for k, v in os.environ.items() if k not in blas.ENV_VARS}
    env.pop(blas.SETTING, None)
    if setting is not None:
        env[blas.SETTING] = setting
    code = (
        "import app, numpy, threadpoolctl; "
        "print([i['num_threads'] for i in threadpoolctl.threadpool_info()])"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert json.loads(out.stdout) == [threads], out.stdout
