"""One machine format: lossless round trip through API, database and core; the schema the
editor reads; revision comments and the diff between revisions; the generated docs."""

from __future__ import annotations

import copy
import re
import subprocess
import sys
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from sqlalchemy import select

from app.db.models import RevisionRow
from app.dynamics import Machine, preset_dict
from app.dynamics.definition import MachineDefinition, machine_json_schema
from app.dynamics.diff import definition_changes
from tests.conftest import make_client
from tests.live_server import ROOT
from tests.strategies import full_definitions


@pytest.fixture(scope="module")
def shared_client(tmp_path_factory):
    with make_client(tmp_path_factory.mktemp("format")) as c:
        yield c


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(d=full_definitions(), edit=full_definitions())
def test_any_valid_definition_goes_api_database_core_api_unchanged(shared_client, d, edit):
    client = shared_client
    d["name"] = f"random {len(client.get('/api/machines').json())}"
    created = client.post("/api/machines", json=d)
    assert created.status_code == 201, created.text
    mid = created.json()["id"]
    got = client.get(f"/api/machines/{mid}")
    assert got.json()["definition"] == d  # deep-equal: nothing added, nothing dropped
    # the database holds that document
    factory = client.app.state.session_factory
    with factory() as session:
        stored = session.scalars(select(RevisionRow).where(RevisionRow.machine_id == mid)).one()
        assert stored.definition == d
    # the core reads and writes it unchanged
    assert Machine.from_dict(stored.definition).to_dict() == d
    # and sending it back is no edit at all
    again = client.put(
        f"/api/machines/{mid}",
        json=got.json()["definition"],
        headers={"If-Match": got.headers["etag"]},
    )
    assert again.status_code == 200 and again.json()["revision"] == 1
    assert again.json()["definition"] == d
    # an edit (PUT) of another valid definition is stored as sent, too
    edit["name"] = d["name"]
    if edit != d:
        put = client.put(f"/api/machines/{mid}", json=edit, headers={"If-Match": f'"{mid}.1"'})
        assert put.status_code == 200 and put.json()["revision"] == 2, put.text
        assert client.get(f"/api/machines/{mid}").json()["definition"] == edit
        assert Machine.from_dict(edit).to_dict() == edit


