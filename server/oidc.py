"""Sign-in through a hospital's OpenID Connect provider: the authorization code flow.

``OidcClient.start`` makes the provider's authorization URL (state, nonce, PKCE
S256, from Authlib) and remembers the attempt for ``PENDING_TTL_S``;
``finish`` takes the callback's ``code`` and ``state``, exchanges the code at the
token endpoint (client secret, code verifier), checks the ID token's signature
against the provider's JWKS (joserfc) and its claims with Authlib's
``CodeIDToken`` (issuer, audience, expiry, nonce, ``at_hash``), and maps the role
claim to a TowFleet role (``role_of``). Configured by ``TOWFLEET_OIDC_*``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import httpx
from authlib.common.security import generate_token
from authlib.oauth2.rfc6749.parameters import prepare_grant_uri
from authlib.oauth2.rfc7636 import create_s256_code_challenge
from authlib.oidc.core import CodeIDToken
from joserfc import jwt
from joserfc.errors import JoseError
from joserfc.jwk import KeySet
from joserfc.jws import JWSRegistry

from server.domain.errors import DomainError, Forbidden, Unauthenticated
from server.settings import Settings

PENDING_TTL_S = 600.0  # [s] a sign-in started at the provider must come back within this
MAX_PENDING = 10_000
ALGORITHMS = ["RS256", "RS384", "RS512", "PS256", "ES256", "ES384"]
ROLE_ORDER = ("admin", "staff")  # the highest mapped role wins


class ProviderUnavailable(DomainError):
    """502: the identity provider did not answer, or answered nonsense."""


@dataclass(frozen=True, slots=True)
class OidcConfig:
    issuer: str
    client_id: str
    client_secret: str
    redirect_url: str | None
    scopes: str
    role_claim: str
    role_map: dict[str, str]
    username_claim: str
    provider_name: str = "single sign-on"

    @classmethod
    def from_settings(cls, settings: Settings) -> OidcConfig | None:
        if not settings.oidc_issuer:
            return None
        secret = settings.oidc_client_secret
        return cls(
            issuer=settings.oidc_issuer.rstrip("/"),
            client_id=settings.oidc_client_id or "",
            client_secret=secret.get_secret_value() if secret else "",
            redirect_url=settings.oidc_redirect_url,
            scopes=settings.oidc_scopes,
            role_claim=settings.oidc_role_claim,
            role_map=dict(settings.oidc_role_map),
            username_claim=settings.oidc_username_claim,
            provider_name=settings.oidc_provider_name,
        )


@dataclass(frozen=True, slots=True)
class _Pending:
    nonce: str
    verifier: str
    redirect_url: str
    expires_s: float
    handoff: str | None  # a dashboard tab waiting for this sign-in (server.handoffs)


@dataclass(frozen=True, slots=True)
class OidcIdentity:
    """A verified sign-in: who (``issuer sub``), their name and mapped role, and the
    dashboard handoff it was started for (None: a plain sign-in)."""

    subject: str
    username: str
    role: str
    handoff: str | None = None


def role_of(claims: dict[str, Any], config: OidcConfig) -> str:
    """The TowFleet role the role claim maps to; ``Forbidden`` naming what was seen."""
    raw = claims.get(config.role_claim)
    values = [raw] if isinstance(raw, str) else [v for v in raw or [] if isinstance(v, str)]
    mapped = {config.role_map[v] for v in values if v in config.role_map}
    for role in ROLE_ORDER:
        if role in mapped:
            return role
    seen = ", ".join(repr(v) for v in values[:10]) or "nothing"
    wanted = ", ".join(repr(v) for v in config.role_map) or "none (TOWFLEET_OIDC_ROLE_MAP)"
    raise Forbidden(
        f"your identity provider account has no TowFleet role: claim {config.role_claim!r} "
        f"holds {seen}, and the values that give a role are {wanted}; "
        "ask your IT department to add you to one"
    )


class OidcClient:
    def __init__(self, config: OidcConfig, *, timeout_s: float = 10.0) -> None:
        self.config = config
        self.timeout_s = timeout_s
        self._metadata: dict[str, Any] | None = None
        self._jwks: KeySet | None = None
        self._pending: dict[str, _Pending] = {}

    async def _get_json(self, url: str) -> dict[str, Any]:
        try:
            async with httpx.AsyncClient(timeout=self.timeout_s) as http:
                r = await http.get(url)
                r.raise_for_status()
                body = r.json()
        except (httpx.HTTPError, ValueError) as exc:
            raise ProviderUnavailable(f"identity provider: GET {url} failed: {exc}") from None
        if not isinstance(body, dict):
            raise ProviderUnavailable(f"identity provider: GET {url} gave no JSON object")
        return body

    async def metadata(self) -> dict[str, Any]:
        """The discovery document (fetched once); its issuer must be the configured one."""
        if self._metadata is None:
            url = f"{self.config.issuer}/.well-known/openid-configuration"
            meta = await self._get_json(url)
            if str(meta.get("issuer", "")).rstrip("/") != self.config.issuer:
                raise ProviderUnavailable(
                    f"identity provider: {url} names issuer {meta.get('issuer')!r}, "
                    f"not TOWFLEET_OIDC_ISSUER {self.config.issuer!r}"
                )
            for key in ("authorization_endpoint", "token_endpoint", "jwks_uri"):
                if not isinstance(meta.get(key), str):
                    raise ProviderUnavailable(f"identity provider: {url} has no {key}")
            self._metadata = meta
        return self._metadata

    async def _keys(self, *, refresh: bool = False) -> KeySet:
        if self._jwks is None or refresh:
            jwks = await self._get_json((await self.metadata())["jwks_uri"])
            try:
                self._jwks = KeySet.import_key_set(jwks)  # type: ignore[arg-type]
            except (JoseError, ValueError, TypeError) as exc:
                raise ProviderUnavailable(f"identity provider: unusable JWKS: {exc}") from None
        return self._jwks

    async def start(self, redirect_url: str, *, handoff: str | None = None) -> str:
        """The provider URL to send the browser to; the attempt is remembered by state
        (with the dashboard ``handoff`` it is for, if any)."""
        meta = await self.metadata()
        now = time.monotonic()
        self._pending = {s: p for s, p in self._pending.items() if p.expires_s > now}
        if len(self._pending) >= MAX_PENDING:
            self._pending.clear()  # bounded memory: the oldest attempts must start again
        state, nonce, verifier = generate_token(32), generate_token(32), generate_token(48)
        redirect = self.config.redirect_url or redirect_url
        self._pending[state] = _Pending(nonce, verifier, redirect, now + PENDING_TTL_S, handoff)
        return str(
            prepare_grant_uri(
                meta["authorization_endpoint"],
                client_id=self.config.client_id,
                response_type="code",
                redirect_uri=redirect,
                scope=self.config.scopes,
                state=state,
                nonce=nonce,
                code_challenge=create_s256_code_challenge(verifier),
                code_challenge_method="S256",
            )
        )

    def handoff_of(self, state: str | None) -> str | None:
        """The dashboard handoff a sign-in in progress was started for."""
        pending = self._pending.get(state) if state else None
        return pending.handoff if pending is not None else None

    async def finish(self, code: str, state: str) -> OidcIdentity:
        """Exchange ``code`` and verify the ID token; ``Unauthenticated`` if anything is off."""
        pending = self._pending.pop(state, None)
        if pending is None or pending.expires_s <= time.monotonic():
            raise Unauthenticated(
                "this sign-in is unknown or took longer than 10 minutes; start it again"
            )
        tokens = await self._exchange(code, pending)
        claims = await self._verified(tokens, pending.nonce)
        username = str(claims.get(self.config.username_claim) or "").strip().lower()
        return OidcIdentity(
            subject=f"{self.config.issuer} {claims['sub']}",
            username=username,
            role=role_of(claims, self.config),
            handoff=pending.handoff,
        )

    async def _exchange(self, code: str, pending: _Pending) -> dict[str, Any]:
        meta = await self.metadata()
        form = {
            "grant_type": "authorization_code",
            "code": code,
            "redirect_uri": pending.redirect_url,
            "code_verifier": pending.verifier,
        }
        auth = (self.config.client_id, self.config.client_secret)
        try:
            async with httpx.AsyncClient(timeout=self.timeout_s) as http:
                r = await http.post(meta["token_endpoint"], data=form, auth=auth)
        except httpx.HTTPError as exc:
            why = f"identity provider: the token endpoint failed: {exc}"
            raise ProviderUnavailable(why) from None
        try:
            body = r.json()
        except ValueError:
            body = {}
        if r.status_code != 200 or not isinstance(body, dict) or "id_token" not in body:
            said = body if isinstance(body, dict) else {}
            reason = said.get("error_description") or said.get("error") or f"HTTP {r.status_code}"
            raise Unauthenticated(f"the identity provider refused the sign-in code: {reason}")
        return body

    async def _verified(self, tokens: dict[str, Any], nonce: str) -> dict[str, Any]:
        id_token = str(tokens["id_token"])
        registry = JWSRegistry(algorithms=ALGORITHMS)
        try:
            try:
                token = jwt.decode(id_token, await self._keys(), registry=registry)
            except JoseError:
                # the provider may have rotated its keys since they were fetched
                token = jwt.decode(id_token, await self._keys(refresh=True), registry=registry)
            options = {
                "iss": {"essential": True, "value": self.config.issuer},
                "aud": {"essential": True, "value": self.config.client_id},
            }
            params = {"nonce": nonce, "client_id": self.config.client_id}
            if "access_token" in tokens:
                params["access_token"] = str(tokens["access_token"])
            claims = CodeIDToken(token.claims, token.header, options, params)
            claims.validate(leeway=60)
        except (JoseError, ValueError) as exc:
            raise Unauthenticated(f"the identity provider's ID token is not valid: {exc}") from None
        return dict(claims)
