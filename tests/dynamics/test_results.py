"""Result.from_dict reads back exactly what to_dict wrote, through the JSON text the cache
keeps (``dumps(result.to_dict())``): the same typed result, nested results as their own
classes, numbers bit for bit."""

from __future__ import annotations

import json

import pytest

from app.dynamics.campbell import CampbellMode, CampbellResult, campbell
from app.dynamics.frf import FrfOutput, FrfResult, frf
from app.dynamics.harmonic import HarmonicResult, harmonic
from app.dynamics.unbalance import UnbalancePoint, UnbalanceResult, unbalance_response
from app.dynamics.zones import Nominal, Zone, ZonesResult, resonance_zones
from app.services.compute import dumps

NOSE = {"body": "spindle", "point": [0.0, 0.0, 0.15], "direction": "x"}


@pytest.fixture(scope="module")
def results(fd3):
    """Small runs of each operating analysis of FD-3 (few points: only the round trip is
    under test)."""
    return [
        frf(fd3, NOSE, [NOSE], 2.0, 150.0, 50),
        harmonic(fd3, 50.0, [{"body": "spindle", "force": [1.0, 0, 0]}], [{"body": "frame"}]),
        unbalance_response(fd3, None, 15),
        resonance_zones(fd3, None, 30),
        campbell(fd3, 8),
    ]


def test_from_dict_inverts_to_dict_through_json(results):
    """Exact equality (dataclass ==, floats compared exactly): JSON text round-trips every
    finite float64, and from_dict converts none of them."""
    for result in results:
        back = type(result).from_dict(json.loads(dumps(result.to_dict())))
        assert back == result
        assert dumps(back.to_dict()) == dumps(result.to_dict())


def test_nested_results_come_back_as_their_classes(results):
    f, _, unb, zones, camp = (type(r).from_dict(json.loads(dumps(r.to_dict()))) for r in results)
    assert isinstance(f, FrfResult) and all(isinstance(o, FrfOutput) for o in f.outputs)
    assert isinstance(unb, UnbalanceResult)
    assert all(isinstance(p, UnbalancePoint) for p in unb.points)
    assert isinstance(zones, ZonesResult) and isinstance(zones.nominal, Nominal)
    assert all(isinstance(z, Zone) for z in zones.zones)
    assert isinstance(camp, CampbellResult) and camp.modes
    assert all(isinstance(m, CampbellMode) for m in camp.modes)


def test_alias_keys_are_ignored_and_missing_fields_refused(results):
    """CampbellMode's document carries "mode" (an alias of number): not a field, so not
    passed on; a document without a required field is refused, not half read."""
    doc = json.loads(dumps(results[-1].to_dict()))
    assert "mode" in doc["modes"][0]
    assert CampbellResult.from_dict(doc).modes[0].number == doc["modes"][0]["number"]
    del doc["nominal_rpm"]
    with pytest.raises(TypeError, match="nominal_rpm"):
        CampbellResult.from_dict(doc)
    assert (
        HarmonicResult.from_dict(json.loads(dumps(results[1].to_dict()))).outputs[0].body == "frame"
    )
