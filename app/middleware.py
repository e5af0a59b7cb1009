"""Pure ASGI middleware: trusted hosts, security headers, request-body and response size
limits, cancellation of the analysis when the client goes, and a Server-Timing header."""

from __future__ import annotations

import asyncio
import json
import re
import threading
import time
from collections.abc import Sequence

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.services.workers import CANCEL


def _error(
    status: int,
    code: str,
    message: str,
    rule: str | None = None,
    headers: tuple[tuple[bytes, bytes], ...] = (),
    path: str = "",
) -> tuple[Message, Message]:
    """The start and body messages of an error answer in the project's format."""
    body = json.dumps(
        {"error": code, "message": message, "detail": [{"path": path, "rule": rule or message}]}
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


# The page loads only its own scripts (no inline script, no eval: Plotly's bundle draws the
# SVG traces without either; the browser tests collect any violation). Styles may be inline:
# Plotly, Swagger UI and ReDoc set style attributes and insert <style> elements.
CONTENT_SECURITY_POLICY = "; ".join(
    [
        "default-src 'self'",
        "script-src 'self'",
        "style-src 'self' 'unsafe-inline'",
        "img-src 'self' data: blob:",
        "font-src 'self' data:",
        "connect-src 'self'",
        "worker-src 'self' blob:",
        "object-src 'none'",
        "base-uri 'none'",
        "form-action 'self'",
        "frame-ancestors 'none'",
    ]
)
SECURITY_HEADERS: list[tuple[bytes, bytes]] = [
    (b"content-security-policy", CONTENT_SECURITY_POLICY.encode()),
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
    (b"cross-origin-opener-policy", b"same-origin"),
]


async def send_error(
    send: Send, status: int, code: str, rule: str, path: str = "", close: bool = False
) -> None:
    """An error answer in the project's ``{error, message, detail}`` form, from middleware."""
    message = f"{path}: {rule}" if path else rule
    extra = ((b"connection", b"close"),) if close else ()
    for part in _error(status, code, message, rule, extra, path):
        await send(part)


class TrustedHost:
    """Answer 400 unless the Host header names an allowed host (the port is ignored). A
    DNS-rebinding page reaches the server under the attacker's host name, so it is refused.
    ``*`` allows any host, ``*.example.com`` the subdomains of example.com."""

    def __init__(self, app: ASGIApp, allowed_hosts: Sequence[str]) -> None:
        self.app = app
        self.any = "*" in allowed_hosts
        self.exact = {h.lower() for h in allowed_hosts if not h.startswith("*")}
        self.suffixes = tuple(h[1:].lower() for h in allowed_hosts if h.startswith("*."))

    def allowed(self, host: str) -> bool:
        host = host.lower()
        # drop the port: [::1]:8000 → [::1], localhost:8000 → localhost
        host = host[: host.find("]") + 1] if host.startswith("[") else host.rsplit(":", 1)[0]
        return host in self.exact or (bool(self.suffixes) and host.endswith(self.suffixes))

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket") or self.any:
            await self.app(scope, receive, send)
            return
        host = next((v.decode("latin-1") for k, v in scope["headers"] if k == b"host"), "")
        if not self.allowed(host):
            await send_error(
                send, 400, "bad_host", f"host {host[:100]!r} is not served (ALLOWED_HOSTS)", "Host"
            )
            return
        await self.app(scope, receive, send)


#: HSTS for a service behind HTTPS (``COOKIE_SECURE`` on): a year, subdomains too
HSTS = (b"strict-transport-security", b"max-age=31536000; includeSubDomains")


class SecurityHeaders:
    """CSP, nosniff, frame and referrer policy on every response, errors and files too;
    with ``hsts`` (the service is behind HTTPS) also Strict-Transport-Security."""

    def __init__(self, app: ASGIApp, hsts: bool = False) -> None:
        self.app = app
        self.headers = [*SECURITY_HEADERS, HSTS] if hsts else SECURITY_HEADERS

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                names = {k.lower() for k, _ in message.get("headers", [])}
                extra = [(k, v) for k, v in self.headers if k not in names]
                message = {**message, "headers": [*message.get("headers", []), *extra]}
            await send(message)

        await self.app(scope, receive, with_headers)


class BodyLimit:
    """Answer 413, naming the limit and its setting, when a request body exceeds
    ``max_bytes`` (``upload_bytes`` on the upload paths). A declared Content-Length over
    the limit is refused at once; otherwise the body passes through in its chunks,
    counted as they go (nothing is buffered here: an upload streams to the multipart
    parser's spool files). Past the limit the app is told the client went away and its
    answer is replaced by the 413."""

    def __init__(
        self,
        app: ASGIApp,
        max_bytes: int,
        upload_bytes: int | None = None,
        upload_paths: str = r"/api/snapshots/\d+/(measurements|running)",
    ) -> None:
        self.app = app
        self.max_bytes = max_bytes
        # file uploads (measured data) have their own limit, MAX_UPLOAD_BYTES
        self.upload_bytes = upload_bytes if upload_bytes is not None else max_bytes
        self.upload_paths = re.compile(upload_paths)

    async def _reject(self, send: Send, size: str, limit: int, name: str) -> None:
        for message in _error(
            413,
            "too_large",
            f"request body of {size} bytes exceeds the limit of {limit} bytes ({name})",
            f"at most {limit} bytes ({name})",
            ((b"connection", b"close"),),
        ):
            await send(message)

    def _declared(self, scope: Scope) -> int:
        for header, value in scope["headers"]:
            if header == b"content-length":
                try:
                    return int(value)
                except ValueError:
                    return 0
        return 0

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        upload = scope["method"] == "POST" and self.upload_paths.fullmatch(scope["path"])
        limit = self.upload_bytes if upload else self.max_bytes
        name = "MAX_UPLOAD_BYTES" if upload else "MAX_REQUEST_BYTES"
        declared = self._declared(scope)
        if declared > limit:
            await self._reject(send, str(declared), limit, name)
            return
        size = 0
        over = False

        async def counted() -> Message:
            nonlocal size, over
            if over:
                return {"type": "http.disconnect"}
            message = await receive()
            if message["type"] == "http.request":
                size += len(message.get("body", b""))
                if size > limit:
                    over = True
                    return {"type": "http.disconnect"}
            return message

        async def unless_over(message: Message) -> None:
            if not over:
                await send(message)

        try:
            await self.app(scope, counted, unless_over)
        except Exception:
            if not over:
                raise
        if over:
            await self._reject(send, f"more than {limit}", limit, name)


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
    disconnects, so that its analysis's worker process is stopped. The body's first chunk
    is read first; the rest passes through as the app reads it (an upload is not held
    here), and once the whole body is in, a watcher waits for ``http.disconnect`` while
    the app runs."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        cancel = threading.Event()
        gone = asyncio.Event()
        watcher: asyncio.Task[None] | None = None

        def ended(message: Message) -> bool:
            """Whether ``message`` ends the body; a disconnect sets the cancel event."""
            if message["type"] == "http.disconnect":
                cancel.set()
                gone.set()
                return True
            return not message.get("more_body", False)

        async def watch() -> None:
            while not gone.is_set():
                if (await receive())["type"] == "http.disconnect":
                    cancel.set()
                    gone.set()

        first = await receive()
        pending: list[Message] = [first]
        body_done = ended(first)

        async def relay() -> Message:
            nonlocal body_done, watcher
            if pending:
                message = pending.pop(0)
            elif not body_done:
                message = await receive()
                body_done = ended(message)
            else:
                await gone.wait()
                return {"type": "http.disconnect"}
            if body_done and watcher is None and not gone.is_set() and not pending:
                watcher = asyncio.create_task(watch())
            return message

        if body_done and not gone.is_set():
            watcher = asyncio.create_task(watch())
        token = CANCEL.set(cancel)
        try:
            await self.app(scope, relay, send)
        finally:
            CANCEL.reset(token)
            if watcher is not None:
                watcher.cancel()
