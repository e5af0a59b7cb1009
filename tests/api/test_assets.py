"""The front end's files: versioned URLs, immutable caching, gzip, nothing outside static/."""

from __future__ import annotations

import gzip
import re
from pathlib import Path

from app.assets import IMMUTABLE, PLOTLY_JS, REVALIDATE, STATIC, Assets

GZ = {"Accept-Encoding": "gzip"}
RAW = {"Accept-Encoding": "identity"}


def _asset_urls(page: str) -> list[str]:
    return re.findall(r'(?:src|href|content)="(/(?:static|vendor)/[^"]+)"', page)


def test_the_page_names_versioned_urls_that_are_cached_for_a_year(client):
    r = client.get("/", headers=GZ)
    assert r.headers["cache-control"] == REVALIDATE  # the page itself is revalidated
    urls = _asset_urls(r.text)
    version = Assets().version
    assert f"/static/{version}/js/main.js" in urls and f"/static/{version}/style.css" in urls
    assert any(u.startswith("/vendor/") and u.endswith("/plotly.min.js") for u in urls)
    for url in urls:
        a = client.get(url, headers=GZ)
        assert a.status_code == 200, url
        assert a.headers["cache-control"] == IMMUTABLE, url
        assert a.headers["content-encoding"] == "gzip" and a.headers["vary"] == "Accept-Encoding"


def test_gzip_is_the_same_bytes_and_a_client_without_gzip_gets_them_raw(client):
    version = Assets().version
    url = f"/static/{version}/js/main.js"
    raw = (STATIC / "js" / "main.js").read_bytes()
    # httpx decodes gzip itself: compare what went over the wire through a raw stream
    with client.stream("GET", url, headers=GZ) as r:
        wire = b"".join(r.iter_raw())
    assert r.headers["content-encoding"] == "gzip" and gzip.decompress(wire) == raw
    plain = client.get(url, headers=RAW)
    assert "content-encoding" not in plain.headers and plain.content == raw
    q0 = client.get(url, headers={"Accept-Encoding": "gzip;q=0"})
    assert "content-encoding" not in q0.headers


def test_plotly_is_about_a_third_on_the_wire():
    asset = Assets().vendor["plotly.min.js"]
    assert asset.raw == PLOTLY_JS.read_bytes()
    assert asset.gz is not None and len(asset.gz) < 0.35 * len(asset.raw)


def test_js_modules_import_each_other_under_the_same_version(client):
    version = Assets().version
    seen: set[str] = set()
    todo = ["js/main.js"]
    while todo:
        rel = todo.pop()
        if rel in seen:
            continue
        seen.add(rel)
        r = client.get(f"/static/{version}/{rel}")
        assert r.status_code == 200, rel
        for name in re.findall(r'from "\./([^"]+)"', r.text):
            todo.append(str(Path(rel).parent / name))
    assert {"js/main.js", "js/api.js", "js/state.js"} <= seen


def test_unversioned_and_outdated_urls_still_work_but_are_revalidated(client):
    for url in ("/static/js/main.js", "/static/0123456789ab/js/main.js", "/vendor/plotly.min.js"):
        r = client.get(url)
        assert r.status_code == 200, url
        assert r.headers["cache-control"] == REVALIDATE, url


def test_nothing_outside_the_static_folder_is_served(client):
    urls = ["/static/v/../app/config.py", "/static/v/%2e%2e/pyproject.toml",
            "/static/v/js/../../README.md", "/static/v/nonexistent.js", "/static/v/"]  # fmt: skip
    for url in urls:
        assert client.get(url).status_code == 404, url
