"""End to end through the API, on data from the independent generator (tests/fd3_impact.py,
not app.dynamics.simulate): FD-3 with the isolators at 75 % and the spindle bearings at
85 %, an impact test with two references at 2 % relative noise, lines from 0.5 Hz, written
as UFF58 (FRFs and coherence) by pyuff's own writer → upload → modal estimate (also as a
job, with progress and cancel) → identification of the snapshot."""

from pathlib import Path

import numpy as np
import pytest

from tests import fd3_impact
from tests.conftest import make_client
from tests.live_server import poll

CONDITION = {"isolator": 0.75, "spindle-bearing": 0.85}
REFS = ["5+X", "11+Y"]
PREFER = {"Prefer": "respond-async"}
#: How a verdict sentence words each status but "identifiable" (identify._verdict).
NON_ANSWERS = ("not identifiable", "not determined by these data", "not a confident answer")


@pytest.fixture(scope="module")
def impact(tmp_path_factory) -> tuple[fd3_impact.Test, bytes]:
    data = fd3_impact.condition(fd3_impact.preset(), CONDITION)
    test = fd3_impact.impact_test(data, fd3_impact.triaxial(data), REFS, noise=0.02, seed=11)
    path = Path(tmp_path_factory.mktemp("impact")) / "impact.uff"
    fd3_impact.write_uff58(path, test)
    return test, path.read_bytes()


@pytest.fixture(scope="module")
def long_impact(tmp_path_factory) -> bytes:
    """The generator's long test (fd3_impact.write_long_test): work that outlasts the
    wait, as the cancel tests of tests/services/test_jobs.py use."""
    path = Path(tmp_path_factory.mktemp("long")) / "long.uff"
    return fd3_impact.write_long_test(path, CONDITION).read_bytes()


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    # one worker process: the job test needs a process to cancel; the long estimate needs
    # a higher cost limit than the default
    limit = fd3_impact.LONG_MAX_COST
    with make_client(tmp_path_factory.mktemp("chain"), analysis_workers=1, max_cost_ema=limit) as c:
        yield c


def _uploaded(api, uff: bytes, label: str, references: int = 2) -> int:
    r = api.post("/api/machines/1/snapshots", json={"label": label, "condition": {}})
    assert r.status_code == 201, r.text[:500]
    sid = int(r.json()["id"])
    up = api.post(
        f"/api/snapshots/{sid}/measurements",
        files=[("files", ("impact.uff", uff, "application/octet-stream"))],
    )
    assert up.status_code == 201, up.text[:500]
    summary = up.json()[0]["summary"]
    assert summary["coherence"] and len(summary["references"]) == references
    return sid


@pytest.fixture(scope="module")
def estimate(api, impact) -> tuple[int, dict]:
    """The estimate as a job (Prefer: respond-async), polled to the end; frequencies and
    damping only (``shapes`` false, as the flagship: the stored shapes' mac_error is the
    noise's alone and understates the shapes' bias from two references, so with them the
    fit is rejected and no group is identifiable: see docs/modal-estimation.md)."""
    sid = _uploaded(api, impact[1], "isolators 75 %, spindle bearings 85 %")
    body = {"f_min_hz": 0.5, "shapes": False}
    r = api.post(f"/api/snapshots/{sid}/modal-estimate", json=body, headers=PREFER)
    assert r.status_code == 202, r.text[:500]
    return sid, _finished(api, r.headers["Location"])


def _finished(api, location: str) -> dict:
    """The result of the job at ``location``, polled until it ends (it must end done)."""
    done = poll(
        lambda: (b := api.get(location).json())["state"] in ("done", "failed") and b,
        "the estimate job to finish",
        timeout=600,
    )
    assert done["state"] == "done", str(done)[:500]
    return api.get(f"{location}/result").json()


def test_the_estimate_finds_the_frame_modes(api, estimate, impact):
    """The worn frame modes (the isolators' evidence) are found: at least 3 of the 6 below
    40 Hz, each within 0.3 % of the truth in frequency and 15 % in damping (the goal's
    tolerances) or within 3 of its stated σ; every mode's σ lists are stored."""
    test, _ = impact
    _, est = estimate
    assert est["band_hz"] == [0.5, pytest.approx(142.5)]
    low = [m for m in est["modes"] if m["frequency_hz"] < 40]
    assert len(low) >= 3, est["warnings"]
    for m in low:
        j = int(np.argmin(np.abs(test.truth_hz - m["frequency_hz"])))
        ef = m["frequency_hz"] / test.truth_hz[j] - 1
        ez = m["damping_ratio"] / test.truth_zeta[j] - 1
        assert abs(ef) < max(3e-3, 3 * m["frequency_error"])
        assert abs(ez) < max(0.15, 3 * m["damping_error"])
    measured = est["measured"]
    assert len(measured["frequency_error"]) == len(measured["frequencies_hz"])
    assert len(measured["damping_error"]) == len(measured["mac_error"]) == len(est["modes"])
    # the poles that pair with no model mode are listed apart and stored as no mode
    for q in est["not_matched"]:
        assert q["frequency_hz"] not in measured["frequencies_hz"]
    stored = api.get(f"/api/snapshots/{estimate[0]}/modal-estimate").json()
    assert stored["not_matched"] == est["not_matched"]
    # its chart is titled by the machine's and the snapshot's names
    assert est["chart"]["layout"]["title"]["text"].startswith(
        "Stabilisation diagram: FD-3, isolators 75 %, spindle bearings 85 % ("
    )


