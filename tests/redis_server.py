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


@contextmanager
def redis_server(timeout: float = 30.0) -> Iterator[str]:
    """Start redis-server; yield its URL (database 0); stop it."""
    binary = shutil.which("redis-server") or shutil.which("redis-server", path="/usr/bin")
    if binary is None:
        pytest.fail("redis-server is not installed (apt-get install redis-server): the job "
                    "tests run against the Redis backend too")  # fmt: skip
    port = free_port()
    with tempfile.TemporaryDirectory(prefix="redis-") as folder:
        proc = subprocess.Popen(
            [binary, "--port", str(port), "--bind", "127.0.0.1", "--save", "",
             "--appendonly", "no", "--dir", folder],
            cwd=folder, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        try:
            deadline = time.monotonic() + timeout
            while not _answers(port):
                if proc.poll() is not None:
                    pytest.fail(f"redis-server exited ({proc.returncode}) at start")
                if time.monotonic() > deadline:
                    pytest.fail("redis-server did not answer PING")
                time.sleep(0.05)  # polling interval, not a wait for the condition
            yield f"redis://127.0.0.1:{port}/0"
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)


@pytest.fixture(scope="session")
def redis_url() -> Iterator[str]:
    """The session's Redis server (its URL)."""
    with redis_server() as url:
        yield url
