"""The front end's files: versioned URLs, long-lived caching and gzip, all from memory.

The page's assets are served under ``/static/{version}/…`` and ``/vendor/{version}/…``, where
the version is a hash of their content: a URL never changes meaning, so browsers may keep it
for a year (``immutable``), and a new release changes every URL at once. The JS modules import
each other by relative paths, so they inherit the version of the page that loaded them.
Each file is read and gzip-compressed once (level 9, about 3.3× smaller for plotly.js) and
kept in memory; a client that does not accept gzip gets the raw bytes.
"""

from __future__ import annotations

import gzip
import hashlib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from starlette.requests import Request
from starlette.responses import Response

STATIC = Path(__file__).resolve().parents[1] / "static"
PLOTLY_JS = Path(str(resources.files("plotly") / "package_data" / "plotly.min.js"))
#: Cache lifetime of a versioned URL, s (one year: the longest RFC 9111 caches honour).
IMMUTABLE = "public, max-age=31536000, immutable"
#: An unversioned or outdated URL may change at the next release: revalidate each time.
REVALIDATE = "no-cache"
TYPES = {
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".html": "text/html; charset=utf-8",
    ".json": "application/json",
    ".svg": "image/svg+xml",
    ".png": "image/png",
    ".ico": "image/x-icon",
}
COMPRESSIBLE = {".js", ".css", ".html", ".json", ".svg"}


@dataclass(frozen=True)
class Asset:
    """One file's bytes, gzip-compressed copy (None when not worth it) and media type."""

    raw: bytes
    gz: bytes | None
    media_type: str


def _load(path: Path) -> Asset:
    raw = path.read_bytes()
    gz = gzip.compress(raw, compresslevel=9, mtime=0) if path.suffix in COMPRESSIBLE else None
    if gz is not None and len(gz) >= len(raw):
        gz = None
    return Asset(raw, gz, TYPES.get(path.suffix, "application/octet-stream"))


class Assets:
    """The static folder and plotly.js, loaded once, with their content version."""

    def __init__(self, folder: Path = STATIC, plotly_js: Path = PLOTLY_JS) -> None:
        self.files: dict[str, Asset] = {}
        digest = hashlib.sha256()
        for path in sorted(p for p in folder.rglob("*") if p.is_file()):
            rel = path.relative_to(folder).as_posix()
            self.files[rel] = _load(path)
            digest.update(rel.encode() + b"\0" + self.files[rel].raw)
        self.version = digest.hexdigest()[:12]
        self.plotly = _load(plotly_js)
        self.plotly_version = hashlib.sha256(self.plotly.raw).hexdigest()[:12]
        page = self.files["index.html"].raw.decode()
        page = page.replace('"/static/', f'"/static/{self.version}/')
        page = page.replace('"/vendor/plotly.min.js"', f'"{self.plotly_url}"')
        self.index = _load_text(page, ".html")

    @property
    def plotly_url(self) -> str:
        return f"/vendor/{self.plotly_version}/plotly.min.js"

    def page(self, request: Request) -> Response:
        """index.html with versioned asset URLs; revalidated each time (it is small)."""
        return respond(self.index, request, REVALIDATE)

    def static(self, request: Request, version: str, path: str) -> Response:
        """A file of the static folder; 404 unless it is one (no path can leave the folder:
        only the names loaded at start-up exist)."""
        asset = self.files.get(path)
        if asset is None and version != self.version:
            # an unversioned URL (/static/js/main.js): the first segment is a folder
            asset, version = self.files.get(f"{version}/{path}"), ""
        if asset is None:
            return Response("not found", status_code=404, media_type="text/plain")
        return respond(asset, request, IMMUTABLE if version == self.version else REVALIDATE)

    def vendor_plotly(self, request: Request, version: str | None = None) -> Response:
        cache = IMMUTABLE if version == self.plotly_version else REVALIDATE
        return respond(self.plotly, request, cache)


def _load_text(text: str, suffix: str) -> Asset:
    raw = text.encode()
    return Asset(raw, gzip.compress(raw, compresslevel=9, mtime=0), TYPES[suffix])


def _accepts_gzip(request: Request) -> bool:
    for part in request.headers.get("accept-encoding", "").split(","):
        coding, _, params = part.strip().partition(";")
        if coding.strip().lower() in ("gzip", "*") and params.replace(" ", "") != "q=0":
            return True
    return False


def respond(asset: Asset, request: Request, cache_control: str) -> Response:
    """The asset, gzip-encoded when the client accepts it, with caching headers."""
    headers = {"Cache-Control": cache_control, "Vary": "Accept-Encoding"}
    if asset.gz is not None and _accepts_gzip(request):
        headers["Content-Encoding"] = "gzip"
        return Response(asset.gz, media_type=asset.media_type, headers=headers)
    return Response(asset.raw, media_type=asset.media_type, headers=headers)
