"""Every validation rule, with the field path and the rule in the message."""

import copy
import math

import numpy as np
import pytest

from app.dynamics import Body, Machine, ModelError, preset_dict


def _fd3():
    return copy.deepcopy(preset_dict("fd3"))


def _set(path, value):
    def edit(d):
        target = d
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value
        return d

    return edit


def _del(path):
    def edit(d):
        target = d
        for key in path[:-1]:
            target = target[key]
        del target[path[-1]]
        return d

    return edit


CASES = [
    # non-finite numbers
    (_set(["bodies", 0, "mass"], math.nan), "bodies[0].mass: must be a finite number"),
    (_set(["bodies", 1, "inertia", 0, 0], math.inf), "bodies[1].inertia[0][0]: must be a finite number"),
    (_set(["elements", 2, "stiffness", 1], math.nan), "elements[2].stiffness[1]: must be a finite number"),
    (_set(["elements", 0, "point_a", 2], 10**400), "elements[0].point_a[2]: must be a finite number"),
    # mass ≤ 0
    (_set(["bodies", 2, "mass"], 0.0), "bodies[2].mass: must be > 0"),
    (_set(["bodies", 0, "mass"], -5), "bodies[0].mass: must be > 0"),
    # inertia
    (_set(["bodies", 0, "inertia", 0, 1], 0.5), "bodies[0].inertia: not symmetric"),
    (_set(["bodies", 1, "inertia"], [[1, 0, 0], [0, -1, 0], [0, 0, 1]]), "bodies[1].inertia: not positive definite"),
    (_set(["bodies", 1, "inertia"], [[1, 2, 0], [2, 1, 0], [0, 0, 1]]), "bodies[1].inertia: not positive definite"),
    (_set(["bodies", 1, "inertia"], [[1, 0, 0], [0, 1, 0], [0, 0, 3]]), "bodies[1].inertia: principal moments violate the triangle inequality"),
    # names: empty, unknown, duplicate
    (_set(["bodies", 1, "name"], ""), "bodies[1].name: must not be empty"),
    (_set(["bodies", 1, "name"], "   "), "bodies[1].name: must not be empty"),
    (_set(["elements", 3, "name"], ""), "elements[3].name: must not be empty"),
    (_set(["bodies", 2, "name"], "spindle"), "bodies[2].name: duplicate name 'spindle'"),
    (_set(["elements", 1, "name"], "isolator-1"), "elements[1].name: duplicate name 'isolator-1'"),
    (_set(["elements", 0, "body_a"], "table"), "elements[0].body_a: unknown body 'table'"),
    (_set(["elements", 4, "body_b"], "motor"), "elements[4].body_b: unknown body 'motor'"),
    (_set(["bodies", 0, "name"], 7), "bodies[0].name: must be a string"),
    # self-joining element
    (_set(["elements", 4, "body_b"], "frame"), "elements[4].body_b: joins body 'frame' to itself"),
    # negative stiffness / damping
    (_set(["elements", 5, "stiffness", 0], -1.0), "elements[5].stiffness[0]: must be >= 0"),
    (_set(["elements", 6, "damping", 2], -0.1), "elements[6].damping[2]: must be >= 0"),
    # wrong vector lengths / shapes
    (_set(["elements", 0, "point_a"], [0.1, 0.2]), "elements[0].point_a: must be a vector of 3 numbers"),
    (_set(["elements", 7, "damping"], [1, 2, 3, 4]), "elements[7].damping: must be a vector of 3 numbers"),
    (_set(["bodies", 0, "position"], [0, 0]), "bodies[0].position: must be a vector of 3 numbers"),
    (_set(["bodies", 0, "inertia"], [[1, 0], [0, 1]]), "bodies[0].inertia: must be a 3×3 matrix"),
    (_set(["bodies", 0, "inertia", 2], [0, 1]), "bodies[0].inertia[2]: must be a vector of 3 numbers"),
    (_set(["bodies", 0, "inertia"], 5.0), "bodies[0].inertia: must be a 3×3 matrix"),
    # structure and types
    (_set(["bodies"], []), "bodies: must contain at least one body"),
    (_set(["bodies"], {"frame": {}}), "bodies: must be a list"),
    (_set(["elements"], "none"), "elements: must be a list"),
    (_set(["bodies", 0, "mass"], "heavy"), "bodies[0].mass: must be a number"),
    (_set(["bodies", 0, "mass"], True), "bodies[0].mass: must be a number"),
    (_set(["bodies", 0, "mass"], None), "bodies[0].mass: must be a number"),
    (_del(["bodies", 0, "mass"]), "bodies[0].mass: required"),
    (_del(["elements", 4, "point_b"]), "elements[4].point_b: required"),
    (_del(["name"]), "name: required"),
    (_set(["name"], ""), "name: must not be empty"),
    (_set(["bodies", 0, "colour"], "red"), "bodies[0].colour: unknown field"),
    (_set(["elements", 0, "stifness"], [1, 2, 3]), "elements[0].stifness: unknown field"),
    (_set(["bodies", 1], "spindle"), "bodies[1]: must be an object"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("edit", "message"),
    CASES,
    ids=[c[1].split(":")[0] + "|" + c[1].split(": ")[1][:24] for c in CASES],
)
def test_rule_message(edit, message):
    with pytest.raises(ModelError) as err:
        Machine.from_dict(edit(_fd3()))
    assert message in str(err.value)
    path, rule = message.split(": ", 1)
    assert any(i.path == path and i.rule.startswith(rule) for i in err.value.issues)


def test_all_issues_reported_at_once():
    d = _fd3()
    d["bodies"][0]["mass"] = -1
    d["elements"][0]["stiffness"][0] = -1
    with pytest.raises(ModelError) as err:
        Machine.from_dict(d)
    assert [i.path for i in err.value.issues] == ["bodies[0].mass", "elements[0].stiffness[0]"]


def test_not_an_object():
    with pytest.raises(ModelError, match="must be an object"):
        Machine.from_dict([1, 2, 3])


def test_direct_construction_is_validated_too():
    body = Body(name="b", mass=-1.0, inertia=np.eye(3), position=np.zeros(3))
    with pytest.raises(ModelError, match=r"bodies\[0\].mass: must be > 0"):
        Machine(name="m", bodies=(body,), elements=())


def test_round_trip(fd3):
    again = Machine.from_dict(fd3.to_dict())
    assert again.to_dict() == fd3.to_dict()


def test_ground_point_defaults_to_the_rest_position():
    d = _fd3()
    d["bodies"][0]["position"] = [1.0, 2.0, 3.0]
    del d["elements"][0]["point_b"]
    m = Machine.from_dict(d)
    np.testing.assert_allclose(
        m.elements[0].point_b, np.add([1, 2, 3], d["elements"][0]["point_a"])
    )


def test_a_list_over_the_format_cap_names_the_cap_and_its_setting():
    """25,000 bodies (over the 20,000 cap): the message says so, not 'must be a list'."""
    from app.dynamics.definition import LIST_MAX

    body = {"name": "b", "mass": 1.0, "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}
    with pytest.raises(ModelError) as exc:
        Machine.from_dict({"name": "x", "bodies": [body] * (LIST_MAX["bodies"] + 5000)})
    assert (
        str(exc.value)
        == "bodies: 25000 is over the limit of 20000 (MAX_BODIES cannot be set higher)"
    )
