"""Sign-in through OpenID Connect: ``GET /auth/oidc/login`` sends the browser to the
identity provider, ``GET /auth/oidc/callback`` comes back with a code and answers
with the same session bearer as ``POST /auth/login`` (``LoginPublic``).

The person is found by the provider's subject, or created on their first sign-in;
their role follows the provider's role claim at every sign-in
(``TOWFLEET_OIDC_ROLE_MAP``), and a person whose claim maps to no role is refused
with a 403 saying so. 404 when no provider is configured (``TOWFLEET_OIDC_ISSUER``).

For a dashboard tab (``server.handoffs``): the dashboard registers a handoff
(``POST /auth/oidc/handoffs``) and shows its ``login_url``; the person signs in in
a new browser tab, the callback binds the session to the handoff and shows a page
saying so, and the dashboard claims it (``POST /auth/oidc/handoffs/{nonce}/claim``)
with the credential it registered with.
"""

from __future__ import annotations

from html import escape
from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Path, Query, Request, status
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from pydantic import BaseModel, Field

from server.api.deps import DispatcherDep, ViewerDep, count_refusal
from server.api.errors import AUTH, responses
from server.domain.errors import AuthError, Forbidden, Unauthenticated
from server.handoffs import UnknownHandoff
from server.oidc import OidcClient
from server.schemas_auth import LoginPublic
from server.services.dispatcher import Dispatcher

router = APIRouter(prefix="/auth/oidc", tags=["auth"])
_ERRORS = responses(*AUTH, 404, 422, 502)
Param = Annotated[str | None, Query(max_length=2048)]
Nonce = Annotated[str, Path(min_length=16, max_length=128, pattern=r"^[A-Za-z0-9_-]+$")]
HANDOFF = Query(
    min_length=16,
    max_length=128,
    pattern=r"^[A-Za-z0-9_-]+$",
    description="a dashboard's sign-in handoff (POST /auth/oidc/handoffs)",
)
_HTML = {"content": {"text/html": {}}, "description": "a page for the person (handoff)"}


class HandoffPublic(BaseModel):
    """A registered handoff: show ``login_url`` to the person, then claim ``nonce``."""

    nonce: str = Field(description="one-time; claim it with the same credential")
    login_url: str = Field(description="where the person signs in, in a new browser tab")
    provider_name: str = Field(description="TOWFLEET_OIDC_PROVIDER_NAME, for the link")
    expires_in_s: float = Field(description="the handoff is forgotten after this long")


class HandoffClaimPublic(BaseModel):
    """``pending`` until the person has signed in; then, once, their session."""

    status: Literal["pending", "signed_in"]
    session: LoginPublic | None = None


def _client(dispatcher: Dispatcher) -> OidcClient:
    if dispatcher.oidc is None:
        raise HTTPException(
            status.HTTP_404_NOT_FOUND,
            "OpenID Connect sign-in is not configured on this dispatcher "
            "(TOWFLEET_OIDC_ISSUER, _CLIENT_ID, _CLIENT_SECRET)",
        )
    return dispatcher.oidc


def _page(title: str, text: str, status_code: int = 200) -> HTMLResponse:
    """A plain page for the person's browser tab (no script, no style: the API's CSP)."""
    body = (
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>"
        f"<title>TowFleet: {escape(title)}</title></head>"
        f"<body><h1>{escape(title)}</h1><p>{escape(text)}</p></body></html>"
    )
    return HTMLResponse(body, status_code=status_code)


def _public(login: LoginPublic | None) -> HandoffClaimPublic:
    if login is None:
        return HandoffClaimPublic(status="pending")
    return HandoffClaimPublic(status="signed_in", session=login)


