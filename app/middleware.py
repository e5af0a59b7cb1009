"""Pure ASGI middleware: request-body size limit, response size limit, cancellation of the
analysis when the client goes, and a Server-Timing header."""

from __future__ import annotations

import asyncio
import json
import threading
import time

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.services.workers import CANCEL


def _error(
    status: int,
    code: str,
    message: str,
    rule: str | None = None,
    headers: tuple[tuple[bytes, bytes], ...] = (),
) -> tuple[Message, Message]:
    """The start and body messages of an error answer in the project's format."""
    body = json.dumps(
        {"error": code, "message": message, "detail": [{"path": "", "rule": rule or message}]}
    ).encode()
    start: Message = {
        "type": "http.response.start",
        "status": status,
        "headers": [
            (b"content-type", b"application/json"),
            (b"content-length", str(len(body)).encode()),
            *headers,
        ],
    }
    return start, {"type": "http.response.body", "body": body}


class BodyLimit:
    """Answer 413, naming the limit, when a request body exceeds ``max_bytes``. The body is
    read here (it is small by construction) and replayed to the app."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def _reject(self, send: Send, size: str) -> None:
        for message in _error(
            413,
            "too_large",
            f"request body of {size} bytes exceeds the limit of {self.max_bytes} bytes "
            "(MAX_REQUEST_BYTES)",
            f"at most {self.max_bytes} bytes (MAX_REQUEST_BYTES)",
            ((b"connection", b"close"),),
        ):
            await send(message)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope["headers"]:
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = 0
                if declared > self.max_bytes:
                    await self._reject(send, str(declared))
                    return
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":
                break
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_bytes:
                await self._reject(send, f"more than {self.max_bytes}")
                return
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


class ServerTiming:
    """Adds ``Server-Timing: app;dur=<ms>``: time from request to response start."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start = time.perf_counter()

        async def timed(message: Message) -> None:
            if message["type"] == "http.response.start":
                ms = (time.perf_counter() - start) * 1e3
                headers = list(message.get("headers", []))
                headers.append((b"server-timing", f"app;dur={ms:.3f}".encode()))
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, timed)


class ResponseLimit:
    """Answer 422 naming MAX_RESPONSE_BYTES instead of a response body larger than
    ``max_bytes`` (the app's responses state their Content-Length; a streamed one is cut
    off when it passes the limit)."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        refused = False

        async def limited(message: Message) -> None:
            nonlocal refused
            if refused:
                return
            if message["type"] == "http.response.start":
                length = dict(message.get("headers", [])).get(b"content-length")
                if length is not None and int(length) > self.max_bytes:
                    refused = True
                    for m in _error(
                        422,
                        "limit_exceeded",
                        f"the answer of {int(length)} bytes exceeds the limit of "
                        f"{self.max_bytes} bytes (MAX_RESPONSE_BYTES): ask for less "
                        "(fewer samples, points, speeds or DOFs)",
                    ):
                        await send(m)
                    return
            await send(message)

        await self.app(scope, receive, limited)


class CancelOnDisconnect:
    """Give each request a cancel event (workers.CANCEL) that is set when its client
    disconnects, so that its analysis's worker process is stopped. The body is read first;
    a watcher then waits for ``http.disconnect`` while the app runs."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        messages: list[Message] = []
        while True:
            message = await receive()
            messages.append(message)
            if message["type"] != "http.request" or not message.get("more_body", False):
                break
        cancel = threading.Event()
        gone = asyncio.Event()
        if messages[-1]["type"] == "http.disconnect":
            cancel.set()
            gone.set()

        async def watch() -> None:
            while not gone.is_set():
                if (await receive())["type"] == "http.disconnect":
                    cancel.set()
                    gone.set()

        async def replay() -> Message:
            if messages:
                return messages.pop(0)
            await gone.wait()
            return {"type": "http.disconnect"}

        watcher = asyncio.create_task(watch()) if not gone.is_set() else None
        token = CANCEL.set(cancel)
        try:
            await self.app(scope, replay, send)
        finally:
            CANCEL.reset(token)
            if watcher is not None:
                watcher.cancel()
