"""Webhooks against a local receiver (http.server in a thread): the signature verifies,
a 500 is retried with backoff, the attempts are bounded and all recorded, nothing is sent
when the status does not change, admin only, and only http(s) URLs."""

from __future__ import annotations

import hashlib
import hmac
import json
from collections.abc import Iterator

import pytest

from app.services import webhooks_outbox
from tests.conftest import _role_client, make_client
from tests.webhook_receiver import LOOPBACK, WAIT_S, Receiver, receiving

from .test_alarms import limit, run_at, status


@pytest.fixture
def receiver() -> Iterator[Receiver]:
    with receiving() as r:
        yield r


@pytest.fixture
def hclient(tmp_path):
    # backoff 10 ms (then 20, 40 …): the retry path without slow tests; 3 attempts
    with make_client(
        tmp_path,
        webhook_backoff_s=0.01,
        webhook_max_attempts=3,
        webhook_allowed_networks=LOOPBACK,
    ) as c:
        yield c


def add_hook(client, url, machine_id=1):
    r = client.post("/api/webhooks", json={"url": url, "machine_id": machine_id})
    assert r.status_code == 201, r.text
    return r.json()


def deliveries(client, hook_id):
    assert webhooks_outbox.wait_idle(WAIT_S)
    r = client.get(f"/api/webhooks/{hook_id}/deliveries")
    assert r.status_code == 200
    return r.json()


def test_a_status_change_is_signed_and_sent_once(hclient, receiver):
    hook = add_hook(hclient, receiver.url)
    assert len(hook["secret"]) == 64 and "secret" not in hclient.get("/api/webhooks").json()[0]
    run_at(hclient, 6.0)  # zone D: ok → alarm
    (d,) = deliveries(hclient, hook["id"])
    (got,) = receiver.requests
    headers, body = got.headers, got.body
    # the receiver's check: HMAC-SHA256 of the raw body with the hook's secret
    expected = "sha256=" + hmac.new(hook["secret"].encode(), body, hashlib.sha256).hexdigest()
    assert hmac.compare_digest(headers["X-Signature-256"], expected)
    event = json.loads(body)
    assert event["event"] == "machine.status_changed" and event["machine"]["id"] == 1
    assert (event["previous_status"], event["status"]) == ("ok", "alarm")
    assert event["reasons"][0]["kind"] == "severity" and "mm/s" in event["reasons"][0]["text"]
    assert headers["X-Webhook-Delivery"] == event["event_id"] == d["event_id"]
    assert d["attempt"] == 1 and d["ok"] and d["status_code"] == 200 and d["body"] == body.decode()
    # the same status again (a read, a second bad record): nothing sent
    assert status(hclient)["status"] == "alarm"
    run_at(hclient, 7.0)
    assert len(deliveries(hclient, hook["id"])) == 1 and len(receiver.requests) == 1
    # back to ok: a second event
    limit(hclient, "severity", "*", 10.0, 20.0)
    ds = deliveries(hclient, hook["id"])
    assert len(ds) == 2 and len(receiver.requests) == 2
    second = json.loads(receiver.requests[1].body)
    assert (second["previous_status"], second["status"]) == ("alarm", "ok")
    assert second["reasons"] == []


def test_a_500_is_retried_and_every_attempt_recorded(hclient, receiver):
    hook = add_hook(hclient, receiver.url)
    receiver.codes = [500]
    run_at(hclient, 6.0)
    ds = deliveries(hclient, hook["id"])
    assert [(d["attempt"], d["status_code"], d["ok"]) for d in ds] == [
        (1, 500, False),
        (2, 200, True),
    ]
    assert "500" in ds[0]["error"] and ds[1]["error"] == ""
    assert ds[0]["event_id"] == ds[1]["event_id"]
    first, again = receiver.requests
    h1, h2 = first.headers, again.headers
    assert first.body == again.body and h1["X-Signature-256"] == h2["X-Signature-256"]
    assert h1["X-Event-Id"] == h2["X-Event-Id"] == ds[0]["event_id"]
    assert (h1["X-Webhook-Attempt"], h2["X-Webhook-Attempt"]) == ("1", "2")


def test_attempts_are_bounded(hclient, receiver):
    hook = add_hook(hclient, receiver.url)
    receiver.codes = [500, 503, 502, 500]
    run_at(hclient, 6.0)
    ds = deliveries(hclient, hook["id"])
    assert [(d["attempt"], d["status_code"], d["ok"]) for d in ds] == [
        (1, 500, False),
        (2, 503, False),
        (3, 502, False),
    ]
    assert len(receiver.requests) == 3  # WEBHOOK_MAX_ATTEMPTS = 3


def test_an_unreachable_receiver_is_recorded(hclient, receiver):
    url = receiver.url
    receiver.close()  # nobody listens there now
    hook = add_hook(hclient, url)
    run_at(hclient, 6.0)
    ds = deliveries(hclient, hook["id"])
    assert len(ds) == 3 and all(d["status_code"] is None and not d["ok"] for d in ds)
    assert all(d["error"] == "delivery failed: no answer from the receiver" for d in ds)


def test_hooks_of_other_machines_are_not_called_and_global_ones_are(hclient, receiver):
    fd3 = hclient.get("/api/machines/1").json()["definition"]
    other = hclient.post("/api/machines", json={**fd3, "name": "other"}).json()["id"]
    mine = add_hook(hclient, receiver.url, machine_id=other)
    everyone = add_hook(hclient, receiver.url, machine_id=None)
    run_at(hclient, 6.0)  # machine 1
    assert deliveries(hclient, mine["id"]) == []
    assert len(deliveries(hclient, everyone["id"])) == 1


