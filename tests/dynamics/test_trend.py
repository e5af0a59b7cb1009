"""The trend's records: a snapshot tracked against its own baseline, and the baseline's
modes with their own damped roots."""

from __future__ import annotations

import pytest

from app.dynamics import assemble, modal_analysis
from app.dynamics.identify import compare_modal
from app.dynamics.trend import (
    Trend,
    TrendBaseline,
    TrendSnapshot,
    baseline_modes,
    tracked_modes,
)


@pytest.fixture(scope="module")
def fd3_modal(fd3):
    return modal_analysis(fd3).to_dict(), assemble(fd3, sparse=False).M


def test_a_snapshot_in_the_baseline_state_tracks_every_mode_unshifted(fd3_modal):
    modal, M = fd3_modal
    modes = tracked_modes(compare_modal(modal, modal, M))
    elastic = [m for m in modal["modes"] if not m["rigid_body"]]
    assert [t.baseline_mode for t in modes] == [m["number"] for m in elastic]
    for t, m in zip(modes, elastic, strict=True):
        # the same shapes: MAC 1 and no shift, to rounding (1e-9)
        assert t.mac == pytest.approx(1.0, abs=1e-9)
        assert t.shift_percent == 0.0
        assert t.frequency_hz == m["frequency_hz"]


def test_each_baseline_mode_carries_the_damping_of_its_own_root(fd3_modal):
    # damped_partners pairs roots by shape; the modal document numbers each root by the
    # pairing module's mode numbers: two paths to the same root
    modal, M = fd3_modal
    by_number = {d["number"]: d["damping_ratio"] for d in modal["damped_modes"]}
    modes = baseline_modes(modal, M)
    assert [b.mode for b in modes] == [m["number"] for m in modal["modes"] if not m["rigid_body"]]
    assert all(b.damping_ratio == by_number[b.mode] for b in modes)


def test_the_note_is_in_the_document_only_when_there_is_one():
    kept = TrendSnapshot(1, "a", "2026-01-01T00:00:00+00:00", 1, [])
    other = TrendSnapshot(2, "b", "2026-01-02T00:00:00+00:00", 2, [], note="another revision")
    doc = Trend(TrendBaseline(1, []), [kept, other]).to_dict()
    assert "note" not in doc["snapshots"][0]
    assert doc["snapshots"][1]["note"] == "another revision"
    assert Trend.from_dict(doc) == Trend(TrendBaseline(1, []), [kept, other])
