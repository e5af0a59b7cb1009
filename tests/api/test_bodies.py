"""The body helpers through the API (/api/bodies): the closed forms, an answer that plugs
into a machine, and bad input as a 422 naming the field and its rule."""

from __future__ import annotations

import pytest

from tests.api_helpers import db_state


def test_box_inertia_is_the_closed_form(viewer_client):
    r = viewer_client.post(
        "/api/bodies/inertia", json={"shape": "box", "mass": 250, "a": 0.8, "b": 0.6, "c": 0.5}
    )
    assert r.status_code == 200, r.text
    body = r.json()
    m, a, b, c = 250, 0.8, 0.6, 0.5
    want = [m * (b**2 + c**2) / 12, m * (a**2 + c**2) / 12, m * (a**2 + b**2) / 12]
    assert body["mass"] == 250 and body["principal_moments"] == pytest.approx(want, rel=1e-15)
    assert body["inertia"] == [[want[0], 0, 0], [0, want[1], 0], [0, 0, want[2]]]


def test_cylinder_inertia_about_its_axis_and_across(client):
    r = client.post(
        "/api/bodies/inertia",
        json={"shape": "cylinder", "mass": 150, "radius": 0.18, "length": 1.2, "axis": "y"},
    )
    assert r.status_code == 200, r.text
    across, along = 150 * (3 * 0.18**2 + 1.2**2) / 12, 150 * 0.18**2 / 2
    assert r.json()["principal_moments"] == pytest.approx([across, along, across], rel=1e-15)


def test_the_answer_is_a_body_the_format_takes(client):
    out = client.post(
        "/api/bodies/inertia", json={"shape": "cylinder", "mass": 12, "radius": 0.2, "length": 0.05}
    ).json()
    disc = {"name": "disc", "mass": out["mass"], "inertia": out["inertia"]}
    machine = {"name": "disc from the helper", "bodies": [disc]}
    r = client.post("/api/machines", json=machine)
    assert r.status_code == 201, r.text


def test_mount_points_are_the_inset_corners(client):
    r = client.post("/api/bodies/mount-points", json={"a": 1.6, "b": 0.7, "c": 0.2, "inset": 0.1})
    assert r.status_code == 200, r.text
    want = [[0.7, 0.25, -0.1], [0.7, -0.25, -0.1], [-0.7, 0.25, -0.1], [-0.7, -0.25, -0.1]]
    for got, w in zip(r.json()["points"], want, strict=True):
        assert got == pytest.approx(w, abs=1e-15)
    top = client.post("/api/bodies/mount-points", json={"a": 1, "b": 1, "c": 1, "face": "top"})
    assert {p[2] for p in top.json()["points"]} == {0.5}


@pytest.mark.parametrize(
    ("url", "body", "path", "rule"),
    [
        ("inertia", {"shape": "box", "mass": 0, "a": 1, "b": 1, "c": 1}, "mass", "greater than 0"),
        ("inertia", {"shape": "box", "mass": 1, "b": 1, "c": 1}, "a", "required for a box"),
        ("inertia", {"shape": "box", "mass": 1, "a": 1, "b": 1, "c": "1"}, "c", "number"),
        ("inertia", {"shape": "box", "mass": 1, "a": 1, "b": 1, "c": 1, "radius": 1}, "radius",
         "not a dimension of a box"),
        ("inertia", {"shape": "sphere", "mass": 1}, "shape", "'box' or 'cylinder'"),
        ("inertia", {"mass": 1, "radius": 1}, "shape", "required"),
        ("inertia", {"shape": "cylinder", "mass": 1, "radius": -0.1, "length": 1},
         "radius", "greater than 0"),
        ("inertia", {"shape": "cylinder", "mass": 1, "radius": 0.1}, "length",
         "required for a cylinder"),
        ("inertia", {"shape": "cylinder", "mass": 1, "radius": 0.1, "length": 1, "axis": "w"},
         "axis", "'x', 'y' or 'z'"),
        ("inertia", {"shape": "box", "mass": 1, "a": 1, "b": 1, "c": 1, "d": 1}, "d", "Extra"),
        ("mount-points", {"a": 0.8, "b": 0.6, "c": 0.5, "inset": 0.3}, "inset",
         "less than half the shorter edge"),
        ("mount-points", {"a": 0.8, "b": 0.6, "c": 0.5, "inset": -0.01}, "inset",
         "greater than or equal to 0"),
        ("mount-points", {"a": 0.8, "b": 0.6, "c": 0, "inset": 0.01}, "c", "greater than 0"),
        ("mount-points", {"a": 0.8, "b": 0.6, "c": 0.5, "face": "side"}, "face",
         "'bottom' or 'top'"),
    ],
)  # fmt: skip
def test_bad_input_is_a_422_naming_the_field_and_rule(client, url, body, path, rule):
    before = db_state(client)
    r = client.post(f"/api/bodies/{url}", json=body)
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert any(d["path"] == path and rule in d["rule"] for d in detail), detail
    assert db_state(client) == before


def test_the_helpers_need_a_key(anonymous_client):
    r = anonymous_client.post("/api/bodies/mount-points", json={"a": 1, "b": 1, "c": 1})
    assert r.status_code == 401
