"""Where webhooks may go (app/services/webhooks_egress.py): every spelling of loopback,
link-local and metadata refused, plant-private ranges allowed, the operator's allow-list,
the address checked after DNS and connected to as checked (DNS rebinding), redirects not
followed, and one failure text for a closed, a silent, a non-HTTP and a TLS-less port."""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator
from ipaddress import ip_address, ip_network

import pytest
from pydantic import ValidationError

from app.config import Settings
from app.dynamics import ModelError
from app.services import webhooks_egress as egress
from tests.webhook_receiver import LOOPBACK, Receiver, receiving, until

ALLOW_LOOPBACK = [ip_network(n) for n in LOOPBACK]
BODY = b'{"event":"test"}'
HEADERS = {"Content-Type": "application/json", "X-Event-Id": "e1"}

#: loopback in every spelling a resolver or a URL parser accepts
LOOPBACK_SPELLINGS = [
    "127.0.0.1",
    "127.1",
    "127.0.1",
    "127.255.255.254",
    "0x7f000001",
    "0x7f.0.0.1",
    "2130706433",
    "0177.0.0.1",
    "017700000001",
    "[::1]",
    "[0:0:0:0:0:0:0:1]",
    "[::ffff:127.0.0.1]",
    "[::ffff:7f00:1]",
    "[64:ff9b::7f00:1]",
    "[2002:7f00:1::]",
    "localhost",
    "LOCALHOST.",
    "api.localhost",
]
LINK_LOCAL_AND_METADATA = [
    "169.254.1.1",
    "169.254.169.254",
    "0xa9fea9fe",
    "[::ffff:169.254.169.254]",
    "169.254.170.2",
    "[fe80::1]",
    "[fd00:ec2::254]",
    "100.100.100.200",
    "metadata.google.internal",
    "metadata.google.internal.",
]
OTHER_REFUSED = ["0.0.0.0", "0", "[::]", "224.0.0.1", "[ff02::1]", "240.0.0.1", "100.64.0.1"]
PLANT_PRIVATE = ["10.0.0.1", "172.16.5.4", "172.31.255.254", "192.168.1.20", "[fd12:3456::1]"]


def refused_at_registration(host: str, allowed=()) -> bool:
    try:
        egress.check_registration(f"http://{host}:8080/hook", list(allowed))
    except ModelError as err:
        (issue,) = err.issues
        assert issue.path == "url" and "WEBHOOK_ALLOWED_NETWORKS" in issue.rule
        return True
    return False


@pytest.mark.parametrize("host", LOOPBACK_SPELLINGS)
def test_every_loopback_spelling_is_refused(host):
    assert refused_at_registration(host)


@pytest.mark.parametrize("host", LINK_LOCAL_AND_METADATA + OTHER_REFUSED)
def test_link_local_metadata_and_special_addresses_are_refused(host):
    assert refused_at_registration(host)


PUBLIC = ["93.184.216.34", "[2606:4700::1]", "cmms.example"]


@pytest.mark.parametrize("host", PLANT_PRIVATE + PUBLIC)
def test_plant_private_and_public_addresses_are_allowed(host):
    assert not refused_at_registration(host)


@pytest.mark.parametrize("host", ["127.0.0.1", "127.1", "[::ffff:127.0.0.1]"])
def test_the_allow_list_lets_a_loopback_network_through(host):
    assert not refused_at_registration(host, ALLOW_LOOPBACK)
    assert refused_at_registration("[::1]", ALLOW_LOOPBACK)  # only the networks listed
    assert refused_at_registration("169.254.169.254", ALLOW_LOOPBACK)


def test_localhost_needs_both_loopback_networks():
    """localhost stands for 127.0.0.1 and ::1: every address must be allowed."""
    assert refused_at_registration("localhost", ALLOW_LOOPBACK)
    assert not refused_at_registration("localhost", [*ALLOW_LOOPBACK, ip_network("::1/128")])


