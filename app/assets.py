"""The front end's files: versioned URLs, long-lived caching and gzip, all from memory.

The page's assets are served under ``/static/{version}/…`` and ``/vendor/{version}/…``, where
the version is a hash of their content: a URL never changes meaning, so browsers may keep it
for a year (``immutable``), and a new release changes every URL at once. The JS modules import
each other by relative paths, so they inherit the version of the page that loaded them.
Each file is read once at start-up and gzip-compressed on its first request (level 9, about
3.3× smaller for plotly.js; compressing every file at start-up cost each process 0.25 s),
and kept in memory; a client that does not accept gzip gets the raw bytes.
"""

from __future__ import annotations

import gzip
import hashlib
import re
from collections.abc import Mapping
from functools import cached_property
from importlib import resources
from pathlib import Path

from starlette.requests import Request
from starlette.responses import Response

STATIC = Path(__file__).resolve().parents[1] / "static"
PLOTLY_JS = Path(str(resources.files("plotly") / "package_data" / "plotly.min.js"))
_DOCS_ASSETS = resources.files("fastapi_offline") / "static"
#: Third-party browser files from installed packages: the pages work without internet.
VENDOR = {
    "plotly.min.js": PLOTLY_JS,
    "swagger-ui-bundle.js": Path(str(_DOCS_ASSETS / "swagger-ui-bundle.js")),
    "swagger-ui.css": Path(str(_DOCS_ASSETS / "swagger-ui.css")),
    "redoc.standalone.js": Path(str(_DOCS_ASSETS / "redoc.standalone.js")),
}
#: The HTML pages served with versioned asset URLs.
PAGES = ("index.html", "docs.html", "redoc.html")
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


class Asset:
    """One file's bytes, media type and gzip-compressed copy (made when first asked for;
    None when not worth it)."""

    def __init__(self, raw: bytes, media_type: str, compressible: bool) -> None:
        self.raw, self.media_type, self._compressible = raw, media_type, compressible

    @cached_property
    def gz(self) -> bytes | None:
        # two threads asking at once may both compress: the same bytes, no harm
        if not self._compressible:
            return None
        gz = gzip.compress(self.raw, compresslevel=9, mtime=0)
        return gz if len(gz) < len(self.raw) else None


def _load(path: Path) -> Asset:
    media_type = TYPES.get(path.suffix, "application/octet-stream")
    return Asset(path.read_bytes(), media_type, path.suffix in COMPRESSIBLE)


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:12]


class Assets:
    """The static folder and the vendor files, loaded once, with their content versions."""

    def __init__(self, folder: Path = STATIC, vendor: Mapping[str, Path] = VENDOR) -> None:
        self.files: dict[str, Asset] = {}
        digest = hashlib.sha256()
        for path in sorted(p for p in folder.rglob("*") if p.is_file()):
            rel = path.relative_to(folder).as_posix()
            self.files[rel] = _load(path)
            digest.update(rel.encode() + b"\0" + self.files[rel].raw)
        self.version = digest.hexdigest()[:12]
        self.vendor = {name: _load(path) for name, path in vendor.items()}
        self.vendor_versions = {name: _digest(a.raw) for name, a in self.vendor.items()}
        self.pages = {
            name: _load_text(self.versioned(self.files[name].raw.decode()), ".html")
            for name in PAGES
            if name in self.files
        }

    def versioned(self, html: str) -> str:
        """``html`` with its /static/… and /vendor/NAME URLs made versioned."""
        html = html.replace('"/static/', f'"/static/{self.version}/')

        def vendor(match: re.Match[str]) -> str:
            name = match.group(1)
            version = self.vendor_versions.get(name)
            return f'"/vendor/{version}/{name}"' if version else match.group(0)

        return re.sub(r'"/vendor/([^"/]+)"', vendor, html)

    def page(self, request: Request, name: str) -> Response:
        """A page with versioned asset URLs; revalidated each time (it is small)."""
        return respond(self.pages[name], request, REVALIDATE)

    def static(self, request: Request, path: str) -> Response:
        """A file of the static folder at ``{version}/{name}`` (cached for a year) or at
        ``{name}`` (revalidated); 404 unless it is one. No path can leave the folder: only
        the names loaded at start-up exist."""
        version, _, rest = path.partition("/")
        if version == self.version and rest in self.files:
            return respond(self.files[rest], request, IMMUTABLE)
        asset = self.files.get(path)
        if asset is None and rest in self.files and len(version) == len(self.version):
            asset = self.files[rest]  # an older release's URL: the current file, revalidated
        if asset is None:
            return _not_found()
        return respond(asset, request, REVALIDATE)

    def vendor_file(self, request: Request, name: str, version: str | None = None) -> Response:
        """plotly.js, Swagger UI or ReDoc; immutable under its current version."""
        asset = self.vendor.get(name)
        if asset is None:
            return _not_found()
        current = version == self.vendor_versions[name]
        return respond(asset, request, IMMUTABLE if current else REVALIDATE)


def _not_found() -> Response:
    body = b'{"error":"not_found","message":"no such file of the front end",'
    body += b'"detail":[{"path":"path","rule":"not a file of the front end"}]}'
    return Response(body, status_code=404, media_type="application/json")


def _load_text(text: str, suffix: str) -> Asset:
    return Asset(text.encode(), TYPES[suffix], True)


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
