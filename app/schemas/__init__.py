"""Request and response models (pydantic v2). One module a concern; import from here."""

from .api import (
    ErrorBody,
    IdentifyRequest,
    InlineModalRequest,
    InlineResponseRequest,
    MachineOut,
    MachineSummary,
    ModalRequest,
    ModalResultOut,
    ResponseRequest,
    ResponseResultOut,
    RevisionOut,
    RevisionSummary,
    SnapshotCreate,
    SnapshotOut,
    SnapshotSummary,
)
from .machine import BodyDefinition, ElementDefinition, MachineDefinition

__all__ = [
    "BodyDefinition",
    "ElementDefinition",
    "ErrorBody",
    "IdentifyRequest",
    "InlineModalRequest",
    "InlineResponseRequest",
    "MachineDefinition",
    "MachineOut",
    "MachineSummary",
    "ModalRequest",
    "ModalResultOut",
    "ResponseRequest",
    "ResponseResultOut",
    "RevisionOut",
    "RevisionSummary",
    "SnapshotCreate",
    "SnapshotOut",
    "SnapshotSummary",
]
