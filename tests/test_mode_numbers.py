"""One mode numbering through the API: on FD-3 the same physical mode, matched
by frequency, has the same number in the modal result (undamped and damped), the resonance
zones, the Campbell diagram, a snapshot comparison, an identification and a revision's
modal shift; rigid-body modes keep their numbers (1, 2) and are marked rigid."""

from __future__ import annotations

import numpy as np

from app.dynamics import load_preset, modal_analysis
from app.dynamics.pairing import mode_numbers

ISOLATORS_90 = {f"isolator-{i}": {"stiffness": 0.9} for i in range(1, 5)}


def _modal(client):
    r = client.post("/api/machines/1/modal", json={})
    assert r.status_code == 200, r.text
    return r.json()


def _f_of(modal, number: int) -> float:
    (mode,) = [m for m in modal["modes"] if m["number"] == number]
    return float(mode["frequency_hz"])


def _fn_of(modal, number: int) -> float:
    (d,) = [d for d in modal["damped_modes"] if d["number"] == number]
    return float(d["natural_frequency_hz"])


def test_modal_numbers_are_ascending_with_the_rigid_modes_first(client):
    modal = _modal(client)
    numbers = [m["number"] for m in modal["modes"]]
    assert numbers == list(range(1, 19))
    assert [m["rigid_body"] for m in modal["modes"]][:2] == [True, True]
    assert not any(m["rigid_body"] for m in modal["modes"][2:])
    # each damped root carries the number of its own undamped mode: FD-3 is lightly damped
    # (ζ ≤ 7 %), so f_n = |p|/2π is within 1 % of the undamped f of that mode (the shift
    # is O(ζ²) for proportional-like damping), while neighbouring modes 9/10, 11–13, 15/16
    # and 17/18 are closer than that: the tolerance does not prove the pairing there, the
    # shape test below does
    damped = modal["damped_modes"]
    assert sorted(d["number"] for d in damped) == list(range(3, 19))
    for d in damped:
        assert not d["rigid_body"]
        assert abs(d["natural_frequency_hz"] / _f_of(modal, d["number"]) - 1) < 0.01


def test_mode_numbers_follow_the_shape_not_the_list_position():
    # a permuted, re-scaled set of the damped shapes gets the same numbers back: numbering
    # is by shape (MAC), not by order
    machine = load_preset("fd3")
    r = modal_analysis(machine)
    from app.dynamics import assemble

    M = assemble(machine, sparse=False).dense().M
    perm = np.random.default_rng(1).permutation(r.eigenvalues.size)
    U = r.damped_shapes[:, perm] * (2.0 - 1.5j)
    got = mode_numbers(r.shapes, r.rigid, r.omega, M, U, r.natural_omega[perm])
    assert got == [r.damped_numbers[j] for j in perm]
    # and those are the undamped modes of the largest MAC with each damped shape
    from app.dynamics.pairing import mac_matrix

    mac = mac_matrix(r.shapes, r.damped_shapes, M)
    assert [int(np.argmax(mac[:, j])) + 1 for j in range(mac.shape[1])] == r.damped_numbers


def test_zones_campbell_compare_identify_and_shift_use_the_modal_numbers(client):
    modal = _modal(client)
    # Campbell at rest is the modal analysis: each line starts at its mode's f_n (the same
    # eigenproblem solved two ways: 1e-6 relative)
    camp = client.post("/api/machines/1/campbell", json={"speeds": 30}).json()
    assert {m["number"] for m in camp["modes"]} == set(range(3, 19))
    for m in camp["modes"]:
        assert m["mode"] == m["number"]
        assert m["speed_rpm"][0] == 0
        assert abs(m["frequency_hz"][0] / _fn_of(modal, m["number"]) - 1) < 1e-6
    for c in camp["critical_speeds"]:
        line = next(m for m in camp["modes"] if m["number"] == c["number"])
        f = np.interp(c["drive_rpm"], line["speed_rpm"], line["frequency_hz"])
        assert abs(f / c["frequency_hz"] - 1) < 0.005  # linear interpolation on the grid

    # a zone's mode is the Campbell line of that number at the zone's speed (linear
    # interpolation between the Campbell samples: 0.5 %)
    zones = client.post("/api/machines/1/resonance-zones", json={}).json()
    assert zones["zones"]
    for z in zones["zones"]:
        line = next(m for m in camp["modes"] if m["number"] == z["number"])
        f = np.interp(z["at_drive_rpm"], line["speed_rpm"], line["frequency_hz"])
        assert abs(f / z["frequency_hz"] - 1) < 0.005, z
    # the verdict names the number of the zone that holds the nominal speed
    first = zones["zones"][zones["nominal"]["zones"][0]]
    assert f"excites mode {first['number']} " in zones["verdict"]

    # comparison with a slightly worn state: every pair keeps the reference's number
    snap = client.post(
        "/api/machines/1/snapshots", json={"label": "isolators 90 %", "condition": ISOLATORS_90}
    ).json()
    cmp = client.get(f"/api/machines/1/snapshots/compare?a={snap['id']}").json()
    assert sorted(p["number"] for p in cmp["pairs"]) == list(range(3, 19))
    for p in cmp["pairs"]:
        assert p["frequency_a_hz"] == _f_of(modal, p["number"])

    # identification from the baseline's own frequencies of four modes: each residual's
    # number is the mode of that frequency
    picked = [3, 5, 9, 14]
    measured = {"frequencies_hz": [_f_of(modal, n) for n in picked]}
    rep = client.post(
        "/api/machines/1/identify",
        json={"measured": measured, "groups": {"isolator": [f"isolator-{i}" for i in range(1, 5)]}},
    )
    assert rep.status_code == 200, rep.text
    assert [r["number"] for r in rep.json()["residuals"]] == picked
    for r, n in zip(rep.json()["residuals"], picked, strict=True):
        assert r["baseline_hz"] == _f_of(modal, n)

    # a revision's modal shift numbers its pairs as the snapshot comparison does
    got = client.get("/api/machines/1")
    d = got.json()["definition"]
    for e in d["elements"]:
        if e["name"].startswith("isolator"):
            e["stiffness"] = [0.9 * k for k in e["stiffness"]]
    r = client.put("/api/machines/1", json=d, headers={"If-Match": got.headers["etag"]})
    assert r.status_code == 200, r.text
    shift = client.get("/api/machines/1/revisions/1/diff/2").json()["modal_shift"]
    assert sorted(p["number"] for p in shift["pairs"]) == list(range(3, 19))
    for p in shift["pairs"]:
        assert p["frequency_a_hz"] == _f_of(modal, p["number"])


def test_core_analyses_return_typed_results_that_are_the_api_documents():
    # each analysis returns a frozen dataclass; its to_dict is exactly the document the
    # API declares (the response models forbid extra fields, so drift fails here)
    import dataclasses

    from app.dynamics import operating as op
    from app.schemas import CampbellResultOut, ZonesResultOut

    fd3 = load_preset("fd3")
    zones = op.resonance_zones(fd3, speeds=60)
    camp = op.campbell(fd3, speeds=20)
    for result, model in ((zones, ZonesResultOut), (camp, CampbellResultOut)):
        assert dataclasses.is_dataclass(result)
        try:
            result.verdict = "changed"  # type: ignore[misc, attr-defined]
        except dataclasses.FrozenInstanceError:
            pass
        else:
            raise AssertionError("results are frozen")
        model.model_validate(result.to_dict())
    assert all(isinstance(z, op.Zone) and z.to_dict()["mode"] == z.number for z in zones.zones)
