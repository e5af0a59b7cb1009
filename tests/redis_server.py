"""A real Redis server for the job tests: Debian's ``redis-server`` on a free port, in a
temporary folder, no persistence; stopped at the end of the session. A missing
redis-server fails the tests that need it (CI installs it), it never skips them."""

from __future__ import annotations

import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager

import pytest

from tests.live_server import free_port


def _answers(port: int) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=1) as s:
            s.sendall(b"PING\r\n")
            return s.recv(16).startswith(b"+PONG")
    except OSError:
        return False


class RedisProcess:
    """redis-server on ``port`` in ``folder``, stopped and started again on demand (with
    ``appendonly``, its data survive a restart, as compose's Redis)."""

    def __init__(self, folder: str, port: int, appendonly: bool = False) -> None:
        binary = shutil.which("redis-server") or shutil.which("redis-server", path="/usr/bin")
        if binary is None:
            pytest.fail("redis-server is not installed (apt-get install redis-server): the "
                        "job tests run against the Redis backend too")  # fmt: skip
        self.argv = [binary, "--port", str(port), "--bind", "127.0.0.1", "--save", "",
                     "--appendonly", "yes" if appendonly else "no", "--dir", folder]  # fmt: skip
        self.folder, self.port = folder, port
        self.url = f"redis://127.0.0.1:{port}/0"
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self, timeout: float = 30.0) -> None:
        self.proc = subprocess.Popen(
            self.argv, cwd=self.folder, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        deadline = time.monotonic() + timeout
        while not _answers(self.port):
            if self.proc.poll() is not None:
                pytest.fail(f"redis-server exited ({self.proc.returncode}) at start")
            if time.monotonic() > deadline:
                pytest.fail("redis-server did not answer PING")
            time.sleep(0.05)  # polling interval, not a wait for the condition

    def stop(self) -> None:
        if self.proc is None:
            return
        self.proc.terminate()  # SIGTERM: Redis writes its append-only file and exits
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
        self.proc = None


@contextmanager
def redis_process(appendonly: bool = False) -> Iterator[RedisProcess]:
    """A started RedisProcess on a free port in a temporary folder; stopped at the end."""
    with tempfile.TemporaryDirectory(prefix="redis-") as folder:
        server = RedisProcess(folder, free_port(), appendonly)
        server.start()
        try:
            yield server
        finally:
            server.stop()


@contextmanager
def redis_server() -> Iterator[str]:
    """Start redis-server; yield its URL (database 0); stop it."""
    with redis_process() as server:
        yield server.url


@pytest.fixture(scope="session")
def redis_url() -> Iterator[str]:
    """The session's Redis server (its URL)."""
    with redis_server() as url:
        yield url
