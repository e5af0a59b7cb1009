"""Hypothesis strategies: random valid machines (physical inertia tensors, random topology)."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st

from app.dynamics import Machine


@st.composite
def machine_dicts(draw: st.DrawFn, max_bodies: int = 3, max_elements: int = 7) -> dict[str, Any]:
    n_bodies = draw(st.integers(1, max_bodies))
    n_elements = draw(st.integers(1, max_elements))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    bodies = []
    for i in range(n_bodies):
        # principal moments satisfying the triangle inequality, in a random orientation
        a, b = rng.uniform(0.05, 5.0, 2)
        c = rng.uniform(abs(a - b) + 1e-3, a + b)
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        inertia = q @ np.diag([a, b, c]) @ q.T
        bodies.append(
            {
                "name": f"body{i}",
                "mass": float(rng.uniform(0.5, 200.0)),
                "inertia": (0.5 * (inertia + inertia.T)).tolist(),
                "position": rng.uniform(-1, 1, 3).tolist(),
            }
        )
    elements = []
    for j in range(n_elements):
        a_idx = int(rng.integers(n_bodies))
        b_choice = int(rng.integers(-1, n_bodies))
        element: dict[str, Any] = {
            "name": f"el{j}",
            "body_a": f"body{a_idx}",
            "point_a": rng.uniform(-0.5, 0.5, 3).tolist(),
            "stiffness": (rng.uniform(0, 1e6, 3) * (rng.random(3) > 0.1)).tolist(),
            "damping": (rng.uniform(0, 2e3, 3) * (rng.random(3) > 0.2)).tolist(),
        }
        if b_choice < 0 or b_choice == a_idx:
            element["body_b"] = None
        else:
            element["body_b"] = f"body{b_choice}"
            element["point_b"] = rng.uniform(-0.5, 0.5, 3).tolist()
        elements.append(element)
    return {"name": "random", "bodies": bodies, "elements": elements}


def machines(**kwargs: Any) -> st.SearchStrategy[Machine]:
    return machine_dicts(**kwargs).map(Machine.from_dict)