@pytest.mark.parametrize(
    ("url", "rule"),
    [
        ("ftp://example.com/hook", "http:// or https://"),
        ("file:///etc/passwd", "http:// or https://"),
        ("javascript:alert(1)//x", "http:// or https://"),
        ("http://user:pw@example.com/hook", "user info"),
        ("http://user@example.com/hook", "user info"),
        ("http://@example.com/hook", "user info"),
        ("http://example.com\\@10.0.0.1/hook", "user info"),
        ("http:///nohost", "must name a host"),
        ("https://example.com/hook#frag", "fragment"),
        ("http://example.com/hook\r\nX-Injected: 1", "control characters"),
        ("http://example.com/hook\r\n", "control characters"),
        ("http://example.com/\nhook", "control characters"),
        ("http://example.com/hook\x00", "control characters"),
        ("http://example.com/\thook", "control characters"),
        ("http://example.com/hook\x7f", "control characters"),
        ("http://example.com/\x1bhook", "control characters"),
        ("http://exa\rmple.com/hook", "control characters"),
        ("http://example.com/a hook", "spaces"),
        ("http://example.com:99999/hook", "port"),
    ],
)
def test_only_clean_http_urls_are_accepted(hclient, url, rule):
    r = hclient.post("/api/webhooks", json={"url": url})
    assert r.status_code == 422, r.text
    (detail,) = r.json()["detail"]
    assert detail["path"] == "url" and rule in detail["rule"], detail
    assert hclient.get("/api/webhooks").json() == []


@pytest.mark.parametrize(
    "host",
    [
        "127.0.0.1",
        "127.1",
        "0x7f000001",
        "2130706433",
        "0177.0.0.1",
        "[::1]",
        "[::ffff:127.0.0.1]",
        "localhost",
        "169.254.169.254",
        "[fe80::1]",
        "[fd00:ec2::254]",
        "metadata.google.internal",
        "0.0.0.0",
    ],
)
def test_refused_addresses_are_a_422_on_url_and_write_nothing(client, host):
    """Without WEBHOOK_ALLOWED_NETWORKS: loopback, link-local and metadata addresses
    named in the URL are refused at registration (delivery checks the resolved ones)."""
    r = client.post("/api/webhooks", json={"url": f"http://{host}:8080/hook"})
    assert r.status_code == 422, r.text
    (detail,) = r.json()["detail"]
    assert detail["path"] == "url" and "WEBHOOK_ALLOWED_NETWORKS" in detail["rule"]
    assert client.get("/api/webhooks").json() == []


@pytest.mark.parametrize(
    "url",
    [
        "http://10.1.2.3/hook",
        "https://172.16.0.9:8443/hook",
        "http://192.168.10.20/hook?plant=1",
        "http://[fd12:3456::1]/hook",
        "https://cmms.plant.example/hook",
    ],
)
def test_plant_private_addresses_and_names_are_accepted(client, url):
    r = client.post("/api/webhooks", json={"url": url})
    assert r.status_code == 201, r.text
    assert r.json()["url"] == url


def test_a_change_is_stored_before_it_is_sent_and_a_restart_sends_it(tmp_path, receiver):
    """The event is written with the status change; with no dispatcher running nothing is
    sent and the event stays pending; the next start of the app sends it."""
    settings = {"webhook_allowed_networks": LOOPBACK, "webhook_backoff_s": 0.01}
    with make_client(tmp_path, **settings) as first:
        first.app.state.webhooks.stop()  # as if the process died before sending
        hook = add_hook(first, receiver.url)
        run_at(first, 6.0)  # ok → alarm
        assert first.get(f"/api/webhooks/{hook['id']}/deliveries").json() == []
        assert receiver.requests == []
    with make_client(tmp_path, **settings) as second:  # the same database
        (d,) = deliveries(second, hook["id"])
        assert d["ok"] and d["attempt"] == 1
        (got,) = receiver.requests
        assert got.headers["X-Event-Id"] == d["event_id"]


def test_webhooks_are_admin_only(hclient, receiver):
    eng = _role_client(hclient, "engineer")
    assert eng.post("/api/webhooks", json={"url": receiver.url}).status_code == 403
    assert eng.get("/api/webhooks").status_code == 403
    hook = add_hook(hclient, receiver.url)
    assert eng.get(f"/api/webhooks/{hook['id']}/deliveries").status_code == 403
    assert eng.delete(f"/api/webhooks/{hook['id']}").status_code == 403
    assert hclient.delete(f"/api/webhooks/{hook['id']}").status_code == 204
    assert hclient.get(f"/api/webhooks/{hook['id']}/deliveries").status_code == 404
    r = hclient.post("/api/webhooks", json={"url": receiver.url, "machine_id": 99})
    assert r.status_code == 404


def test_an_identification_that_finds_wear_notifies_without_a_status_read(hclient, receiver):
    """The status is re-judged when an identification is stored, so a factor limit's alarm
    reaches the hook at once (no one has to read the status or the fleet first); an
    identification that changes nothing sends nothing."""
    from .test_alarms import _identified_worn_snapshot

    limit(hclient, "factor", "isolator", 0.85, 0.75)  # the limit alone: no data yet, ok
    hook = add_hook(hclient, receiver.url)
    sid = _identified_worn_snapshot(hclient)  # isolators at 70 % ≤ 75 %: alarm
    (d,) = deliveries(hclient, hook["id"])
    event = json.loads(d["body"])
    assert (event["previous_status"], event["status"]) == ("ok", "alarm")
    assert event["reasons"][0]["kind"] == "factor"
    # the same identification again: still alarm, nothing more sent
    again = hclient.post("/api/machines/1/identify", json={"snapshot": sid})
    assert again.status_code == 200
    assert len(deliveries(hclient, hook["id"])) == 1