def test_the_core_keeps_left_out_fields_left_out():
    d = {
        "name": "m",
        "bodies": [{"name": "b", "mass": 1.0, "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}],
    }
    assert Machine.from_dict(d).to_dict() == d
    fd3 = preset_dict("fd3")
    assert Machine.from_dict(fd3).to_dict() == fd3


def test_the_schema_names_every_field_with_its_unit(client):
    schema = client.get("/api/schema/machine").json()
    assert schema == MachineDefinition.model_json_schema()
    body = schema["$defs"]["BodyDefinition"]["properties"]
    assert body["mass"]["unit"] == "kg" and body["inertia"]["unit"] == "kg·m²"
    element = schema["$defs"]["ElementDefinition"]["properties"]
    assert element["stiffness"]["unit"] == "N/m" and element["damping"]["unit"] == "N·s/m"
    rotor = schema["$defs"]["RotorDefinition"]["properties"]
    assert set(rotor) == {"body", "axis", "speed_rpm", "tied_to", "unbalance_kg_m",
                          "unbalance_point", "orders"}  # fmt: skip
    assert rotor["unbalance_kg_m"]["unit"] == "kg·m"


def test_the_api_gives_the_dof_labels(client):
    m = client.get("/api/machines/1").json()
    assert m["dof_labels"][:7] == ["frame.x", "frame.y", "frame.z", "frame.rx", "frame.ry",
                                   "frame.rz", "spindle.x"]  # fmt: skip
    assert m["dof_labels"] == Machine.from_dict(m["definition"]).dof_labels
    assert client.get("/api/machines/1/revisions/1").json()["dof_labels"] == m["dof_labels"]


def _edit(client, mid, definition, comment=None):
    etag = client.get(f"/api/machines/{mid}").headers["etag"]
    params = {"comment": comment} if comment is not None else {}
    r = client.put(f"/api/machines/{mid}", json=definition, params=params,
                   headers={"If-Match": etag})  # fmt: skip
    assert r.status_code == 200, r.text
    return r.json()


def test_a_revision_keeps_its_comment(client):
    d = preset_dict("fd3")
    d["elements"][0]["stiffness"][2] *= 0.7
    _edit(client, 1, d, "replaced isolators after inspection")
    revisions = client.get("/api/machines/1/revisions").json()
    assert [r["comment"] for r in revisions] == ["", "replaced isolators after inspection"]
    assert client.get("/api/machines/1/revisions/2").json()["comment"] == (
        "replaced isolators after inspection"
    )
    r = client.put("/api/machines/1", json=d, params={"comment": "x" * 501},
                   headers={"If-Match": '"1.2"'})  # fmt: skip
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "comment"


def test_the_diff_says_what_changed_in_words_and_the_modal_shift(client):
    d = preset_dict("fd3")
    for e in d["elements"][:4]:  # all isolators to 70 %
        e["stiffness"] = [k * 0.7 for k in e["stiffness"]]
    d["bodies"][0]["mass"] = 400.0
    _edit(client, 1, d, "isolators at 70 %")
    diff = client.get("/api/machines/1/revisions/1/diff/2").json()
    texts = [c["text"] for c in diff["changes"]]
    assert "body 'frame' mass: 391.52 → 400 kg" in texts
    assert "element 'isolator-1' stiffness z: 800000 → 560000 N/m" in texts
    assert len(diff["changes"]) == 1 + 4 * 3  # nothing else reported
    assert diff["b"]["comment"] == "isolators at 70 %"
    # softer isolators and a heavier frame: the isolation modes go down, by the same table
    # as the snapshot comparison (MAC-paired); the bearing modes (> 80 Hz) hardly move
    pairs = diff["modal_shift"]["pairs"]
    assert len(pairs) == 16 and all(p["mac"] > 0.9 for p in pairs)
    low = [p for p in pairs if p["frequency_a_hz"] < 30]
    assert len(low) == 6 and all(p["shift_percent"] < -5 for p in low)
    # the stiffness scale is 0.7 and mass grows: a mode of the frame alone on the isolators
    # (bounce) scales by √(0.7 · 391.52/400) exactly; coupled ones differ a little (2 %)
    bounce = next(p for p in low if p["dominant_dof_a"] == "frame.z")
    assert bounce["frequency_b_hz"] / bounce["frequency_a_hz"] == pytest.approx(
        (0.7 * 391.52 / 400) ** 0.5, rel=0.02
    )
    # the reverse diff says the opposite
    back = client.get("/api/machines/1/revisions/2/diff/1").json()
    assert "body 'frame' mass: 400 → 391.52 kg" in [c["text"] for c in back["changes"]]
    assert client.get("/api/machines/1/revisions/1/diff/9").status_code == 404


def test_a_diff_across_different_bodies_has_no_modal_shift(client):
    d = preset_dict("fd3")
    d["bodies"].append({"name": "extra", "mass": 1.0, "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]})
    d["elements"].append({"name": "mount", "body_a": "extra", "point_a": [0, 0, 0],
                          "stiffness": [1e4, 1e4, 1e4], "damping": [1, 1, 1]})  # fmt: skip
    _edit(client, 1, d)
    diff = client.get("/api/machines/1/revisions/1/diff/2").json()
    assert diff["modal_shift"] is None and "different bodies" in diff["modal_shift_note"]
    assert [c["text"] for c in diff["changes"]] == ["body 'extra': added", "element 'mount': added"]


def test_definition_changes_match_items_by_name_not_position():
    a = preset_dict("fd3")
    b = copy.deepcopy(a)
    b["elements"].insert(0, b["elements"].pop(5))
    b["rotors"][1]["tied_to"]["ratio"] = 2.0
    b["bodies"][1]["inertia"][0][2] = b["bodies"][1]["inertia"][2][0] = 0.01
    changes = definition_changes(a, b)
    assert [c.text for c in changes] == [
        "body 'spindle' inertia Ixz: 0 → 0.01 kg·m²",
        "elements reordered: " + ", ".join(f"'{e['name']}'" for e in b["elements"]),
        "rotor 'spindle' tied to ratio: 2.105 → 2",
    ]
    assert definition_changes(a, copy.deepcopy(a)) == []


def test_the_format_document_is_generated_from_the_definition():
    script = ROOT / "scripts" / "machine_format_doc.py"
    out = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    text = (ROOT / "docs" / "machine-format.md").read_text(encoding="utf-8")
    assert "| `bodies[].mass` | number | kg | required |" in text


def _format_fields(schema: dict[str, Any]) -> set[str]:
    """Every field name of the machine format, at any depth."""
    out: set[str] = set()

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            out.update(node.get("properties", {}))
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    walk(schema)
    return out


def test_the_readme_documents_the_format_once_by_the_generated_document():
    # the README points at the generated field table and does not restate it: no list of
    # format fields in backticks (the hand-written lists it had drifted from the definition)
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert readme.count("docs/machine-format.md") >= 2
    fields = _format_fields(machine_json_schema())
    assert {"mass", "inertia", "stiffness", "tied_to", "unbalance_kg_m"} <= fields
    for line in readme.splitlines():
        named = set(re.findall(r"`([a-z_]+)`", line)) & fields
        # one field named in passing (e.g. `speed_rpm`, the drive) is prose, not a table
        assert len(named) <= 1, line
