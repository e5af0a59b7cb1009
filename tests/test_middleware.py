"""The middleware passes request bodies through in their chunks: an upload is never held
in memory there, and its size limit is enforced as the chunks go by."""

import asyncio
import concurrent.futures
import json

from app.middleware import BodyLimit, CancelOnDisconnect

CHUNK = b"x" * 1000


def _run(coro_fn) -> None:
    """Run an ASGI exchange in a thread of its own (the browser tests' Playwright keeps an
    event loop running in the main thread)."""
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        pool.submit(asyncio.run, coro_fn()).result()


def _streamed(chunks: int, pulled: list[int]):
    """An ASGI receive that yields ``chunks`` body chunks (no Content-Length), counting in
    ``pulled`` how many messages were taken from the client."""
    messages = [
        {"type": "http.request", "body": CHUNK, "more_body": k < chunks - 1} for k in range(chunks)
    ]

    async def receive():
        pulled.append(1)
        return messages.pop(0) if messages else {"type": "http.disconnect"}

    return receive


def _reading_app(got: list[tuple[dict, int]], pulled: list[int], status: int):
    """An ASGI app that reads the whole body (noting each message with the count of
    messages pulled from the client by then), then answers ``status``."""

    async def app(scope, receive, send):
        while True:
            message = await receive()
            got.append((message, len(pulled)))
            if message["type"] != "http.request" or not message.get("more_body"):
                break
        await send({"type": "http.response.start", "status": status, "headers": []})
        await send({"type": "http.response.body", "body": b"app's answer"})

    return app


def _scope(path: str = "/api/snapshots/1/measurements") -> dict:
    return {"type": "http", "method": "POST", "path": path, "headers": []}


def test_body_passes_through_in_chunks_not_buffered():
    """The app gets each chunk as the client sends it: when it holds the first chunk only
    one message has been taken from the client (BodyLimit and CancelOnDisconnect
    buffered the whole body before)."""
    pulled: list[int] = []
    seen: list[tuple[dict, int]] = []
    sent: list[dict] = []

    async def send(message):
        sent.append(message)

    app = _reading_app(seen, pulled, 201)
    stack = BodyLimit(CancelOnDisconnect(app), max_bytes=2048, upload_bytes=10**6)
    _run(lambda: stack(_scope(), _streamed(20, pulled), send))
    assert [len(m["body"]) for m, _ in seen] == [1000] * 20
    assert [p for _, p in seen] == list(range(1, 21))  # one chunk pulled per chunk read
    assert sent[0]["status"] == 201


def test_limit_enforced_while_streaming_without_content_length():
    """A body with no Content-Length passing MAX_UPLOAD_BYTES: the app is told the client
    went away after the chunk that passes the limit (it never reads more), its own answer
    is dropped, and the client gets a 413 naming the limit and its setting."""
    pulled: list[int] = []
    got: list[tuple[dict, int]] = []
    app = _reading_app(got, pulled, 400)
    sent: list[dict] = []

    async def send(message):
        sent.append(message)

    _run(
        lambda: BodyLimit(app, max_bytes=1024, upload_bytes=5500)(
            _scope(), _streamed(100, pulled), send
        )
    )
    assert [m["type"] for m, _ in got] == ["http.request"] * 5 + ["http.disconnect"]
    assert len(pulled) == 6  # the sixth chunk passed 5500 bytes: nothing read after it
    assert sent[0]["status"] == 413 and len(sent) == 2
    body = json.loads(sent[1]["body"])
    assert body["error"] == "too_large"
    assert "exceeds the limit of 5500 bytes (MAX_UPLOAD_BYTES)" in body["message"]
