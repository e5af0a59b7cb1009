"""House style that a linter does not check: every function and method in app/ is at most
:data:`MAX_LINES` lines long, and `ruff check` keeps each one's cyclomatic complexity at
most :data:`MAX_COMPLEXITY` (mccabe, rule C901; radon's grade C ends at 20)."""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
APP = ROOT / "app"
MAX_LINES = 80
MAX_COMPLEXITY = 20


def function_lengths(source: str) -> list[tuple[str, int, int]]:
    """(qualified name, first line, length in lines) of every function and method in a
    module's source, nested ones included; a function runs from its ``def`` line to its
    last line, docstring and comments included, decorators not."""
    out: list[tuple[str, int, int]] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                name = prefix + child.name
                assert child.end_lineno is not None
                out.append((name, child.lineno, child.end_lineno - child.lineno + 1))
                visit(child, name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(child, prefix + child.name + ".")
            else:
                visit(child, prefix)

    visit(ast.parse(source), "")
    return out


def test_function_lengths_counts_def_to_last_line() -> None:
    # a known source: the counts are the line spans written out by hand
    source = (
        "@decorator\n"
        "def f(x):\n"  # line 2
        '    """Doc."""\n'
        "    def inner():\n"  # line 4
        "        return 1\n"  # line 5
        "    return x\n"  # line 6
        "class C:\n"
        "    async def m(self):\n"  # line 8
        "        pass\n"
    )
    assert function_lengths(source) == [("f", 2, 5), ("f.inner", 4, 2), ("C.m", 8, 2)]


def test_every_function_in_app_is_short() -> None:
    too_long = {
        (str(path.relative_to(ROOT)), name): f"{path.relative_to(ROOT)}:{line} {name}: {n} lines"
        for path in sorted(APP.rglob("*.py"))
        for name, line, n in function_lengths(path.read_text(encoding="utf-8"))
        if n > MAX_LINES
    }
    assert not too_long, f"split into named steps (at most {MAX_LINES} lines each):\n" + (
        "\n".join(too_long.values())
    )


def test_ruff_enforces_the_complexity_limit() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    lint = config["tool"]["ruff"]["lint"]
    assert "C901" in lint["select"] or "C90" in lint["select"]
    assert lint["mccabe"]["max-complexity"] == MAX_COMPLEXITY
