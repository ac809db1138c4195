"""API schemas of signing in: login, the session, the people (admins' view)."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

CallerRole = Literal["viewer", "staff", "admin", "agent"]


class LoginRequest(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"username": "alice", "password": "a long passphrase"}]},
    )

    username: str = Field(min_length=1, max_length=64)
    # The length is checked by the service (a 401 tells nothing about the account).
    password: str = Field(min_length=1, max_length=1024)


class LoginPublic(BaseModel):
    """A person's session bearer: send it as ``Authorization: Bearer``; shown once."""

    access_token: str
    token_type: Literal["bearer"] = "bearer"
    expires_at: datetime = Field(description="when the session ends (TOWFLEET_SESSION_HOURS)")
    username: str
    role: Literal["staff", "admin"]


class MePublic(BaseModel):
    """Who the bearer stands for; ``username`` and ``expires_at`` are null for tokens."""

    username: str | None
    role: CallerRole
    expires_at: datetime | None


class UserPublic(BaseModel):
    username: str
    role: Literal["staff", "admin"]
    sign_in: Literal["password", "oidc"] = Field(description="how the person signs in")
    disabled: bool
    failed_logins: int = Field(description="failed password sign-ins in a row")
    locked_until: datetime | None = Field(description="refused sign-ins until then (429)")
    last_login_at: datetime | None
    created_at: datetime
