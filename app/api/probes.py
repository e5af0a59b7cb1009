"""Short database and queue reads that every request needs (its key, health): on threads of
their own, never on the event loop, and never queued behind the analyses in the shared
thread pool."""

from __future__ import annotations

import asyncio
import functools
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any, TypeVar

_T = TypeVar("_T")

#: Threads for the probes: each read is about a millisecond; a database that hangs holds a
#: thread until its connect or statement timeout, so the event loop still answers.
PROBES = ThreadPoolExecutor(max_workers=8, thread_name_prefix="probe")


async def off_loop(call: Callable[..., _T], *args: Any) -> _T:
    """``call(*args)`` on a probe thread, awaited."""
    loop = asyncio.get_running_loop()
    return await loop.run_in_executor(PROBES, functools.partial(call, *args))
