"""Where a webhook may be sent, and the one POST of an attempt.

A URL is ``http`` or ``https`` with a host, no user info, no fragment and no control
characters or spaces (:func:`parse_url`, at registration and again at delivery). The
address is the authority, not the name: at delivery the host is resolved once, every
address it resolves to is checked (:func:`refusal`), and the connection goes to a checked
address (the Host header and the TLS server name stay the URL's host, and the certificate
is verified against it), so a name that re-resolves elsewhere between check and connect
(DNS rebinding) gains nothing. Refused unless listed in ``WEBHOOK_ALLOWED_NETWORKS``:
loopback, link-local, multicast, unspecified, reserved and cloud-metadata addresses and
every other non-global special range; the plant-private ranges (10/8, 172.16/12,
192.168/16, fc00::/7) are allowed, since the receivers live there. IPv4 addresses inside
IPv6 ones (mapped, NAT64, 6to4) are judged as the IPv4 address.

Every failure is told in a few fixed words (no OS error text, no TLS or parser detail),
so a delivery log does not tell an open port from a closed or a silent one.
"""

from __future__ import annotations

import http.client
import socket
import ssl
from collections.abc import Sequence
from dataclasses import dataclass
from ipaddress import IPv4Address, IPv4Network, IPv6Address, IPv6Network, ip_address, ip_network
from urllib.parse import urlsplit

from app.dynamics import ModelError

IPAddress = IPv4Address | IPv6Address
Network = IPv4Network | IPv6Network

NO_ANSWER = "delivery failed: no answer from the receiver"
REFUSED = "refused: address not allowed"
NO_NAME = "delivery failed: the host name did not resolve"
BAD_URL = "refused: URL not allowed"

#: allowed by default: the plant's own networks, where the receivers are
PLANT_PRIVATE: tuple[Network, ...] = tuple(
    ip_network(n) for n in ("10.0.0.0/8", "172.16.0.0/12", "192.168.0.0/16", "fc00::/7")
)
#: cloud instance-metadata endpoints (AWS, ECS, AWS IPv6, Alibaba, Oracle, Azure wireserver)
METADATA: frozenset[IPAddress] = frozenset(
    ip_address(a)
    for a in (
        "169.254.169.254",
        "169.254.170.2",
        "fd00:ec2::254",
        "100.100.100.200",
        "192.0.0.192",
        "168.63.129.16",
    )
)
#: names that mean a refused address whatever a resolver says (checked at registration)
KNOWN_NAMES: dict[str, tuple[str, ...]] = {
    "localhost": ("127.0.0.1", "::1"),
    "metadata.google.internal": ("169.254.169.254",),
    "metadata.goog": ("169.254.169.254",),
    "metadata": ("169.254.169.254",),
    "instance-data": ("169.254.169.254",),
    "instance-data.ec2.internal": ("169.254.169.254",),
}
NAT64 = ip_network("64:ff9b::/96")
#: the most of a receiver's answer read (the body is not used)
MAX_ANSWER_BYTES = 65536


@dataclass(frozen=True)
class Target:
    """A checked URL: scheme, ASCII host (IDNA), port, and the path with its query."""

    scheme: str
    host: str
    port: int
    path: str


@dataclass(frozen=True)
class Outcome:
    """One attempt: the HTTP status (None: no answer), ok (2xx), the recorded text, and
    ``final``: no retry can help (refused)."""

    status_code: int | None
    ok: bool
    error: str
    final: bool = False


def _bad(rule: str) -> ModelError:
    return ModelError.single("url", rule)


def parse_url(url: str) -> Target:
    """The URL's target; ModelError on ``url`` naming the rule broken."""
    if any(ord(c) < 0x20 or ord(c) == 0x7F for c in url):
        raise _bad("must not hold control characters (CR, LF, NUL, tab or any other)")
    if " " in url:
        raise _bad("must not hold spaces (percent-encode them as %20)")
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError:
        raise _bad("is not a valid URL (host or port)") from None
    if parts.scheme not in ("http", "https"):
        raise _bad("must be an http:// or https:// URL")
    if "@" in parts.netloc:
        raise _bad("must not hold user info (put credentials in the secret)")
    if not parts.hostname:
        raise _bad("must name a host")
    if "%" in parts.hostname:
        raise _bad("must not name an IPv6 zone (%…)")
    if parts.fragment or url.endswith("#"):
        raise _bad("must not have a #fragment")
    path = (parts.path or "/") + (f"?{parts.query}" if parts.query else "")
    if not path.isascii():
        raise _bad("path and query must be ASCII (percent-encode other characters)")
    try:
        host = parts.hostname.encode("idna").decode("ascii")
    except UnicodeError:
        raise _bad("has a host name that is not valid (IDNA)") from None
    return Target(parts.scheme, host, port or (443 if parts.scheme == "https" else 80), path)


def normalised(ip: IPAddress) -> IPAddress:
    """The address judged: an IPv4 address carried in IPv6 (mapped, NAT64, 6to4) as
    itself; an IPv6 scope dropped."""
    if isinstance(ip, IPv4Address):
        return ip
    if ip.scope_id:
        ip = IPv6Address(int(ip))
    if ip.ipv4_mapped is not None:
        return ip.ipv4_mapped
    if ip in NAT64:
        return IPv4Address(int(ip) & 0xFFFFFFFF)
    if ip.sixtofour is not None:
        return ip.sixtofour
    return ip


