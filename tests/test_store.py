"""The store's one loader of a stored machine, :func:`app.store.machines.machine_of`: of a
revision and of a snapshot (its own revision, not the machine's current one), with a
condition's factors applied, and clear errors for a definition that is no machine, one over
the limits, and a snapshot whose machine is gone."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.migrate import upgrade
from app.db.models import MachineRow, RevisionRow, utcnow
from app.db.session import make_engine, make_session_factory
from app.dynamics import ModelError, preset_dict
from app.errors import LimitExceeded, NotFound
from app.schemas import SnapshotCreate
from app.store import machines, snapshots
from app.store.machines import machine_of

SETTINGS = Settings()
#: the isolators of FD-3 at 70 % of their stiffness, their damping at 150 %
WORN = {f"isolator-{i}": {"stiffness": 0.7, "damping": 1.5} for i in range(1, 5)}


@pytest.fixture
def session(empty_database_url: str) -> Iterator[Session]:
    upgrade(empty_database_url)
    engine = make_engine(empty_database_url)
    with make_session_factory(engine)() as s:
        yield s
    engine.dispose()


def _store(session: Session, definitions: list[dict]) -> MachineRow:
    """A machine whose revisions 1, 2, … hold ``definitions`` as given (not validated:
    the store keeps what it is handed)."""
    now = utcnow()
    with session.begin():
        machine = MachineRow(
            name=definitions[-1]["name"], revision=len(definitions), created_at=now, updated_at=now
        )
        for n, d in enumerate(definitions, start=1):
            machine.revisions.append(
                RevisionRow(
                    number=n, definition=d, content_hash=f"h{n}", created_at=now, created_by="t"
                )
            )
        machines.add_machine(session, machine)
    return machine


def _snapshot(session: Session, machine: MachineRow, number: int, condition: dict):
    with session.begin():
        rev = machines.get_revision(session, machine.id, number)
        req = SnapshotCreate(label="s", condition=condition)
        return snapshots.insert_snapshot(
            session, machine.id, rev.id, req, req.condition_dict(), None, {"modes": []}, "t"
        )


def test_a_revision_gives_its_definition_as_a_machine(session):
    fd3 = preset_dict("fd3")
    machine = _store(session, [fd3])
    with session.begin():
        rev = machines.get_revision(session, machine.id, None)
    got = machine_of(session, rev, SETTINGS)
    assert got.name == "FD-3"
    assert [b.name for b in got.bodies] == [b["name"] for b in fd3["bodies"]]
    # stored and read back unchanged: the element stiffnesses of the JSON, exactly
    assert [e.stiffness.tolist() for e in got.elements] == [e["stiffness"] for e in fd3["elements"]]


def test_a_condition_scales_the_named_elements_only(session):
    fd3 = preset_dict("fd3")
    machine = _store(session, [fd3])
    with session.begin():
        rev = machines.get_revision(session, machine.id, None)
    got = machine_of(session, rev, SETTINGS, condition=WORN)
    for e, d in zip(got.elements, fd3["elements"], strict=True):
        k, b = np.array(d["stiffness"]), np.array(d["damping"])
        factor = WORN.get(d["name"], {"stiffness": 1.0, "damping": 1.0})
        # one multiplication each: equal to the last bit but for rounding (1 ulp)
        np.testing.assert_allclose(e.stiffness, factor["stiffness"] * k, rtol=1e-15)
        np.testing.assert_allclose(e.damping, factor["damping"] * b, rtol=1e-15)


def test_a_snapshot_gives_its_own_revision_not_the_current_one(session):
    old = preset_dict("fd3")
    new = preset_dict("fd3")
    new["bodies"][0]["mass"] = 2 * old["bodies"][0]["mass"]
    machine = _store(session, [old, new])
    snap = _snapshot(session, machine, 1, WORN)
    plain = machine_of(session, snap, SETTINGS)  # outside a transaction: it opens one
    assert plain.bodies[0].mass == old["bodies"][0]["mass"]
    with session.begin():  # and inside the caller's
        in_condition = machine_of(session, snap, SETTINGS, condition=snap.condition)
    k = np.array(old["elements"][0]["stiffness"])
    np.testing.assert_allclose(in_condition.elements[0].stiffness, 0.7 * k, rtol=1e-15)
    with session.begin():
        current = machines.get_revision(session, machine.id, None)
    assert machine_of(session, current, SETTINGS).bodies[0].mass == new["bodies"][0]["mass"]


def test_a_stored_definition_that_is_no_machine_names_the_field(session):
    bad = preset_dict("fd3")
    bad["bodies"][0]["mass"] = -1.0
    machine = _store(session, [bad])
    with session.begin():
        rev = machines.get_revision(session, machine.id, None)
    with pytest.raises(ModelError) as err:
        machine_of(session, rev, SETTINGS)
    assert [i.path for i in err.value.issues] == ["bodies[0].mass"]


def test_a_bad_condition_names_the_element(session):
    machine = _store(session, [preset_dict("fd3")])
    with session.begin():
        rev = machines.get_revision(session, machine.id, None)
    with pytest.raises(ModelError) as err:
        machine_of(session, rev, SETTINGS, condition={"no-such-element": {"stiffness": 0.5}})
    assert [i.path for i in err.value.issues] == ["condition.no-such-element"]


def test_the_limits_apply_and_none_means_trusted(session):
    machine = _store(session, [preset_dict("fd3")])
    with session.begin():
        rev = machines.get_revision(session, machine.id, None)
    tight = Settings(max_bodies=1)
    with pytest.raises(LimitExceeded) as err:
        machine_of(session, rev, tight)
    assert err.value.path == "bodies"
    assert machine_of(session, rev, None).name == "FD-3"  # no settings: no limits


def test_a_snapshot_of_a_deleted_machine_is_not_found(session):
    machine = _store(session, [preset_dict("fd3")])
    snap = _snapshot(session, machine, 1, {})
    with session.begin():
        machines.delete_machine(session, machine.id)
    with pytest.raises(NotFound) as err:
        machine_of(session, snap, SETTINGS)
    assert err.value.path == "id" and f"machine {machine.id}" in err.value.message
