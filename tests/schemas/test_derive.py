"""The response models made from the core's result dataclasses: the fields, their
descriptions, the alias keys, what may be left out, and undocumented keys refused."""

from __future__ import annotations

import dataclasses
import json

import pytest
from pydantic import ValidationError

from app.dynamics.campbell import CampbellMode
from app.dynamics.identify import GroupResult
from app.dynamics.zones import Zone
from app.schemas.derive import response_model
from app.schemas.results import ZonesResultOut

ZONE = Zone(
    rotor="spindle",
    order=1.0,
    number=7,
    frequency_hz=20.0,
    damping_ratio=0.02,
    at_drive_rpm=1200.0,
    drive_rpm=[1176.0, 1224.0],
    rotor_rpm=[1176.0, 1224.0],
    edges=["band", "band"],
)


def test_each_field_keeps_its_description_and_the_alias_is_documented() -> None:
    schema = response_model(Zone).model_json_schema()
    for f in dataclasses.fields(Zone):
        assert schema["properties"][f.name].get("description") == f.metadata.get("description")
    assert schema["properties"]["mode"]["description"] == "the same as number"
    assert schema["additionalProperties"] is False
    # the document has every field, defaulted or not: all are required
    assert set(schema["required"]) == {f.name for f in dataclasses.fields(Zone)} | {"mode"}


def test_the_core_s_document_validates_and_drift_does_not() -> None:
    model = response_model(Zone)
    doc = ZONE.to_dict()
    assert model.model_validate(doc).model_dump() == doc
    for broken in (
        {k: v for k, v in doc.items() if k != "index"},  # a field with a default, left out
        {k: v for k, v in doc.items() if k != "mode"},  # the alias left out
        {**doc, "unit": "rpm"},  # an undocumented key
        {**doc, "edges": ["band", "edge"]},  # outside the Literal
    ):
        with pytest.raises(ValidationError):
            model.model_validate(broken)


def test_keys_the_document_may_leave_out_are_optional() -> None:
    group = GroupResult("isolator", ["isolator-1"], 0.7, 0.01, [0.68, 0.72], "identifiable")
    doc = json.loads(json.dumps(group.to_dict()))
    assert "damping_factor" not in doc
    model = response_model(GroupResult)
    model.model_validate(doc)
    required = set(model.model_json_schema()["required"])
    assert not required & set(GroupResult.OPTIONAL_KEYS)
    assert "stiffness_reason" in required  # defaulted, but always in the document


def test_nested_results_are_the_models_the_api_names() -> None:
    # the model a nesting result refers to is the one registered first (ZoneOut), so the
    # OpenAPI document has one schema per result type
    nested = ZonesResultOut.model_fields["zones"].annotation
    assert nested == list[response_model(Zone)]
    assert response_model(Zone).__name__ == "ZoneOut"
    assert response_model(CampbellMode).__name__ == "CampbellMode"


def test_the_modal_estimate_is_its_core_document_plus_what_the_service_adds() -> None:
    """The API's modal estimate: the core's document (every field of EmaDocument and of its
    nested modes, described there), plus the chart, the measured data and who ran it."""
    from app.dynamics.ema.document import EmaDocument, EstimatedMode
    from app.schemas.measurements import ModalEstimateOut

    schema = ModalEstimateOut.model_json_schema()
    own = {f.name for f in dataclasses.fields(EmaDocument)}
    assert set(schema["properties"]) == own | {"chart", "measured", "estimated_by"}
    mode = schema["$defs"]["EstimatedMode"]
    for f in dataclasses.fields(EstimatedMode):
        assert mode["properties"][f.name]["description"] == f.metadata["description"]
    assert schema["additionalProperties"] is False and mode["additionalProperties"] is False
