"""A local webhook receiver for tests (http.server in a thread on 127.0.0.1), and a poll
with a deadline for what the dispatcher does in the background."""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import TypeVar

from tests.live_server import poll

#: the receivers listen on loopback, refused unless an operator allows it
LOOPBACK = ["127.0.0.0/8"]
WAIT_S = 60.0

T = TypeVar("T")


@dataclass
class Received:
    path: str
    headers: dict[str, str]
    body: bytes


class Receiver:
    """Records each POST and answers the next code of ``codes`` (then 200); a 3xx with
    ``Location: location``."""

    def __init__(self) -> None:
        self.requests: list[Received] = []
        self.codes: list[int] = []
        self.location = "http://127.0.0.1:9/elsewhere"
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:
                body = self.rfile.read(int(self.headers["Content-Length"]))
                outer.requests.append(Received(self.path, dict(self.headers), body))
                code = outer.codes.pop(0) if outer.codes else 200
                self.send_response(code)
                if 300 <= code < 400:
                    self.send_header("Location", outer.location)
                self.send_header("Content-Length", "0")
                self.end_headers()

            def log_message(self, *args: object) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.port = int(self.server.server_address[1])
        self.url = f"http://127.0.0.1:{self.port}/hook"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


@contextmanager
def receiving() -> Iterator[Receiver]:
    r = Receiver()
    try:
        yield r
    finally:
        r.close()


def until(probe: Callable[[], T], timeout: float = WAIT_S) -> T:
    """``probe()``'s first truthy value, polled until ``timeout`` s (:func:`poll`)."""
    return poll(probe, str(probe), timeout)  # type: ignore[no-any-return]  (poll: Any)
