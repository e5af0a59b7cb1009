"""The printed snapshot report: a snapshot of FD-3 with worn isolators, measured as the
demo history measures it (an impact test and running records at the nominal speed),
estimated and identified through the API; its report printed by Chromium to an A4 PDF
(test-artifacts/report-snapshot.pdf) whose text holds the measured severity with its zone,
the status and the identification's status words as the API answers them, on A4 pages
that keep the severity table whole."""

from __future__ import annotations

import io

import pytest
from pypdf import PdfReader

from app.dynamics import apply_condition, load_preset
from app.dynamics.measurement import triaxial
from app.dynamics.simulate import impact_test_frfs, running_records
from app.dynamics.uff_io import frf_csv, time_datasets, uff_bytes
from app.services.demo import DEMO_F_MAX_HZ, DEMO_IMPACT, DEMO_REFERENCES
from tests.api_helpers import estimate_and_identify

from .conftest import ARTIFACTS

WORN = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
#: A4 in PDF points (1/72 in): 210 mm × 297 mm
A4_PT = (210 / 25.4 * 72, 297 / 25.4 * 72)
SLOW_MS = 120_000  # the report's charts on a loaded 2-core machine


@pytest.fixture(scope="module")
def worn_measurements() -> tuple[bytes, bytes]:
    """FD-3 with the isolators at 70 %: running records at the nominal speed (UFF 58) and
    the demo's impact test FRFs (CSV)."""
    worn = apply_condition(load_preset("fd3"), WORN)
    points = worn.measurement_points
    run = running_records(
        worn, points, triaxial(points), worn.rotors[0].speed_rpm_nominal,
        fs=2560.0, duration_s=4.0, noise_rms=0.002, seed=202,
    )  # fmt: skip
    frfs = impact_test_frfs(worn, DEMO_REFERENCES, DEMO_IMPACT, DEMO_F_MAX_HZ)
    return uff_bytes(time_datasets(run)), frf_csv(frfs).encode()


def _measured_snapshot(api, server: str, machine_id: int, files: tuple[bytes, bytes]) -> dict:
    """A snapshot with running records, a modal estimate and an identification, and the
    API's answers for it."""
    running, frfs = files
    snap = api.post(
        f"{server}/api/machines/{machine_id}/snapshots",
        json={"label": "isolators at 70 %", "condition": WORN},
    ).json()
    sid = snap["id"]
    r = api.post(
        f"{server}/api/snapshots/{sid}/running",
        files=[("files", ("running.uff", running, "application/octet-stream"))],
        data={"speed_rpm": "2850"},
    )
    assert r.status_code == 201, r.text
    file = ("impact.csv", frfs, "text/csv")
    _, _, ident = estimate_and_identify(api, server, machine_id, sid, file, shapes=True)
    status = api.get(f"{server}/api/machines/{machine_id}/status").json()
    return {"id": sid, "running": r.json()["result"], "ident": ident, "status": status}


def _pages(pdf: bytes) -> tuple[list[str], list[tuple[float, float]]]:
    """Each page's text (whitespace made single spaces) and its size, points."""
    reader = PdfReader(io.BytesIO(pdf))
    texts = [" ".join((p.extract_text() or "").split()) for p in reader.pages]
    sizes = [(float(p.mediabox.width), float(p.mediabox.height)) for p in reader.pages]
    return texts, sizes


@pytest.mark.slow
def test_the_snapshot_report_prints_what_was_measured_on_a4(
    page, server, machine, api, worn_measurements
):
    snap = _measured_snapshot(api, server, machine["id"], worn_measurements)
    page.goto(f"{server}/snapshots/{snap['id']}/report")
    page.wait_for_selector("body[data-state=ready]", timeout=SLOW_MS)
    assert page.locator(".chart[data-state=failed]").count() == 0
    ARTIFACTS.mkdir(exist_ok=True)
    pdf = page.pdf(path=str(ARTIFACTS / "report-snapshot.pdf"), format="A4")
    texts, sizes = _pages(pdf)
    assert len(sizes) > 1
    for w, h in sizes:
        assert (w, h) == pytest.approx(A4_PT, abs=1.0)
    text = " ".join(texts)
    res = snap["running"]
    worst = next(c for c in res["channels"] if c["channel"] == res["worst_channel"])
    assert worst["zone"] == "D"  # the spindle nose of worn FD-3 (the demo's 24.3 mm/s)
    assert (
        f"Worst: {worst['channel']} ({worst['label']}) at {worst['velocity_rms_mm_s']:.2f} "
        f"mm/s RMS measured, zone D (damage may occur)."
    ) in text
    status = snap["status"]
    assert status["status"] == "alarm" and f"Status: {status['status']}" in text
    assert status["reasons"][0]["text"] in text  # the worst reason, as the API words it
    ident = snap["ident"]
    words = {g["group"]: g["stiffness_status"] for g in ident["groups"]}
    assert words["isolator"] == "identifiable" and "not identifiable" in words.values()
    for g in ident["groups"]:  # each group's row: factor, interval and status word, %
        lo, hi = (100 * v for v in g["stiffness_interval"])
        row = f"{g['group']} {100 * g['stiffness_factor']:.1f} {lo:.1f}–{hi:.1f} "
        assert row + g["stiffness_status"] in text
    assert "Not identifiable: not a confident answer for every group." in text
    assert "Model: operating speeds, resonance and severity" in text
    # the severity table is whole: its header and every record's value on one page
    holding = [t for t in texts if "measured velocity RMS, mm/s" in t]
    assert len(holding) == 1
    for c in res["channels"]:
        assert (
            f"{c['channel']} {c['label']} {c['body']} {c['velocity_rms_mm_s']:.2f} " in (holding[0])
        )
    # the style sheet's own @page size is A4 too
    _, css_sizes = _pages(page.pdf(prefer_css_page_size=True))
    assert css_sizes[0] == pytest.approx(A4_PT, abs=1.0)
