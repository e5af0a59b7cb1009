"""Uploaded files on disk: each multipart file copied, in chunks and off the event loop,
to a temporary file of its own, whose path goes to the parser (a worker process). The
request's body is never held in memory: Starlette's multipart parser spools each file
(beyond 1 MB) to disk as it arrives, and the middleware passes the body through in its
chunks, counting them against MAX_UPLOAD_BYTES."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import AsyncIterator, Sequence
from contextlib import asynccontextmanager
from pathlib import Path
from typing import BinaryIO

from fastapi import UploadFile
from fastapi.concurrency import run_in_threadpool

#: Bytes copied at a time from the multipart spool to the parser's file.
COPY_CHUNK_BYTES = 1 << 20


def _copy(source: BinaryIO, target: Path) -> None:
    source.seek(0)
    with target.open("wb") as out:
        shutil.copyfileobj(source, out, COPY_CHUNK_BYTES)


@asynccontextmanager
async def spooled(
    files: Sequence[UploadFile], default: str = "files[{k}]"
) -> AsyncIterator[list[tuple[str, Path]]]:
    """``(name, path)`` of each uploaded file (``default``: the name of a file sent
    without one, ``{k}`` its 0-based position, ``{n}`` its 1-based one), in a temporary
    folder removed afterwards."""
    folder = Path(await run_in_threadpool(tempfile.mkdtemp, prefix="upload-"))
    try:
        out = []
        for k, f in enumerate(files):
            path = folder / f"{k}.dat"
            await run_in_threadpool(_copy, f.file, path)
            out.append((f.filename or default.format(k=k, n=k + 1), path))
        yield out
    finally:
        await run_in_threadpool(shutil.rmtree, folder, True)