def refusal(ip: IPAddress, allowed: Sequence[Network]) -> str | None:
    """Why the address is refused (e.g. ``loopback``), None when it may be called."""
    ip = normalised(ip)
    if any(ip in net for net in allowed):
        return None
    if ip in METADATA:
        return "cloud metadata"
    for kind, flag in (
        ("loopback", ip.is_loopback),
        ("link-local", ip.is_link_local),
        ("multicast", ip.is_multicast),
        ("unspecified", ip.is_unspecified),
        ("reserved", ip.is_reserved),
    ):
        if flag:
            return kind
    if ip.is_global or any(ip in net for net in PLANT_PRIVATE):
        return None
    return "special-purpose"


def literal_addresses(host: str) -> list[IPAddress]:
    """The addresses a host stands for without asking DNS: an address in any spelling the
    system resolver accepts (127.1, 0x7f000001, 2130706433, 0177.0.0.1, ::ffff:7f00:1, …)
    or a known name (localhost, metadata.google.internal); [] for other names."""
    name = host.lower().rstrip(".")
    if name.endswith(".localhost"):
        name = "localhost"
    if name in KNOWN_NAMES:
        return [ip_address(a) for a in KNOWN_NAMES[name]]
    try:
        infos = socket.getaddrinfo(host, None, type=socket.SOCK_STREAM, flags=socket.AI_NUMERICHOST)
    except (OSError, UnicodeError):
        return []
    return [ip_address(info[4][0]) for info in infos]


def check_registration(url: str, allowed: Sequence[Network]) -> Target:
    """The URL's target if it is well formed and names no refused address literally;
    ModelError on ``url`` otherwise (delivery checks the resolved address again)."""
    target = parse_url(url)
    for ip in literal_addresses(target.host):
        kind = refusal(ip, allowed)
        if kind is not None:
            raise _bad(
                f"must not name this address ({kind}; WEBHOOK_ALLOWED_NETWORKS lists the "
                "networks an operator allows)"
            )
    return target


def _getaddrinfo(host: str, port: int) -> list[tuple[str, int]]:
    """(address, port) pairs the host resolves to: the one DNS query of an attempt."""
    infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    return [(str(info[4][0]), int(info[4][1])) for info in infos]


def resolve(host: str, port: int) -> list[IPAddress]:
    """Every address of the host, once (OSError: it did not resolve)."""
    seen: list[IPAddress] = []
    for address, _ in _getaddrinfo(host, port):
        ip = ip_address(address)
        if ip not in seen:
            seen.append(ip)
    return seen


def _connect(address: tuple[str, int], timeout: float) -> socket.socket:
    """A TCP connection to exactly this address (no name resolved)."""
    return socket.create_connection(address, timeout=timeout)


class _PinnedHTTP(http.client.HTTPConnection):
    """HTTP to the URL's host, connected to checked addresses only (tried in order)."""

    def __init__(self, host: str, port: int, addresses: list[IPAddress], timeout: float):
        super().__init__(host, port, timeout=timeout)
        self.addresses = addresses

    def connect(self) -> None:
        error: OSError = OSError("no address")
        for ip in self.addresses:
            try:
                self.sock = _connect((str(ip), self.port), float(self.timeout or 0) or 5.0)
                return
            except OSError as err:
                error = err
        raise error


class _PinnedHTTPS(_PinnedHTTP):
    """HTTPS likewise: TLS with the URL's host as server name, its certificate verified."""

    default_port = http.client.HTTPS_PORT

    def __init__(self, host: str, port: int, addresses: list[IPAddress], timeout: float):
        super().__init__(host, port, addresses, timeout)
        self.context = ssl.create_default_context()

    def connect(self) -> None:
        super().connect()
        self.sock = self.context.wrap_socket(self.sock, server_hostname=self.host)


def _post(
    target: Target, addresses: list[IPAddress], body: bytes, headers: dict[str, str], timeout: float
) -> Outcome:
    """One POST to the checked addresses; a 3xx is an answer, never followed."""
    kind = _PinnedHTTPS if target.scheme == "https" else _PinnedHTTP
    conn = kind(target.host, target.port, addresses, timeout)
    try:
        conn.request("POST", target.path, body=body, headers=headers)
        with conn.getresponse() as res:
            res.read(MAX_ANSWER_BYTES)
            code = int(res.status)
    except (OSError, http.client.HTTPException, ValueError):
        # refused, reset, timed out, TLS, not HTTP: one text, so no port is told apart
        return Outcome(None, False, NO_ANSWER)
    finally:
        conn.close()
    if 200 <= code < 300:
        return Outcome(code, True, "")
    if 300 <= code < 400:
        return Outcome(code, False, f"HTTP {code} (redirects are not followed)")
    return Outcome(code, False, f"HTTP {code}")


def deliver(
    url: str, body: bytes, headers: dict[str, str], allowed: Sequence[Network], timeout: float
) -> Outcome:
    """One attempt: the URL checked, its host resolved once, every address checked, the
    POST sent to a checked address."""
    try:
        target = parse_url(url)
    except ModelError:
        return Outcome(None, False, BAD_URL, final=True)
    try:
        addresses = resolve(target.host, target.port)
    except (OSError, UnicodeError, ValueError):
        return Outcome(None, False, NO_NAME)
    if not addresses or any(refusal(ip, allowed) is not None for ip in addresses):
        return Outcome(None, False, REFUSED, final=True)
    return _post(target, addresses, body, headers, timeout)
