"""The severity standards have one source, the core (app/dynamics/severity.py): GET
/api/standards serves exactly it (labels, limits, order, default first), the request
schemas' enum and the analyses take it from there, and no front-end file keeps a copy."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from app.dynamics.severity import (
    DEFAULT_STANDARD,
    SEVERITY_LIMITS,
    SEVERITY_STANDARDS,
    severity_zone,
)
from tests.live_server import ROOT

STATIC = ROOT / "static"

#: The zone boundaries A/B, B/C, C/D (mm/s RMS) as printed in the standards, an independent
#: reference for the core's table: ISO 10816-1:1995 annex B (class I) and ISO 10816-3:2009
#: table A.1 (groups 1 and 2, rigid and flexible foundations).
ISO_TABLES = {
    ("10816-1", "class I"): (0.71, 1.8, 4.5),
    ("10816-3", "group 2, rigid"): (1.4, 2.8, 4.5),
    ("10816-3", "group 2, flexible"): (2.3, 4.5, 7.1),
    ("10816-3", "group 1, rigid"): (2.3, 4.5, 7.1),
    ("10816-3", "group 1, flexible"): (3.5, 7.1, 11.0),
}


def expected_body() -> list[dict]:
    return [
        {
            "key": s.key,
            "label": s.label,
            "default": i == 0,
            "zone_limits_mm_s": list(s.limits_mm_s),
        }
        for i, s in enumerate(SEVERITY_STANDARDS)
    ]


def test_the_core_lists_each_standard_once_default_first_with_the_iso_boundaries() -> None:
    keys = [s.key for s in SEVERITY_STANDARDS]
    assert len(set(keys)) == len(keys) and keys[0] == DEFAULT_STANDARD
    assert list(SEVERITY_LIMITS) == keys  # the mapping is derived, in the same order
    assert len({s.label for s in SEVERITY_STANDARDS}) == len(keys)
    found = {}
    for s in SEVERITY_STANDARDS:
        a, b, c = s.limits_mm_s
        assert 0 < a < b < c
        # the label names the standard and the class or group its boundaries are from
        label = s.label.replace(" foundation", "")
        (ref,) = [k for k in ISO_TABLES if k[0] in label and k[1] in label]
        found[ref] = s.limits_mm_s
        # zones on either side of each boundary (the boundary itself belongs to the lower zone)
        assert [severity_zone(v, s.key) for v in (a, a * 1.01, b, b * 1.01, c, c * 1.01)] == [
            "A", "B", "B", "C", "C", "D",
        ]  # fmt: skip
    assert found == ISO_TABLES


def test_the_endpoint_serves_exactly_the_cores_standards_to_a_viewer(
    viewer_client, anonymous_client
) -> None:
    r = viewer_client.get("/api/standards")
    assert r.status_code == 200, r.text
    assert r.json() == expected_body()
    assert r.json()[0]["key"] == DEFAULT_STANDARD
    assert [s["default"] for s in r.json()].count(True) == 1
    assert anonymous_client.get("/api/standards").status_code == 401


def test_the_openapi_enum_and_defaults_are_the_cores(client) -> None:
    doc = client.get("/openapi.json").json()
    schemas = doc["components"]["schemas"]
    for name in ("UnbalanceRequest", "InlineUnbalanceRequest"):
        prop = schemas[name]["properties"]["standard"]
        assert prop["enum"] == list(SEVERITY_LIMITS), name
        assert prop["default"] == DEFAULT_STANDARD, name
    out = schemas["StandardOut"]
    assert out["additionalProperties"] is False
    assert "mm/s" in out["properties"]["zone_limits_mm_s"]["description"]
    op = doc["paths"]["/api/standards"]["get"]
    assert op["security"] == [{"bearer": ["viewer"]}, {"session": ["viewer"]}]


def test_an_unbalance_analysis_judges_by_the_served_limits(client) -> None:
    # each served standard is accepted and its boundaries are the ones the analysis uses
    for s in client.get("/api/standards").json():
        r = client.post("/api/machines/1/unbalance", json={"speeds": 2, "standard": s["key"]})
        assert r.status_code == 200, r.text
        got = r.json()
        assert got["standard"] == s["key"]
        assert list(got["zone_limits_mm_s"].values()) == s["zone_limits_mm_s"]
    r = client.post("/api/machines/1/unbalance", json={"speeds": 2, "standard": "iso-nope"})
    assert r.status_code == 422


# ------------------------------------------------------------- no copy in the front end


def key_literals(root: Path, keys: list[str]) -> list[str]:
    """'path: key' for every text file under ``root`` that spells a standard's key."""
    pattern = re.compile("|".join(re.escape(k) for k in sorted(keys, key=len, reverse=True)))
    hits = []
    for path in sorted(root.rglob("*")):
        if path.is_file() and path.suffix in (".js", ".mjs", ".html", ".json", ".css"):
            for m in pattern.finditer(path.read_text(encoding="utf-8")):
                hits.append(f"{path.relative_to(root)}: {m.group(0)}")
    return hits


def test_no_front_end_file_keeps_a_copy_of_the_standards() -> None:
    assert (STATIC / "js" / "running.js").is_file()  # the scan looks where the code is
    assert key_literals(STATIC, list(SEVERITY_LIMITS)) == []


@pytest.mark.parametrize("text", ['["iso10816-3-group2-rigid", "x"]', "{k: 'iso10816-1-class-I'}"])
def test_the_scan_finds_a_copied_key(tmp_path, text) -> None:
    (tmp_path / "js").mkdir()
    (tmp_path / "js" / "copy.js").write_text(f"export const S = {text};\n")
    (tmp_path / "js" / "clean.js").write_text('getJSON("/api/standards");\n')
    hits = key_literals(tmp_path, list(SEVERITY_LIMITS))
    assert len(hits) == 1 and hits[0].startswith(str(Path("js") / "copy.js"))