@router.get(
    "/login",
    status_code=302,
    response_class=RedirectResponse,
    responses={302: {"description": "to the identity provider's sign-in page"}, **_ERRORS},
)
async def oidc_login(
    request: Request,
    dispatcher: DispatcherDep,
    handoff: Annotated[str | None, HANDOFF] = None,
) -> Response:
    """Start a sign-in at the identity provider (open this in the browser)."""
    client = _client(dispatcher)
    if handoff is not None and not dispatcher.handoffs.pending(handoff):
        return _page("Sign-in link expired", UnknownHandoff().reason, status.HTTP_404_NOT_FOUND)
    url = await client.start(str(request.url_for("oidc_callback")), handoff=handoff)
    return RedirectResponse(url, status_code=status.HTTP_302_FOUND)


@router.get("/callback", response_model=LoginPublic, responses={**_ERRORS, 200: _HTML})
async def oidc_callback(
    request: Request,
    dispatcher: DispatcherDep,
    code: Param = None,
    state: Param = None,
    error: Param = None,
    error_description: Param = None,
) -> LoginPublic | Response:
    """Where the provider sends the browser back: a session bearer for the person, or,
    for a dashboard's handoff, a page saying they are signed in there."""
    client = _client(dispatcher)
    handoff = client.handoff_of(state)
    try:
        if error or not code or not state:
            why = error_description or error or "no code or state in the callback"
            raise Unauthenticated(f"the identity provider did not sign you in: {why}")
        identity = await client.finish(code, state)
        signed = await dispatcher.accounts.sign_in_oidc(identity)
    except AuthError as exc:
        if handoff is None:
            count_refusal(request)
            raise
        dispatcher.handoffs.refuse(handoff, exc)
        count_refusal(request)
        return _page("Not signed in", exc.reason, 403 if isinstance(exc, Forbidden) else 401)
    login = LoginPublic(
        access_token=signed.token,
        expires_at=signed.expires_at,
        username=signed.username,
        role=signed.role,
    )
    if handoff is None:
        return login
    if not dispatcher.handoffs.bind(handoff, signed):
        await dispatcher.accounts.revoke(signed.session_id)
        return _page("Sign-in link expired", UnknownHandoff().reason, status.HTTP_404_NOT_FOUND)
    return _page(
        f"Signed in as {signed.username}",
        "Go back to the TowFleet dashboard tab: it now shows your controls. "
        "You may close this tab.",
    )


@router.post("/handoffs", response_model=HandoffPublic, status_code=201, responses=_ERRORS)
async def create_handoff(
    principal: ViewerDep, request: Request, dispatcher: DispatcherDep
) -> HandoffPublic:
    """Register a dashboard tab's sign-in: a one-time nonce bound to this credential."""
    client = _client(dispatcher)
    await dispatcher.revoke_unclaimed_handoffs()
    nonce, ttl_s = dispatcher.handoffs.register(principal.token_id)
    redirect = client.config.redirect_url
    login = (
        redirect.rsplit("/", 1)[0] + "/login"  # as browsers reach the dispatcher
        if redirect
        else str(request.url_for("oidc_login"))
    )
    return HandoffPublic(
        nonce=nonce,
        login_url=f"{login}?handoff={nonce}",
        provider_name=client.config.provider_name,
        expires_in_s=ttl_s,
    )


@router.post("/handoffs/{nonce}/claim", response_model=HandoffClaimPublic, responses=_ERRORS)
async def claim_handoff(
    nonce: Nonce, principal: ViewerDep, dispatcher: DispatcherDep
) -> HandoffClaimPublic:
    """The person's session once they signed in (then the handoff is gone); ``pending``
    before; the provider's or TowFleet's refusal (401, 403) if they were refused."""
    _client(dispatcher)
    await dispatcher.revoke_unclaimed_handoffs()
    claimed = dispatcher.handoffs.claim(nonce, principal.token_id)
    if claimed.refused is not None:
        raise claimed.refused
    signed = claimed.signed
    if signed is None:
        return _public(None)
    return _public(
        LoginPublic(
            access_token=signed.token,
            expires_at=signed.expires_at,
            username=signed.username,
            role=signed.role,
        )
    )
