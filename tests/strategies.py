"""Hypothesis strategies: random valid machines (physical inertia tensors, random topology)."""

from __future__ import annotations

import unicodedata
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


#: Free text the format accepts unchanged: NFC, no control characters but tab and newline
#: (app.dynamics.definition.clean_text; other text is normalised or refused).
valid_text = st.text(
    alphabet=st.characters(blacklist_categories=("Cc", "Cs")) | st.sampled_from("\t\n"),
    max_size=40,
).filter(lambda t: unicodedata.normalize("NFC", t) == t)


@st.composite
def full_definitions(draw: st.DrawFn) -> dict[str, Any]:
    """Valid definitions using the whole format: descriptions, optional fields given or left
    out, rotors with their own speed range or tied to the first one."""
    d = draw(machine_dicts())
    maybe = st.booleans()
    if draw(maybe):
        d["description"] = draw(valid_text)
    for b in d["bodies"]:
        if draw(maybe):
            del b["position"]
    for e in d["elements"]:
        if e["body_b"] is None and draw(maybe):
            del e["body_b"]  # the ground, by omission
        if e.get("body_b") is None and draw(maybe):
            e["point_b"] = draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3))
    bodies = [b["name"] for b in d["bodies"]]
    n_rotors = draw(st.integers(0, len(bodies)))
    if n_rotors or draw(maybe):
        d["rotors"] = []
    for i, body in enumerate(bodies[:n_rotors]):
        rotor: dict[str, Any] = {"body": body}
        if i == 0:
            lo = draw(st.floats(0, 1000))
            hi = lo + draw(st.floats(1, 5000))
            rotor["speed_rpm"] = {"min": lo, "max": hi, "nominal": draw(st.floats(lo, hi))}
        else:
            rotor["tied_to"] = {"body": bodies[0], "ratio": draw(st.floats(0.1, 10))}
        if draw(maybe):
            axis = draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3))
            rotor["axis"] = axis if any(abs(a) > 1e-3 for a in axis) else [0.0, 0.0, 1.0]
        if draw(maybe):
            rotor["unbalance_kg_m"] = draw(st.floats(0, 1e-2))
        if draw(maybe):
            rotor["unbalance_point"] = draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3))
        if draw(maybe):
            rotor["orders"] = draw(st.lists(st.floats(0.5, 10), min_size=1, max_size=3))
        d["rotors"].append(rotor)
    return d
