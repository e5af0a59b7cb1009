"""Hints on the physical rules: each broken rule of a machine says what usually causes it,
in the error detail beside the unchanged ``path`` and ``rule`` (API clients keep those)."""

from __future__ import annotations

import copy

import pytest

from app.dynamics import Machine, ModelError, preset_dict
from app.dynamics.model import HINT_MOMENTS, HINT_PRODUCTS, HINT_SYMMETRIC, HINT_TRIANGLE


def _issues(edit) -> list:
    d = copy.deepcopy(preset_dict("fd3"))
    edit(d)
    with pytest.raises(ModelError) as exc:
        Machine.from_dict(d)
    return list(exc.value.issues)


def _inertia(matrix):
    def edit(d):
        d["bodies"][1]["inertia"] = matrix

    return edit


@pytest.mark.parametrize(
    ("matrix", "rule", "hint"),
    [
        # moments positive, products too large: eigenvalues 0.2937 ± 1 (one < 0)
        (
            [[0.2937, 1.0, 0], [1.0, 0.2937, 0], [0, 0, 0.0052]],
            "not positive definite",
            HINT_PRODUCTS,
        ),
        # a negative moment: the moments, not the products, are wrong
        ([[-0.2937, 0, 0], [0, 0.2937, 0], [0, 0, 0.0052]], "not positive definite", HINT_MOMENTS),
        ([[0.2937, 0.01, 0], [0, 0.2937, 0], [0, 0, 0.0052]], "not symmetric", HINT_SYMMETRIC),
        # 1.0 > 0.2937 + 0.2937: no real body
        ([[0.2937, 0, 0], [0, 0.2937, 0], [0, 0, 1.0]], "principal moments violate", HINT_TRIANGLE),
    ],
)
def test_each_inertia_rule_has_its_own_hint(matrix, rule, hint):
    (issue,) = _issues(_inertia(matrix))
    assert issue.path == "bodies[1].inertia"
    assert issue.rule.startswith(rule)
    assert issue.hint == hint


def test_a_valid_inertia_gives_no_issue_and_so_no_hint():
    d = copy.deepcopy(preset_dict("fd3"))
    _inertia([[0.2937, 0.002, 0], [0.002, 0.2937, 0], [0, 0, 0.0052]])(d)  # 0.2917, 0.2957, 0.0052
    Machine.from_dict(d)


def test_the_api_detail_carries_the_hint_beside_path_and_rule(client):
    fd3 = copy.deepcopy(preset_dict("fd3"))
    fd3["bodies"][1]["inertia"] = [[0.2937, 1.0, 0], [1.0, 0.2937, 0], [0, 0, 0.0052]]
    fd3["bodies"][2]["mass"] = -1.0
    fd3["name"] = "hinted"
    r = client.post("/api/machines", json=fd3)
    assert r.status_code == 422
    detail = {d["path"]: d for d in r.json()["detail"]}
    assert detail["bodies[1].inertia"] == {
        "path": "bodies[1].inertia",
        "rule": "not positive definite",
        "hint": HINT_PRODUCTS,
    }
    assert detail["bodies[2].mass"]["rule"] == "must be > 0"
    assert "positive mass" in detail["bodies[2].mass"]["hint"]
    assert client.get("/api/machines").json()[-1]["name"] != "hinted"  # nothing written


def test_a_structural_error_has_no_hint_key(client):
    r = client.post("/api/machines", json={"name": "x", "bodies": "nope"})
    assert r.status_code == 422
    assert all("hint" not in d for d in r.json()["detail"])
