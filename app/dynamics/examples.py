"""Generated machines for tests, benchmarks and demonstrations (SI units)."""

from __future__ import annotations

from typing import Any

from .model import Machine


def isolated_block(
    mass: float = 100.0,
    inertia: tuple[float, float, float] = (8.0, 10.0, 12.0),
    half_x: float = 0.4,
    half_y: float = 0.3,
    depth: float = 0.2,
    stiffness: tuple[float, float, float] = (2e5, 3e5, 5e5),
    damping: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Machine:
    """One block on four identical isolators at (±half_x, ±half_y, −depth) from its centre."""
    elements = [
        {
            "name": f"isolator-{i + 1}",
            "body_a": "block",
            "point_a": [sx * half_x, sy * half_y, -depth],
            "body_b": None,
            "stiffness": list(stiffness),
            "damping": list(damping),
        }
        for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])
    ]
    ix, iy, iz = inertia
    return Machine.from_dict(
        {
            "name": "isolated block",
            "bodies": [
                {
                    "name": "block",
                    "mass": mass,
                    "inertia": [[ix, 0, 0], [0, iy, 0], [0, 0, iz]],
                    "position": [0, 0, 0],
                }
            ],
            "elements": elements,
        }
    )


def rotor_block(
    nominal_rpm: float,
    inertia: tuple[float, float, float] = (8.0, 10.0, 12.0),
    **block: Any,
) -> Machine:
    """:func:`isolated_block` spinning about z as its own rotor (0–6000 rpm, the nominal
    given), with an unbalance of 1e-3 kg·m 0.1 m above its centre."""
    d = isolated_block(inertia=inertia, **block).to_dict()
    d["rotors"] = [
        {
            "body": "block",
            "axis": [0, 0, 1],
            "speed_rpm": {"min": 0, "max": 6000, "nominal": nominal_rpm},
            "unbalance_kg_m": 1e-3,
            "unbalance_point": [0, 0, 0.1],
        }
    ]
    return Machine.from_dict(d)


def chain(n: int, stiffness: float = 1e6, damping: float = 50.0) -> Machine:
    """n bodies in a row along x, 0.25 m apart; body k joined to body k+1 by three bearings at
    non-collinear points (so no free spin), body 1 on four isolators. 6n DOF."""
    bodies: list[dict[str, Any]] = []
    elements: list[dict[str, Any]] = []
    for k in range(n):
        bodies.append(
            {
                "name": f"b{k + 1}",
                "mass": 10.0 + (k % 7),
                "inertia": [[0.5, 0.01, 0.0], [0.01, 0.6, 0.0], [0.0, 0.0, 0.7]],
                "position": [0.25 * k, 0.0, 0.0],
            }
        )
    for i, (x, y) in enumerate([(0.3, 0.3), (0.3, -0.3), (-0.3, 0.3), (-0.3, -0.3)]):
        elements.append(
            {
                "name": f"isolator-{i + 1}",
                "body_a": "b1",
                "point_a": [x, y, -0.3],
                "body_b": None,
                "stiffness": [3e5, 3e5, 8e5],
                "damping": [900.0, 700.0, 500.0],
            }
        )
    # bearing points, as offsets from the mid-point between two bodies: not collinear
    offsets = [(0.0, 0.3, 0.0), (0.0, -0.15, 0.26), (0.0, -0.15, -0.26)]
    for k in range(n - 1):
        for j, (dx, dy, dz) in enumerate(offsets):
            elements.append(
                {
                    "name": f"bearing-{k + 1}-{j + 1}",
                    "body_a": f"b{k + 1}",
                    "point_a": [0.125 + dx, dy, dz],
                    "body_b": f"b{k + 2}",
                    "point_b": [-0.125 + dx, dy, dz],
                    "stiffness": [stiffness * (1 + 0.1 * j), stiffness, stiffness * 0.8],
                    "damping": [damping, damping, damping],
                }
            )
    return Machine.from_dict({"name": f"chain-{n}", "bodies": bodies, "elements": elements})


def soft_under_stiff(k_soft: float, k_stiff: float, free_body: bool = False) -> Machine:
    """A badly conditioned machine: a 500 kg base on four isolators of k_soft (N/m), a 3 kg
    head on three non-collinear bearings of k_stiff above it (no free motion), and with
    ``free_body`` a 7 kg body joined to nothing (6 rigid modes). ω² spans ~k_stiff/k_soft."""
    elements: list[dict[str, Any]] = [
        {
            "name": f"iso{i}",
            "body_a": "base",
            "point_a": [x, y, -0.3],
            "stiffness": [k_soft, 1.3 * k_soft, 2 * k_soft],
            "damping": [1e-3 * k_soft] * 3,
        }
        for i, (x, y) in enumerate([(0.5, 0.4), (0.5, -0.4), (-0.5, 0.4), (-0.5, -0.4)])
    ]
    elements += [
        {
            "name": f"brg{i}",
            "body_a": "base",
            "point_a": [x, y, z],
            "body_b": "head",
            "point_b": [x, y, z - 0.4],
            "stiffness": [k_stiff, 0.7 * k_stiff, 1.1 * k_stiff],
            "damping": [10.0, 10.0, 10.0],
        }
        for i, (x, y, z) in enumerate([(0.1, 0.05, 0.2), (-0.1, 0.07, 0.25), (0.02, -0.1, 0.3)])
    ]
    bodies: list[dict[str, Any]] = [
        {"name": "base", "mass": 500.0, "inertia": [[20, 1, 0], [1, 30, 0], [0, 0, 40]],
         "position": [0, 0, 0]},
        {"name": "head", "mass": 3.0,
         "inertia": [[0.03, 0, 0.001], [0, 0.035, 0], [0.001, 0, 0.05]],
         "position": [0, 0, 0.4]},
    ]  # fmt: skip
    if free_body:
        bodies.append(
            {"name": "loose", "mass": 7.0, "inertia": [[0.2, 0, 0], [0, 0.3, 0], [0, 0, 0.4]],
             "position": [2, 0, 0]}
        )  # fmt: skip
    return Machine.from_dict({"name": "soft under stiff", "bodies": bodies, "elements": elements})
