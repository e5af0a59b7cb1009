"""API keys and the caller's identity."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, Strict

RoleName = Literal["viewer", "engineer", "admin"]
# printable, one line: the name appears in the audit of everything the key makes
KeyName = Annotated[
    str, Strict(), Field(min_length=1, max_length=200, pattern=r"^[^\x00-\x1f\x7f]+$")
]


class KeyCreate(BaseModel):
    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"example": {"name": "CMMS", "role": "engineer"}}
    )

    name: KeyName = Field(description="who or what uses the key (shown in the audit)")
    role: RoleName = Field(description="viewer < engineer < admin")


class KeyOut(BaseModel):
    id: int
    name: str
    role: RoleName
    prefix: str = Field(description="the key's first characters, to tell keys apart")
    local: bool = Field(description="the first-start local user (no secret known)")
    created_at: datetime
    created_by: str | None
    last_used_at: datetime | None = Field(description="updated at most once a minute")
    revoked_at: datetime | None


class KeyCreated(KeyOut):
    key: str = Field(description="the secret: shown this once, only its hash is stored")


class WhoAmI(BaseModel):
    key_id: int
    name: str
    role: RoleName
    via: Literal["key", "session"]
    actor: str = Field(description="the audit label of what this caller makes")
