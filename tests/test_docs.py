"""The README and docs/ stay true to the tree: the README's map of app/ names every package
and top-level module and nothing that does not exist, the request trace names functions that
are where it says, the README stays short, and every relative link and anchor resolves."""

from __future__ import annotations

import re
import unicodedata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MAP_HEADING = "## A map of `app/`"
#: The README is the five-minute read; the rest lives in docs/.
MAX_README_LINES = 250

FENCE = re.compile(r"^\s*(```|~~~)")
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
CODE = re.compile(r"`([^`]+)`")
#: "(`app/x.py`, `name`)": a file and a function or class the text says is in it.
FILE_AND_NAME = re.compile(r"`(app/[\w/]+\.py)`, `(\w+)`")


def prose(text: str) -> list[str]:
    """The lines of a markdown text outside fenced code blocks."""
    out, fenced = [], False
    for line in text.splitlines():
        if FENCE.match(line):
            fenced = not fenced
        elif not fenced:
            out.append(line)
    return out


def readme_map() -> str:
    """The README's map of app/: from its heading to the next level-2 heading."""
    lines = README.read_text(encoding="utf-8").splitlines()
    start = lines.index(MAP_HEADING)
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
    return "\n".join(lines[start:end])


def app_units() -> set[str]:
    """Every package under app/ (a folder with __init__.py, at any depth, as `app/x/`) and
    every top-level module of app/ (as `app/x.py`)."""
    app = ROOT / "app"
    packages = {
        p.parent.relative_to(ROOT).as_posix() + "/"
        for p in app.rglob("__init__.py")
        if p.parent != app and "__pycache__" not in p.parts
    }
    modules = {p.relative_to(ROOT).as_posix() for p in app.glob("*.py")}
    return packages | modules


def test_the_map_names_every_package_and_top_level_module_of_app() -> None:
    named = set(CODE.findall(readme_map()))
    missing = sorted(app_units() - named)
    assert not missing, f"add to the README's map of app/: {missing}"


def test_every_path_the_map_names_exists() -> None:
    paths = [c for c in CODE.findall(readme_map()) if re.fullmatch(r"[\w.-]+(/[\w.<>-]*)+", c)]
    assert len(paths) >= len(app_units())  # the map's paths were found at all
    gone = sorted(p for p in paths if not (ROOT / p).exists())
    assert not gone, f"the README's map names paths that do not exist: {gone}"


def test_the_request_trace_names_functions_where_they_are() -> None:
    pairs = FILE_AND_NAME.findall(readme_map())
    assert len(pairs) >= 5  # the trace is written as (`file`, `function`) pairs
    for path, name in pairs:
        source = (ROOT / path).read_text(encoding="utf-8")
        defined = re.search(rf"^\s*(async\s+def|def|class)\s+{name}\b", source, re.M)
        assert defined, f"{path} defines no {name}"


def test_the_readme_is_short() -> None:
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_README_LINES, f"README.md has {n} lines (at most {MAX_README_LINES})"


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped (letters, digits,
    underscores, hyphens and spaces kept), spaces turned into hyphens."""
    text = unicodedata.normalize("NFC", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """Every heading anchor of a markdown file, duplicates numbered as GitHub does."""
    seen: dict[str, int] = {}
    out: set[str] = set()
    for line in prose(path.read_text(encoding="utf-8")):
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        base = slug(m.group(1))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def documents() -> list[Path]:
    return [README, *sorted((ROOT / "docs").glob("*.md"))]


def test_slug_follows_github() -> None:
    assert slug("The audit's checks, and what each figure is") == (
        "the-audits-checks-and-what-each-figure-is"
    )
    assert slug("A map of `app/`") == "a-map-of-app"
    assert slug("Technical state: what has changed, and which part is worn?") == (
        "technical-state-what-has-changed-and-which-part-is-worn"
    )


def test_every_relative_link_and_anchor_resolves() -> None:
    broken: list[str] = []
    checked = 0
    for doc in documents():
        for line in prose(doc.read_text(encoding="utf-8")):
            for target in LINK.findall(line):
                if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
                    continue
                checked += 1
                file_part, _, anchor = target.partition("#")
                dest = (doc.parent / file_part).resolve() if file_part else doc
                where = f"{doc.relative_to(ROOT)}: {target}"
                if not dest.exists():
                    broken.append(f"{where} (no such file)")
                elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
                    broken.append(f"{where} (no such heading)")
    assert checked >= 20  # the links were found at all
    assert not broken, "\n".join(broken)


def test_no_document_mentions_issue_numbers() -> None:
    # documents describe the service, not the tracker's history
    for doc in documents():
        for n, line in enumerate(doc.read_text(encoding="utf-8").splitlines(), 1):
            assert not re.search(r"\bissues?\s+#?\d+", line, re.I), f"{doc.name}:{n}: {line}"
