"""Operating conditions through the API."""

import json
import math

import pytest

from app.dynamics import load_preset
from app.dynamics.examples import isolated_block
from app.dynamics.frf import frf
from app.schemas import (
    CampbellResultOut,
    FrfResultOut,
    HarmonicResultOut,
    UnbalanceResultOut,
    ZonesResultOut,
)
from tests.api_helpers import count, db_state
from tests.conftest import make_client

NOSE = {"body": "spindle", "point": [0.0, 0.0, 0.15], "direction": "x"}
FRF = {"input": NOSE, "outputs": [NOSE], "f_min_hz": 2.0, "f_max_hz": 150.0, "points": 400}


@pytest.mark.parametrize(
    ("path", "body", "keys"),
    [
        ("frf", FRF, {"kind", "unit", "frequency_hz", "outputs", "natural_frequencies_hz"}),
        ("unbalance", {"speeds": 50}, {"speed_rpm", "points", "standard", "zone_limits_mm_s"}),
        ("resonance-zones", {"speeds": 100}, {"zones", "verdict", "nominal_rpm"}),
        ("campbell", {"speeds": 20}, {"speed_rpm", "modes", "order_lines", "critical_speeds"}),
        ("harmonic", {"frequency_hz": 50.0, "loads": [{"body": "spindle", "point": [0, 0, 0.15],
                                                      "force": [100.0, 0, 0]}],
                      "outputs": [{"body": "frame", "point": [0.3, 0.3, 0.3]}]},
         {"frequency_hz", "outputs", "q_amplitude", "q_phase_deg"}),
    ],
)  # fmt: skip
def test_endpoints_cached_and_inline(client, path, body, keys):
    r = client.post(f"/api/machines/1/{path}", json=body)
    assert r.status_code == 200, r.text
    assert keys <= set(r.json())
    n = count(client, "analysis_cache")
    again = client.post(f"/api/machines/1/{path}", json=body)
    assert again.content == r.content and count(client, "analysis_cache") == n
    before = db_state(client)
    inline = client.post(
        f"/api/analysis/{path}", json=body | {"machine": load_preset("fd3").to_dict()}
    )
    assert inline.status_code == 200 and inline.json() == r.json()
    assert db_state(client) == before


def test_frf_through_the_api_equals_the_core(client):
    got = client.post("/api/machines/1/frf", json=FRF).json()
    core = frf(load_preset("fd3"), NOSE, [NOSE], 2.0, 150.0, 400).to_dict()
    assert got == json.loads(json.dumps(core))


@pytest.mark.parametrize(
    ("path", "body", "message"),
    [
        ("frf", FRF | {"points": 10**6}, "points: must be ≤ 20000 (MAX_BAND_POINTS)"),
        ("frf", FRF | {"f_max_hz": 1.0}, "f_max_hz: must be greater than f_min_hz"),
        ("frf", FRF | {"input": {"body": "table", "direction": "x"}}, "input.body: unknown body 'table'"),
        ("frf", FRF | {"input": {"body": "spindle"}}, "input.direction: required"),
        ("frf", FRF | {"outputs": [NOSE] * 51}, "51 points exceed the limit of 50 (MAX_OUTPUT_POINTS)"),
        ("unbalance", {"speeds": 10**5}, "speeds: must be ≤ 2000 (MAX_SPEEDS)"),
        ("unbalance", {"standard": "iso0"}, "standard: Input should be"),
        ("resonance-zones", {"margin_percent": 150}, "margin_percent: Input should be less than 100"),
        ("harmonic", {"frequency_hz": -1, "loads": [], "outputs": []}, "frequency_hz: Input should be greater than 0"),
    ],
)  # fmt: skip
def test_errors_name_the_field_and_store_nothing(client, path, body, message):
    before = db_state(client)
    r = client.post(f"/api/machines/1/{path}", json=body)
    assert r.status_code == 422 and message in r.json()["message"], r.text
    assert db_state(client) == before