@pytest.mark.parametrize(
    ("address", "kind"),
    [
        ("127.0.0.1", "loopback"),
        ("::ffff:127.0.0.1", "loopback"),
        ("::1", "loopback"),
        ("169.254.169.254", "cloud metadata"),
        ("fd00:ec2::254", "cloud metadata"),
        ("fe80::1", "link-local"),
        ("fe80::1%2", "link-local"),
        ("239.1.2.3", "multicast"),
        ("::", "unspecified"),
        ("255.255.255.255", "reserved"),
        ("192.0.2.1", "special-purpose"),
        ("10.9.8.7", None),
        ("fc00::1", None),
        ("8.8.8.8", None),
    ],
)
def test_refusal_names_the_kind(address, kind):
    assert egress.refusal(ip_address(address), []) == kind


# --------------------------------------------------------------------- at delivery


@pytest.fixture
def receiver() -> Iterator[Receiver]:
    with receiving() as r:
        yield r


@pytest.fixture
def connects(monkeypatch) -> list[tuple[str, int]]:
    """Every address a delivery connects to (the real connection still made)."""
    seen: list[tuple[str, int]] = []
    real = egress._connect

    def record(address: tuple[str, int], timeout: float) -> socket.socket:
        seen.append(address)
        return real(address, timeout)

    monkeypatch.setattr(egress, "_connect", record)
    return seen


def resolver(monkeypatch, *answers: list[str]) -> list[str]:
    """The resolver answers ``answers[0]`` first, then ``answers[1]``, … (the last one
    again after that); the names asked, in order."""
    asked: list[str] = []

    def fake(host: str, port: int) -> list[tuple[str, int]]:
        asked.append(host)
        return [(a, port) for a in answers[min(len(asked), len(answers)) - 1]]

    monkeypatch.setattr(egress, "_getaddrinfo", fake)
    return asked


def deliver(url: str, allowed=ALLOW_LOOPBACK, timeout: float = 5.0) -> egress.Outcome:
    return egress.deliver(url, BODY, HEADERS, list(allowed), timeout)


def test_a_name_resolving_to_loopback_is_refused_before_any_connection(monkeypatch, connects):
    resolver(monkeypatch, ["127.0.0.1"])
    got = deliver("http://innocent.example/hook", allowed=[])
    assert got == egress.Outcome(None, False, "refused: address not allowed", final=True)
    assert connects == []


def test_every_resolved_address_is_checked(monkeypatch, connects):
    resolver(monkeypatch, ["93.184.216.34", "::1"])
    assert deliver("http://two.example/hook", allowed=[]).error == egress.REFUSED
    assert connects == []


def test_dns_rebinding_connects_to_the_checked_address(monkeypatch, connects, receiver):
    """The name first answers the allowed receiver, then the metadata address: the one
    resolution is checked and connected to; the Host header keeps the name."""
    asked = resolver(monkeypatch, ["127.0.0.1"], ["169.254.169.254"])
    got = deliver(f"http://rebind.example:{receiver.port}/hook")
    assert got.ok and got.status_code == 200
    assert asked == ["rebind.example"]  # resolved once
    assert connects == [("127.0.0.1", receiver.port)]
    (req,) = receiver.requests
    assert req.headers["Host"] == f"rebind.example:{receiver.port}" and req.body == BODY


def test_dns_rebinding_from_public_to_loopback_never_reaches_loopback(monkeypatch, connects):
    resolver(monkeypatch, ["93.184.216.34"], ["127.0.0.1"])
    monkeypatch.setattr(egress, "_connect", _refuse_connect(connects))
    got = deliver("http://rebind.example/hook", allowed=[])
    assert got.error == egress.NO_ANSWER
    assert connects == [("93.184.216.34", 80)]  # the checked address, and only it


def _refuse_connect(seen: list[tuple[str, int]]):
    def connect(address: tuple[str, int], timeout: float) -> socket.socket:
        seen.append(address)
        raise ConnectionRefusedError(111, "Connection refused")

    return connect


