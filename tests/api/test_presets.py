"""/api/presets: the listing names FD-3 first, then the blank machine and the design
templates, each with its description; each definition is the bundled one and becomes a
stored machine whose modes the API computes with no free motion (templates)."""

from __future__ import annotations

import pytest

from app.dynamics import preset_dict

TEMPLATES = {
    "body-on-isolators": "Body on four isolators",
    "motor-pump": "Motor and pump on a common frame",
    "rotor-on-frame": "Two-bearing rotor on a frame",
}


def test_the_listing_has_fd3_first_the_blank_and_the_templates(viewer_client):
    listed = viewer_client.get("/api/presets").json()
    assert [p["name"] for p in listed] == ["fd3", "blank", *TEMPLATES]
    by_name = {p["name"]: p for p in listed}
    assert by_name["blank"]["machine"] == "Blank machine"
    for name, machine in TEMPLATES.items():
        assert by_name[name]["machine"] == machine
        assert by_name[name]["description"] == preset_dict(name)["description"] != ""


@pytest.mark.parametrize(("name", "rigid"), [("blank", 6), *((n, 0) for n in TEMPLATES)])
def test_a_preset_becomes_a_machine_with_its_modes(client, name, rigid):
    definition = client.get(f"/api/presets/{name}").json()
    assert definition == preset_dict(name)
    r = client.post("/api/machines", json=definition | {"name": f"{name} stored"})
    assert r.status_code == 201, r.text
    stored = r.json()
    assert stored["definition"] == definition | {"name": f"{name} stored"}
    modal = client.post(f"/api/machines/{stored['id']}/modal", json={})
    assert modal.status_code == 200, modal.text
    assert modal.json()["rigid_body_modes"] == rigid
