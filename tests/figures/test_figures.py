"""The figures' layer: app/figures imports only app.dynamics (and plotly, numpy, orjson and
the standard library), never services, the database or the API; and no module outside
app/figures draws a figure."""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

APP = Path(__file__).resolve().parents[2] / "app"
ALLOWED = {"plotly", "numpy", "orjson", "app"}
#: plotly calls that build a figure's content (a type annotation, go.Figure, is not one)
DRAWS = re.compile(r"\bgo\.(Scatter|Scatter3d|Bar|Heatmap|Mesh3d|Frame)\(|\bmake_subplots\(")


def imported(path: Path) -> list[str]:
    """The absolute module names a file imports (relative imports stay inside its package)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append(node.module)
    return out


def test_figures_import_only_the_core_and_plotting_libraries() -> None:
    files = sorted((APP / "figures").glob("*.py"))
    assert len(files) >= 10
    bad = []
    for path in files:
        for name in imported(path):
            top = name.split(".")[0]
            if top in sys.stdlib_module_names or top == "__future__":
                continue
            if top not in ALLOWED or (top == "app" and not name.startswith("app.dynamics")):
                bad.append(f"{path.name}: {name}")
    assert not bad, bad


def test_the_import_check_sees_a_forbidden_import(tmp_path) -> None:
    """The check above can fail: a services import is found."""
    probe = tmp_path / "probe.py"
    probe.write_text("from app.services import cache\nimport app.db.models\n")
    assert imported(probe) == ["app.services", "app.db.models"]


def test_only_app_figures_draws() -> None:
    drawing = [
        p.relative_to(APP).as_posix()
        for p in APP.rglob("*.py")
        if "figures" not in p.parts and DRAWS.search(p.read_text(encoding="utf-8"))
    ]
    assert not drawing, drawing
    assert DRAWS.search("fig = go.Figure(go.Bar(x=[1]))")  # the pattern finds a drawing
