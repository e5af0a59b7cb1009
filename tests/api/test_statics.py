"""Static deflection and forces into the floor through the API: the core's numbers, the
documented models, 422s naming the field and writing nothing."""

import json

import pytest

from app.dynamics import load_preset
from app.dynamics.static import static_deflection
from app.dynamics.transmitted import transmitted_forces
from app.schemas.statics import StaticResultOut, TransmittedResultOut
from tests.api_helpers import db_state

G = 9.80665


def _block(kz: float = 2.5e5, kxy: float = 1e5, **element: object) -> dict:
    elements = [
        {"name": f"iso-{i + 1}", "body_a": "frame", "point_a": [0.4 * sx, 0.3 * sy, 0.0],
         "stiffness": [kxy, kxy, kz], "damping": [50.0, 50.0, 50.0], **element}
        for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])
    ]  # fmt: skip
    return {
        "name": "Block on isolators",
        "bodies": [{"name": "frame", "mass": 120.0,
                    "inertia": [[10, 0, 0], [0, 12, 0], [0, 0, 15]]}],
        "elements": elements,
    }  # fmt: skip


def _create(client, definition: dict) -> int:
    r = client.post("/api/machines", json=definition)
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def test_static_default_gravity_four_isolators(client):
    mid = _create(client, _block())
    for body in (None, {}, {"gravity_m_s2": [0, 0, -G]}):
        r = client.post(f"/api/machines/{mid}/static", json=body)
        assert r.status_code == 200, r.text
        doc = StaticResultOut.model_validate(r.json())
        # 6 × 6 solve: rounding ~1e-15 relative
        assert doc.bodies[0].displacement[2] == pytest.approx(-120 * G / (4 * 2.5e5), rel=1e-12)
        assert [e.force_n[2] for e in doc.elements] == pytest.approx([-120 * G / 4] * 4, rel=1e-12)
        assert doc.over_limit == []


def test_static_equals_the_core_on_fd3(client):
    r = client.post("/api/machines/1/static")
    assert r.status_code == 200, r.text
    assert r.json() == json.loads(json.dumps(static_deflection(load_preset("fd3")).to_dict()))
    spec = client.get("/openapi.json").json()
    ok = spec["paths"]["/api/machines/{machine_id}/static"]["post"]["responses"]["200"]
    assert ok["content"]["application/json"]["schema"]["$ref"].endswith("StaticResultOut")


def test_sag_limit_from_the_element_and_the_default(client):
    soft = 120 * G / (4 * 0.012)  # 12 mm sag
    flagged = client.post(f"/api/machines/{_create(client, _block(soft))}/static").json()
    assert flagged["over_limit"] == ["iso-1", "iso-2", "iso-3", "iso-4"]
    allowed = _block(soft, max_static_deflection_m=0.02) | {"name": "Allowed"}
    ok = client.post(f"/api/machines/{_create(client, allowed)}/static").json()
    assert ok["over_limit"] == [] and ok["elements"][0]["limit_m"] == 0.02


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ({"gravity_m_s2": [1.0, 0, -G]},
         "gravity_m_s2: has a component along a free motion of body 'frame' along x"),
        ({"gravity_m_s2": [0, 0]}, "gravity_m_s2"),
        ({"gravity_m_s2": [0, 0, "down"]}, "gravity_m_s2[2]"),
        ({"gravity_m_s2": [0, 0, -1e6]}, "gravity_m_s2[2]"),
        ({"gravity": [0, 0, -G]}, "gravity: Extra inputs are not permitted"),
    ],
)  # fmt: skip
def test_static_errors_name_the_field_and_store_nothing(client, body, message):
    mid = _create(client, _block(kxy=0.0))  # vertical springs only: x, y, yaw free
    before = db_state(client)
    r = client.post(f"/api/machines/{mid}/static", json=body)
    assert r.status_code == 422 and message in r.json()["message"], r.text
    assert db_state(client) == before


def test_bad_max_static_deflection_is_a_422_naming_the_field(client):
    r = client.post("/api/machines", json=_block(max_static_deflection_m=-0.01))
    assert r.status_code == 422
    assert "elements[0].max_static_deflection_m" in r.json()["message"]
    r = client.post("/api/machines", json=_block(rotational_stiffness=[1.0, -2.0, 0.0]))
    assert r.status_code == 422
    assert "elements[0].rotational_stiffness[1]: must be >= 0" in r.json()["message"]


def test_transmitted_equals_the_core_and_is_documented(client):
    r = client.post("/api/machines/1/transmitted", json={"speeds": 40})
    assert r.status_code == 200, r.text
    doc = TransmittedResultOut.model_validate(r.json())
    core = transmitted_forces(load_preset("fd3"), speeds=40).to_dict()
    assert r.json() == json.loads(json.dumps(core))
    assert [e.name for e in doc.elements] == [f"isolator-{i}" for i in range(1, 5)]
    schemas = client.get("/openapi.json").json()["components"]["schemas"]
    total = schemas["TransmittedResultOut"]["properties"]["floor_total_n"]["description"]
    assert "peak amplitude" in total and "summed in power" in total


def test_transmitted_errors_name_the_field_and_store_nothing(client):
    mid = _create(client, _block())  # no rotors
    before = db_state(client)
    r = client.post("/api/machines/1/transmitted", json={"speeds": 10**5})
    assert r.status_code == 422 and "speeds: must be ≤ 2000 (MAX_SPEEDS)" in r.json()["message"]
    r = client.post("/api/machines/1/transmitted", json={"speeds": 1})
    assert r.status_code == 422 and "speeds" in r.json()["message"]
    r = client.post("/api/machines/999/transmitted", json={})
    assert r.status_code == 404
    r = client.post(f"/api/machines/{mid}/transmitted", json={})
    assert r.status_code == 422 and "rotors: needs at least one rotor" in r.json()["message"]
    assert db_state(client) == before


def test_transmitted_chart_shades_the_zones(client):
    r = client.post("/api/machines/1/charts/transmitted", json={"speeds": 40})
    assert r.status_code == 200, r.text
    fig = r.json()
    text = json.dumps(fig, ensure_ascii=False)
    for title in ("drive speed, rpm", "force into the floor (peak), N", "transmissibility"):
        assert title in text
    zones = client.post("/api/machines/1/resonance-zones", json={}).json()["zones"]
    rects = [s for s in fig["layout"]["shapes"] if s["type"] == "rect"]
    assert len(rects) >= 1 and len(zones) >= 1
    assert client.get("/api/machines/1/charts/transmitted").status_code == 405