def test_a_machine_without_rotors(client):
    block = isolated_block().to_dict()
    r = client.post("/api/analysis/campbell", json={"machine": block})
    assert r.status_code == 422
    assert "rotors: needs at least one rotor with speed_rpm" in r.json()["message"]


@pytest.mark.parametrize(
    ("kind", "body", "titles"),
    [
        ("frf", FRF, ["frequency, Hz", "receptance, m/N", "phase, °"]),
        ("unbalance", {"speeds": 60}, ["drive speed, rpm", "velocity RMS, mm/s", "nominal 2850 rpm"]),
        ("campbell", {"speeds": 20}, ["drive speed, rpm", "natural frequency, Hz", "critical speeds"]),
    ],
)  # fmt: skip
def test_operating_charts(client, kind, body, titles):
    r = client.post(f"/api/machines/1/charts/{kind}", json=body)
    assert r.status_code == 200, r.text
    text = json.dumps(r.json(), ensure_ascii=False)
    for t in titles:
        assert t in text, t


def test_limits_are_configurable(tmp_path):
    with make_client(tmp_path, max_band_points=100) as client:
        r = client.post("/api/machines/1/frf", json=FRF)
        assert r.status_code == 422 and "MAX_BAND_POINTS" in r.json()["message"]


@pytest.mark.parametrize(
    ("path", "body", "model"),
    [
        ("frf", FRF, FrfResultOut),
        ("unbalance", {"speeds": 50}, UnbalanceResultOut),
        ("resonance-zones", {"speeds": 100}, ZonesResultOut),
        ("campbell", {"speeds": 20}, CampbellResultOut),
        ("harmonic", {"frequency_hz": 50.0, "loads": [{"body": "spindle", "force": [100.0, 0, 0]}],
                      "outputs": [{"body": "frame"}]}, HarmonicResultOut),
    ],
)  # fmt: skip
def test_results_are_what_the_documented_models_say(client, path, body, model):
    """Each result validates against its response model (which forbids undocumented
    fields), and the model is the route's documented response."""
    r = client.post(f"/api/machines/1/{path}", json=body)
    model.model_validate(r.json())
    spec = client.get("/openapi.json").json()
    for route in (f"/api/machines/{{machine_id}}/{path}", f"/api/analysis/{path}"):
        ok = spec["paths"][route]["post"]["responses"]["200"]["content"]["application/json"]
        assert ok["schema"]["$ref"].endswith(model.__name__)


def test_field_descriptions_state_the_conventions(client):
    schemas = client.get("/openapi.json").json()["components"]["schemas"]

    def text(model, field):
        return schemas[model]["properties"][field]["description"]

    rms = text("UnbalancePoint", "velocity_rms_mm_s")
    assert "per axis" in rms and "peak velocity/√2" in rms and "summed in power" in rms
    assert "judged by the largest axis" in text("UnbalancePoint", "velocity_rms_max_mm_s")
    for model, field in [("ZoneOut", "frequency_hz"), ("CampbellMode", "frequency_hz"),
                         ("CriticalSpeed", "frequency_hz"), ("FrfResultOut", "natural_frequencies_hz")]:  # fmt: skip
        assert "|p|/2π" in text(model, field) and "not the damped frequency Im p/2π" in text(
            model, field
        ), model
    assert "unbounded" in text("FrfResultOut", "unbounded_at_hz")


def _undamped_block():
    block = isolated_block(stiffness=(1e5, 1.5e5, 5e5), depth=0.0).to_dict()
    block["rotors"] = [{"body": "block", "speed_rpm": {"min": 0, "max": 3000, "nominal": 1500},
                        "unbalance_kg_m": 1e-3}]  # fmt: skip
    return block


def test_undamped_frf_at_a_pole_through_the_api_has_the_marker_and_no_null(client):
    """f_min exactly at the undamped x mode √(4e5/100)/2π Hz: 200, no null, the pole listed."""
    fn = math.sqrt(4e5 / 100.0) / (2 * math.pi)
    x = {"body": "block", "direction": "x"}
    body = {"machine": _undamped_block(), "input": x, "outputs": [x], "f_min_hz": fn,
            "f_max_hz": 30.0, "points": 100}  # fmt: skip
    r = client.post("/api/analysis/frf", json=body)
    assert r.status_code == 200, r.text
    assert "null" not in r.text.replace('"speed_rpm":null', "")
    assert r.json()["unbounded_at_hz"][0] == pytest.approx(fn, rel=1e-12)
    FrfResultOut.model_validate(r.json())


