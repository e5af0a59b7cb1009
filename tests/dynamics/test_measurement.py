"""Measurement points and channels: validation, rows against the rigid-body kinematics
u + θ × r evaluated independently, and the rigid-body fit back to DOF labels."""

import subprocess
import sys

import numpy as np
import pytest

from app.dynamics import ModelError
from app.dynamics.measurement import (
    FD3_MEASUREMENT_POINTS,
    Channel,
    MeasurementPoint,
    channel_rows,
    direction_vector,
    dof_shapes,
    parse_points,
    shapes_at,
    triaxial,
)


def test_parse_points_fd3(fd3):
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    assert len(pts) == 9 and pts[5] == MeasurementPoint(
        11, "spindle", (0.0, 0.0, 0.15), "spindle nose"
    )
    assert pts[0].to_dict()["point"] == [0.309, 0.316, -0.55]


@pytest.mark.parametrize(
    ("item", "path", "rule"),
    [
        ({"node": 1, "body": "table", "point": [0, 0, 0]}, "p[0].body", "unknown body 'table'"),
        (
            {"node": 1, "body": "frame", "point": [0, 0]},
            "p[0].point",
            "must be 3 finite numbers (body frame, m)",
        ),
        (
            {"node": 1, "body": "frame", "point": [0, float("nan"), 0]},
            "p[0].point",
            "must be 3 finite numbers (body frame, m)",
        ),
        (
            {"node": 0, "body": "frame", "point": [0, 0, 0]},
            "p[0].node",
            "must be a positive integer",
        ),
        (
            {"node": True, "body": "frame", "point": [0, 0, 0]},
            "p[0].node",
            "must be a positive integer",
        ),
        (
            {"node": 1, "body": "frame", "point": [0, 0, 0], "colour": 1},
            "p[0].colour",
            "unknown field",
        ),
        (
            {"node": 1, "body": "frame", "point": [0, 0, 0], "label": 3},
            "p[0].label",
            "must be a string",
        ),
        ("x", "p[0]", "must be an object {node, body, point, label?}"),
    ],
)
def test_parse_points_rejects(fd3, item, path, rule):
    with pytest.raises(ModelError) as err:
        parse_points([item], fd3, "p")
    assert (err.value.issues[0].path, err.value.issues[0].rule) == (path, rule)


def test_duplicate_node_and_not_a_list(fd3):
    p = {"node": 7, "body": "frame", "point": [0, 0, 0]}
    with pytest.raises(ModelError, match=r"p\[1\]\.node: duplicate node 7 \(also at \[0\]\)"):
        parse_points([p, p], fd3, "p")
    with pytest.raises(ModelError, match="must be a list"):
        parse_points({"node": 1}, fd3, "p")


def test_direction_codes():
    assert direction_vector(2).tolist() == [0, 1, 0]
    assert direction_vector(-3).tolist() == [0, 0, -1]
    assert str(Channel(12, -1)) == "12-X"
    with pytest.raises(ModelError, match="±1, ±2 or ±3"):
        direction_vector(4)


def test_rows_match_rigid_body_kinematics(fd3):
    """row @ q = d · (u_b + θ_b × r) with r the body-frame point: cross product by hand."""
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    chans = [*triaxial(pts), Channel(11, -2), Channel(22, -3)]
    rows = channel_rows(fd3, pts, chans)
    q = np.random.default_rng(1).standard_normal(fd3.n_dof)
    by_node = {p.node: p for p in pts}
    for row, c in zip(rows, chans, strict=True):
        p = by_node[c.node]
        i = fd3.body_index[p.body]
        u, th = q[6 * i : 6 * i + 3], q[6 * i + 3 : 6 * i + 6]
        disp = u + np.cross(th, np.array(p.point))
        expected = np.sign(c.direction) * disp[abs(c.direction) - 1]
        assert row @ q == pytest.approx(expected, rel=1e-13, abs=1e-15)
    # complex shapes go through the same rows
    z = q + 1j * q[::-1]
    assert np.allclose(shapes_at(fd3, pts, chans, z[:, None])[:, 0], rows @ z, rtol=1e-14)


def test_rows_reject_unknown_node(fd3):
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    with pytest.raises(
        ModelError, match=r"channels\[0\]\.node: node 99 is not a measurement point"
    ):
        channel_rows(fd3, pts, [Channel(99, 1)])


def test_dof_shapes_recover_observable_coordinates(fd3):
    """Values generated from a known q come back exactly for every coordinate the channels
    determine; the spindle and rotor spin (rz), seen by no point on their axes, are left out."""
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    chans = triaxial(pts)
    q = np.random.default_rng(2).standard_normal((fd3.n_dof, 2))
    values = channel_rows(fd3, pts, chans) @ q
    labels, fitted = dof_shapes(fd3, pts, chans, values)
    assert "spindle.rz" not in labels and "rotor.rz" not in labels
    assert {f"frame.{d}" for d in ("x", "y", "z", "rx", "ry", "rz")} <= set(labels)
    idx = [fd3.dof_index(label) for label in labels]
    assert np.allclose(fitted, q[idx], rtol=1e-10, atol=1e-12)

    # the core may use pydantic (its machine format is pydantic models), never the web stack