def test_https_sends_the_url_host_as_tls_server_name(monkeypatch, connects):
    """The connection goes to the pinned address, and the TLS ClientHello names the URL's
    host (SNI, and the certificate is checked against it)."""
    listener = socket.create_server(("127.0.0.1", 0))
    port = listener.getsockname()[1]
    hello: list[bytes] = []

    def serve() -> None:
        conn, _ = listener.accept()
        with conn:
            hello.append(conn.recv(4096))  # then close: the handshake fails

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    resolver(monkeypatch, ["127.0.0.1"])
    got = deliver(f"https://receiver.plant.example:{port}/hook")
    listener.close()
    assert got.error == egress.NO_ANSWER
    assert connects == [("127.0.0.1", port)]
    assert b"receiver.plant.example" in until(lambda: hello, timeout=10)[0]


def test_a_redirect_is_not_followed(receiver):
    with receiving() as elsewhere:
        receiver.codes = [302]
        receiver.location = elsewhere.url
        got = deliver(receiver.url)
        assert got == egress.Outcome(302, False, "HTTP 302 (redirects are not followed)")
        assert len(receiver.requests) == 1 and elsewhere.requests == []


def test_an_error_status_is_recorded_by_its_number_only(receiver):
    receiver.codes = [503]
    assert deliver(receiver.url) == egress.Outcome(503, False, "HTTP 503")


# ------------------------------------------------ one text for every kind of silence


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _answering(reply: bytes) -> tuple[socket.socket, int]:
    """A port that accepts, writes ``reply`` (b'': nothing) and closes."""
    listener = socket.create_server(("127.0.0.1", 0))

    def serve() -> None:
        try:
            conn, _ = listener.accept()
        except OSError:
            return
        with conn:
            conn.recv(4096)
            conn.sendall(reply)

    threading.Thread(target=serve, daemon=True).start()
    return listener, int(listener.getsockname()[1])


def test_closed_silent_and_non_http_ports_read_the_same():
    silent = socket.create_server(("127.0.0.1", 0))  # listens, never accepts or answers
    ssh, ssh_port = _answering(b"SSH-2.0-OpenSSH_9.6\r\n")
    mute, mute_port = _answering(b"")
    try:
        outcomes = {
            "closed": deliver(f"http://127.0.0.1:{_closed_port()}/hook"),
            "silent": deliver(f"http://127.0.0.1:{silent.getsockname()[1]}/", timeout=0.3),
            "not http": deliver(f"http://127.0.0.1:{ssh_port}/"),
            "closes at once": deliver(f"http://127.0.0.1:{mute_port}/"),
            "no TLS": deliver(f"https://127.0.0.1:{_answering(b'HTTP/1.1 200 OK')[1]}/"),
        }
    finally:
        for s in (silent, ssh, mute):
            s.close()
    assert {k: o.error for k, o in outcomes.items()} == dict.fromkeys(outcomes, egress.NO_ANSWER)
    assert all(o.status_code is None and not o.final for o in outcomes.values())


def test_a_name_that_does_not_resolve_is_retried_later(monkeypatch):
    def fail(host: str, port: int) -> list[tuple[str, int]]:
        raise socket.gaierror(socket.EAI_NONAME, "Name or service not known")

    monkeypatch.setattr(egress, "_getaddrinfo", fail)
    got = deliver("http://gone.example/hook")
    assert got == egress.Outcome(None, False, egress.NO_NAME, final=False)


def test_a_stored_url_that_is_no_longer_valid_is_refused_at_delivery(connects):
    got = deliver("http://example.com/\r\nhook")
    assert got == egress.Outcome(None, False, egress.BAD_URL, final=True) and connects == []


def test_the_allow_list_setting_reads_cidrs_and_names_itself_when_wrong():
    got = Settings(webhook_allowed_networks=" 127.0.0.1/8, ::1 ").webhook_allowed_networks
    assert got == [ip_network("127.0.0.0/8"), ip_network("::1/128")]
    assert Settings().webhook_allowed_networks == []
    with pytest.raises(ValidationError, match="webhook_allowed_networks"):
        Settings(webhook_allowed_networks="127.0.0.0/8,plant")
