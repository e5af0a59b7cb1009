"""The modal estimate's CSV (app/services/downloads.py): modes, then not-matched poles."""

from __future__ import annotations

import csv
import io

from app.services.downloads import estimate_csv


def _estimate(loose: list[dict]) -> dict:
    mode = {"frequency_hz": 4.942, "damping_ratio": 0.018, "model_mode": 3, "mac_model": 0.99,
            "shape_real": [1.0, -0.5], "shape_imag": [0.0, 0.1]}  # fmt: skip
    return {"modes": [mode], "not_matched": loose, "responses": ["1+X", "5+Y"]}


POLE = {"frequency_hz": 102.911, "damping_ratio": 0.069, "nearest_model_mode": 14,
        "nearest_mac": 0.23, "best_mac": 0.4}  # fmt: skip


def _table(body: bytes) -> list[list[str]]:
    return list(csv.reader(io.StringIO(body.decode())))


def test_not_matched_poles_follow_the_modes_in_their_own_rows():
    """A not-matched pole is a row of its own after the modes, marked "not matched", its
    fields under the columns of the same name and its own after the modes' fields; it has
    no shape, and every row has the header's width (RFC 4180)."""
    rows = _table(estimate_csv(_estimate([POLE])))
    header, body = rows[0], rows[1:]
    col = {name: k for k, name in enumerate(header)}
    assert [r[0] for r in body] == ["1", "not matched"]
    assert all(len(r) == len(header) for r in body)
    mode, pole = body
    assert float(pole[col["frequency_hz"]]) == POLE["frequency_hz"]
    assert float(pole[col["nearest_mac"]]) == POLE["nearest_mac"]
    assert int(pole[col["nearest_model_mode"]]) == 14 and pole[col["model_mode"]] == ""
    assert pole[col["shape_re(1+X)"]] == "" and float(mode[col["shape_im(5+Y)"]]) == 0.1
    assert mode[col["nearest_mac"]] == "" and int(mode[col["model_mode"]]) == 3
    assert col["nearest_model_mode"] < col["shape_re(1+X)"]


def test_an_estimate_without_not_matched_poles_keeps_its_columns():
    """Must say no: with no not-matched pole there is no such row and no extra column."""
    rows = _table(estimate_csv(_estimate([])))
    assert len(rows) == 2 and "nearest_mac" not in rows[0]
    del_key = _estimate([])
    del del_key["not_matched"]  # an estimate stored before not-matched poles existed
    assert _table(estimate_csv(del_key)) == rows
