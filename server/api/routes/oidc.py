"""Sign-in through OpenID Connect: ``GET /auth/oidc/login`` sends the browser to the
identity provider, ``GET /auth/oidc/callback`` comes back with a code and answers
with the same session bearer as ``POST /auth/login`` (``LoginPublic``).

The person is found by the provider's subject, or created on their first sign-in;
their role follows the provider's role claim at every sign-in
(``TOWFLEET_OIDC_ROLE_MAP``), and a person whose claim maps to no role is refused
with a 403 saying so. 404 when no provider is configured (``TOWFLEET_OIDC_ISSUER``).
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, Request, status
from fastapi.responses import RedirectResponse

from server.api.deps import DispatcherDep, count_refusal
from server.api.errors import AUTH, responses
from server.domain.errors import AuthError, Unauthenticated
from server.oidc import OidcClient
from server.schemas_auth import LoginPublic
from server.services.dispatcher import Dispatcher

router = APIRouter(prefix="/auth/oidc", tags=["auth"])
_ERRORS = responses(*AUTH, 404, 422, 502)
Param = Annotated[str | None, Query(max_length=2048)]


def _client(dispatcher: Dispatcher) -> OidcClient:
    if dispatcher.oidc is None:
        raise HTTPException(
            status.HTTP_404_NOT_FOUND,
            "OpenID Connect sign-in is not configured on this dispatcher "
            "(TOWFLEET_OIDC_ISSUER, _CLIENT_ID, _CLIENT_SECRET)",
        )
    return dispatcher.oidc


@router.get(
    "/login",
    status_code=302,
    response_class=RedirectResponse,
    responses={302: {"description": "to the identity provider's sign-in page"}, **_ERRORS},
)
async def oidc_login(request: Request, dispatcher: DispatcherDep) -> RedirectResponse:
    """Start a sign-in at the identity provider (open this in the browser)."""
    client = _client(dispatcher)
    url = await client.start(str(request.url_for("oidc_callback")))
    return RedirectResponse(url, status_code=status.HTTP_302_FOUND)


@router.get("/callback", response_model=LoginPublic, responses=_ERRORS)
async def oidc_callback(
    request: Request,
    dispatcher: DispatcherDep,
    code: Param = None,
    state: Param = None,
    error: Param = None,
    error_description: Param = None,
) -> LoginPublic:
    """Where the provider sends the browser back: a session bearer for the person."""
    client = _client(dispatcher)
    try:
        if error or not code or not state:
            why = error_description or error or "no code or state in the callback"
            raise Unauthenticated(f"the identity provider did not sign you in: {why}")
        identity = await client.finish(code, state)
        signed = await dispatcher.accounts.sign_in_oidc(identity)
    except AuthError:
        count_refusal(request)
        raise
    return LoginPublic(
        access_token=signed.token,
        expires_at=signed.expires_at,
        username=signed.username,
        role=signed.role,
    )