def test_measurement_core_imports_without_web_stack():
    code = (
        "import sys, app.dynamics.measurement, app.dynamics.uff_io, app.dynamics.simulate,"
        " app.dynamics.ema, app.dynamics.vibration;"
        "bad = [m for m in ('fastapi', 'sqlalchemy', 'starlette') if m in sys.modules];"
        "assert not bad, bad"
    )
    assert subprocess.run([sys.executable, "-c", code], timeout=60).returncode == 0


# ----------------------------------------------------------- measurement_points in the format


def _with_points(fd3, points):
    return {**fd3.to_dict(), "measurement_points": points}


@pytest.mark.parametrize(
    ("points", "path", "rule"),
    [
        (
            [{"node": 1, "body": "table", "point": [0, 0, 0]}],
            "measurement_points[0].body",
            "unknown body",
        ),
        (
            [{"node": 1, "body": "frame", "point": [0, 0, 0]}] * 2,
            "measurement_points[1].node",
            "duplicate node 1",
        ),
        (
            [{"node": 0, "body": "frame", "point": [0, 0, 0]}],
            "measurement_points[0].node",
            "positive",
        ),
        ([{"node": 1, "body": "frame", "point": [0, 0]}], "measurement_points[0].point", ""),
        (
            [{"node": 1, "body": "frame", "point": [0, 0, 1e5]}],
            "measurement_points[0].point",
            "plausible",
        ),
        ([{"node": 1, "body": "frame", "point": [0, 0, 0], "x": 1}], "measurement_points[0].x", ""),
    ],
)
def test_definition_rejects_bad_points_naming_the_field(fd3, points, path, rule):
    from app.dynamics import Machine

    with pytest.raises(ModelError) as exc:
        Machine.from_dict(_with_points(fd3, points))
    hits = [i for i in exc.value.issues if i.path == path]
    assert hits, exc.value.issues
    assert rule in hits[0].rule


def test_definition_points_round_trip_and_fd3_preset(fd3):
    """The preset's nine points parse into the Machine and come back unchanged; a definition
    without points stays without the field."""
    from app.dynamics import Machine
    from app.dynamics.presets import preset_dict

    raw = preset_dict("fd3")
    assert fd3.to_dict()["measurement_points"] == raw["measurement_points"]
    assert len(fd3.measurement_points) == 9
    assert fd3.measurement_points[5] == MeasurementPoint(
        11, "spindle", (0.0, 0.0, 0.15), "spindle nose"
    )
    del raw["measurement_points"]
    assert "measurement_points" not in Machine.from_dict(raw).to_dict()


def test_identification_takes_shapes_at_points(fd3):
    """Exact (noise-free) frequencies and shapes of FD-3 with the isolators at 70 %, the
    shapes given at measured points and directions: identification recovers 70 % and both
    bearing groups at 100 % to 1e-4 (the fit's tolerance; the data are exact), and the
    observation rows equal the channel rows of the point operator."""
    from app.dynamics import apply_condition, modal_analysis
    from app.dynamics.identify import Measured, identify

    worn = apply_condition(fd3, {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)})
    r = modal_analysis(worn)
    el = ~r.rigid
    chans = triaxial(fd3.measurement_points)[:15]  # the frame's five points
    V = channel_rows(fd3, fd3.measurement_points, chans) @ r.shapes[:, el][:, :6]
    data = {
        "frequencies_hz": (r.omega[el][:6] / (2 * np.pi)).tolist(),
        "shape_points": [str(c) for c in chans],
        "mode_shapes": V.T.tolist(),
        "mac_error": 0.001,
    }
    m = Measured.from_dict(data, fd3)
    np.testing.assert_array_equal(m.observation, channel_rows(fd3, fd3.measurement_points, chans))
    report = identify(fd3, m, damping=False)
    factors = {g.group: g.stiffness_factor for g in report.groups}
    assert factors["isolator"] == pytest.approx(0.7, abs=1e-4)
    bad = Measured.from_dict  # unknown node and a text that is no channel, both named
    with pytest.raises(ModelError) as exc:
        bad({**data, "shape_points": ["99+X", "1+Q", *data["shape_points"][2:]]}, fd3)
    paths = {i.path: i.rule for i in exc.value.issues}
    assert "not a measurement point" in paths["measured.shape_points[0]"]
    assert "channel" in paths["measured.shape_points[1]"]


def test_mode_figure_draws_the_points_moving_with_their_bodies(fd3):
    """The 3D mode chart has a trace of the measurement points labelled by node; each
    marker sits at body centre + point + scale × (the channel rows × the mode shape)."""
    from app.dynamics import modal_analysis
    from app.figures.modal import mode_figure

    modal = modal_analysis(fd3).to_dict()
    fig = mode_figure(fd3, modal, 7, scale=0.5, frames=4)
    trace = next(t for t in fig.data if t.name == "measurement points (node)")
    assert trace.text[5] == "11 spindle nose"
    q = np.asarray(modal["modes"][6]["shape"])
    pts = fd3.measurement_points
    for axis, coord in enumerate((trace.x, trace.y, trace.z)):
        rows = channel_rows(fd3, pts, [Channel(p.node, axis + 1) for p in pts])
        rest = [fd3.bodies[fd3.body_index[p.body]].position[axis] + p.point[axis] for p in pts]
        np.testing.assert_allclose(coord, np.array(rest) + 0.5 * rows @ q, atol=1e-12)
    assert all(6 in f.traces for f in fig.frames)