def test_uneven_lines_are_refused_naming_the_field(api, impact):
    """An upload whose lines are unevenly spaced is stored (a file may be read), but its
    estimate is a 422 naming frequency_hz and the rule; nothing is stored for it."""
    test, _ = impact
    f = test.frequency_hz.copy()
    f[100:] += 0.01
    uneven = fd3_impact.Test(
        f, test.H, test.coherence, test.responses, test.references, test.truth_hz,
        test.truth_zeta, test.truth_shapes, test.truth_participation, test.noise_sigma,
    )  # fmt: skip
    path = Path(api.app.state.settings.database_url.removeprefix("sqlite:///")).parent / "u.uff"
    fd3_impact.write_uff58(path, uneven)
    sid = _uploaded(api, path.read_bytes(), "uneven lines")
    r = api.post(f"/api/snapshots/{sid}/modal-estimate", json={"f_min_hz": 0.5})
    assert r.status_code == 422, r.text[:500]
    assert "frequency_hz" in r.text and "evenly spaced" in r.text
    assert api.get(f"/api/snapshots/{sid}/modal-estimate").status_code == 404


@pytest.mark.slow
def test_the_estimate_as_a_job_reports_stages_and_cancels(api, long_impact):
    """Prefer: respond-async → 202 and a job whose message names the band and the model
    order while it runs; a cancel stops it (state cancelled, no result, nothing stored);
    a second job runs to the end and its result is the estimate."""
    sid = _uploaded(api, long_impact, "job", references=3)
    body = {"f_min_hz": 0.5, "max_order": fd3_impact.LONG_ORDER}
    r = api.post(f"/api/snapshots/{sid}/modal-estimate", json=body, headers=PREFER)
    assert r.status_code == 202, r.text[:500]
    location = r.headers["Location"]
    s = poll(
        lambda: (b := api.get(location).json())["message"].startswith("band") and b,
        "a stage message",
        timeout=300,
    )
    assert "model order" in s["message"] and s["kind"] == "ema"
    assert api.delete(location).json()["state"] == "cancelled"
    poll(lambda: api.get(location).json()["state"] == "cancelled", "the cancel", timeout=60)
    assert api.get(f"{location}/result").status_code == 409
    assert api.get(f"/api/snapshots/{sid}/modal-estimate").status_code == 404

    r = api.post(f"/api/snapshots/{sid}/modal-estimate", json=body, headers=PREFER)
    result = _finished(api, r.headers["Location"])
    assert result["modes"] and result["measured"]["frequency_error"]
    assert api.get(f"/api/snapshots/{sid}/modal-estimate").status_code == 200


def test_identification_of_the_estimate(api, estimate):
    """Identification of the snapshot: isolators within ±5 % of 0.75; no group reported
    identifiable whose interval excludes the truth (isolators 0.75, spindle bearings 0.85,
    rotor bearings 1.0); every verdict sentence agrees with its status."""
    sid, _ = estimate
    r = api.post("/api/machines/1/identify", json={"snapshot": sid, "damping": False})
    assert r.status_code == 200, r.text[:500]
    truth = {"isolator": 0.75, "spindle-bearing": 0.85, "rotor-bearing": 1.0}
    groups = {g["group"]: g for g in r.json()["groups"]}
    iso = groups["isolator"]
    assert iso["stiffness_status"] == "identifiable"
    assert iso["stiffness_factor"] == pytest.approx(0.75, abs=0.05)
    for name, g in groups.items():
        if g["stiffness_status"] == "identifiable":
            lo, hi = g["stiffness_interval"]
            assert lo <= truth[name] <= hi, (name, g)
            assert "not identifiable" not in g["verdict"]
        else:
            # no number stated as the answer: the sentence says which kind of non-answer
            assert any(w in g["verdict"] for w in NON_ANSWERS), g
