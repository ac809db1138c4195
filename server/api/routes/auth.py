"""Signing in: ``POST /auth/login`` gives a person's session bearer, ``/auth/logout``
ends it, ``GET /auth/me`` says whose a bearer is.

A wrong username or password is a 401 (the same sentence for both), answered
more slowly with each failure in a row; after ``TOWFLEET_LOGIN_MAX_FAILURES`` the
account is locked for ``TOWFLEET_LOGIN_LOCKOUT_S`` (429 with ``Retry-After``),
and refused sign-ins count against the client address's limit on refused
credentials (``server.api.deps``): the browser's, for a sign-in a trusted
dashboard forwards. Machine tokens are not signed out here: they
are revoked with ``towfleet tokens revoke``.
"""

from __future__ import annotations

from fastapi import APIRouter, Request, Response, status

from server.api.deps import BearerDep, DispatcherDep, ViewerDep, client_address, count_refusal
from server.api.errors import AUTH, WITH_BODY, responses
from server.domain.errors import AuthError
from server.schemas_auth import LoginPublic, LoginRequest, MePublic

router = APIRouter(prefix="/auth", tags=["auth"])


@router.post("/login", response_model=LoginPublic, responses=responses(*WITH_BODY))
async def login(
    body: LoginRequest, request: Request, dispatcher: DispatcherDep, credentials: BearerDep
) -> LoginPublic:
    """Sign in with a username and password; the bearer lasts TOWFLEET_SESSION_HOURS.

    No credential is needed. A dashboard signing in for a browser sends its own (a
    trusted proxy's, ``TOWFLEET_TRUSTED_PROXY_TOKENS``) and the browser's address in
    ``X-Forwarded-For``, so refusals count against that browser, not the dashboard."""
    address = await client_address(request, credentials)
    try:
        signed = await dispatcher.accounts.sign_in(body.username, body.password)
    except AuthError:
        count_refusal(request, address)
        raise
    return LoginPublic(
        access_token=signed.token,
        expires_at=signed.expires_at,
        username=signed.username,
        role=signed.role,
    )


@router.post("/logout", status_code=204, response_class=Response, responses=responses(*AUTH, 422))
async def logout(
    principal: ViewerDep, credentials: BearerDep, dispatcher: DispatcherDep
) -> Response:
    """End this session: its bearer is refused from now on (422 for a machine token)."""
    assert credentials is not None  # ViewerDep refused a request without one
    await dispatcher.accounts.sign_out(principal, credentials.credentials)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get("/me", response_model=MePublic, responses=responses(*AUTH))
async def read_me(principal: ViewerDep) -> MePublic:
    return MePublic(
        username=principal.username, role=principal.role, expires_at=principal.expires_at
    )
