"""``GET /users`` (admin): the people who sign in, with their lock state."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.deps import AdminDep, DispatcherDep
from server.api.errors import AUTH, responses
from server.schemas_auth import UserPublic

router = APIRouter(prefix="/users", tags=["users"])


@router.get("", response_model=list[UserPublic], responses=responses(*AUTH))
async def list_users(_principal: AdminDep, dispatcher: DispatcherDep) -> list[UserPublic]:
    """Every account, with failed sign-ins in a row and ``locked_until`` while locked."""
    return [
        UserPublic(
            username=u.username,
            role=u.role,  # type: ignore[arg-type]
            sign_in="oidc" if u.oidc_subject else "password",
            disabled=u.disabled_at is not None,
            failed_logins=f.failed_logins if f is not None else 0,
            locked_until=f.locked_until if f is not None else None,
            last_login_at=u.last_login_at,
            created_at=u.created_at,
        )
        for u, f in await dispatcher.accounts.users()
    ]