def test_harmonic_at_an_undamped_pole_is_a_422_naming_the_field(client):
    fn = math.sqrt(4e5 / 100.0) / (2 * math.pi)
    body = {"machine": _undamped_block(), "frequency_hz": fn,
            "loads": [{"body": "block", "force": [1.0, 0, 0]}], "outputs": [{"body": "block"}]}  # fmt: skip
    r = client.post("/api/analysis/harmonic", json=body)
    assert r.status_code == 422
    assert r.json()["detail"][0]["path"] == "frequency_hz"
    assert "unbounded" in r.json()["detail"][0]["rule"]


def test_the_verdict_at_another_speed_is_the_servers_and_a_speed_out_of_range_is_a_422(client):
    # the Operating view's slider asks the server for the verdict (one source of its words)
    r = client.post("/api/machines/1/resonance-zones", json={"nominal_rpm": 1000})
    assert r.status_code == 200, r.text
    z = r.json()
    assert z["nominal_rpm"] == 1000 and z["nominal"]["drive_rpm"] == 1000
    assert z["verdict"].startswith("nominal 1000 rpm of the rotor (spindle 2105 rpm)")
    # the zones themselves do not depend on the speed judged, only the verdict does; at
    # 1000 rpm FD-3 is inside a zone exactly when a zone's drive range holds 1000 rpm
    held = [x for x in z["zones"] if x["drive_rpm"][0] <= 1000 <= x["drive_rpm"][1]]
    assert z["nominal"]["inside"] is bool(held)
    assert ("is inside a resonance zone" in z["verdict"]) is bool(held)
    before = db_state(client)["analysis_cache"]
    bad = client.post("/api/machines/1/resonance-zones", json={"nominal_rpm": 3500})
    assert bad.status_code == 422
    assert bad.json()["detail"][0]["path"] == "nominal_rpm"
    assert "speed range 0–3000 rpm" in bad.json()["detail"][0]["rule"]
    assert db_state(client)["analysis_cache"] == before


def test_advice_is_for_a_design_until_the_machine_is_measured(client):
    """FD-3 never measured is a design: its advice moves the mode and asks for another
    design, never 'plan a repair'; once it has measured data (a snapshot's measured modes)
    the advice is for a machine in service; a request may name its context; an inline
    machine is a design."""
    design = {
        "resonance-zones": "Move the mode: change the design so that mode 14 leaves",
        "unbalance": "Not acceptable as designed",
    }
    service = {"resonance-zones": "Avoid running long at this speed", "unbalance": "Do not run"}
    for path, words in design.items():
        assert client.post(f"/api/machines/1/{path}", json={}).json()["action"].startswith(words)
        asked = client.post(f"/api/machines/1/{path}", json={"context": "service"}).json()
        assert asked["action"].startswith(service[path])
        inline = client.post(
            f"/api/analysis/{path}", json={"machine": load_preset("fd3").to_dict()}
        )
        assert inline.json()["action"].startswith(words)
    r = client.post("/api/machines/1/snapshots", json={"label": "measured", "condition": {}})
    sid = r.json()["id"]
    f = [m["frequency_hz"] for m in client.post("/api/machines/1/modal", json={}).json()["modes"]]
    measured = {"frequencies_hz": [x for x in f if x > 0]}
    assert client.put(f"/api/snapshots/{sid}/measured", json=measured).status_code == 200
    for path, words in service.items():
        assert client.post(f"/api/machines/1/{path}", json={}).json()["action"].startswith(words)
    bad = client.post("/api/machines/1/unbalance", json={"context": "retired"})
    assert bad.status_code == 422 and "context" in bad.text
