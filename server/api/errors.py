"""Errors -> HTTP answers, all in one body: ``ErrorPublic``, ``{"detail", "message"}``.

``detail`` is the reason as a sentence, except for a 422, which keeps FastAPI's list
form, ``[{"loc": [...], "msg": ..., "type": ...}]``, whether the request failed
validation or the service refused a value (unknown station, unreachable route).
``message`` is always one line a person can act on:
``"pickup: unknown station 'Ward Z' (known: ...)"``. Domain errors are mapped here;
``HTTPException`` (raised by routes and their dependencies) and Starlette's own
404 and 405 get the same body, a 405 with every method its path serves in ``Allow``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI, Request, WebSocket, status
from fastapi.exceptions import RequestValidationError, WebSocketRequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import compile_path

from server.domain.errors import (
    Conflict,
    DomainError,
    Forbidden,
    InvalidRequest,
    NotFound,
    TooManyAttempts,
    Unauthenticated,
)
from server.oidc import ProviderUnavailable
from server.schemas import ErrorPublic

_STATUS: list[tuple[type[DomainError], int]] = [
    (NotFound, status.HTTP_404_NOT_FOUND),
    (InvalidRequest, status.HTTP_422_UNPROCESSABLE_CONTENT),
    (Conflict, status.HTTP_409_CONFLICT),
    (Unauthenticated, status.HTTP_401_UNAUTHORIZED),
    (Forbidden, status.HTTP_403_FORBIDDEN),
    (TooManyAttempts, status.HTTP_429_TOO_MANY_REQUESTS),
    (ProviderUnavailable, status.HTTP_502_BAD_GATEWAY),
]


def status_of(exc: DomainError) -> int:
    for kind, code in _STATUS:
        if isinstance(exc, kind):
            return code
    return status.HTTP_400_BAD_REQUEST


def _where(loc: Sequence[Any]) -> str:
    """``["body", "pickup"]`` -> ``"pickup"``; the location alone when there is no field."""
    return ".".join(str(p) for p in loc[1:]) or (str(loc[0]) if loc else "request")


def invalid_body(loc: list[Any], msg: str, kind: str) -> dict[str, Any]:
    return {"detail": [{"loc": loc, "msg": msg, "type": kind}], "message": f"{_where(loc)}: {msg}"}


def reason_body(reason: str) -> dict[str, str]:
    return {"detail": reason, "message": reason}


class InvalidParameter(StarletteHTTPException):
    """A 422 for a query, path or header parameter whose value the service refused.

    Services raise ``InvalidRequest`` naming the field only; the route knows where the
    field was sent (``"query"``) and says so, as request validation would.
    """

    def __init__(self, location: str, exc: InvalidRequest) -> None:
        super().__init__(status.HTTP_422_UNPROCESSABLE_CONTENT, exc.reason)
        self.body = invalid_body([location, exc.field], exc.reason, exc.kind)


async def _domain_error(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, DomainError)
    code = status_of(exc)
    if isinstance(exc, InvalidRequest):
        body = invalid_body([exc.location, exc.field], exc.reason, exc.kind)
        return JSONResponse(body, status_code=code)
    headers = {"WWW-Authenticate": "Bearer"} if code == 401 else None
    if isinstance(exc, TooManyAttempts):
        headers = {"Retry-After": str(max(1, math.ceil(exc.retry_after_s)))}
    return JSONResponse(reason_body(exc.reason), status_code=code, headers=headers)


async def _http_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    if isinstance(exc, InvalidParameter):
        return JSONResponse(exc.body, status_code=exc.status_code)
    headers = dict(exc.headers or {})
    if exc.status_code == status.HTTP_405_METHOD_NOT_ALLOWED:
        served = allowed_methods(request.app, request.url.path)
        if served:
            headers["Allow"] = ", ".join(served)
        reason = f"{request.method} is not served here; use {headers.get('Allow', 'another path')}"
    else:
        reason = str(exc.detail)
    return JSONResponse(reason_body(reason), status_code=exc.status_code, headers=headers)


def allowed_methods(app: FastAPI, path: str) -> list[str]:
    """Every method the schema serves at ``path`` (routes for one path may be several)."""
    table: list[tuple[re.Pattern[str], list[str]]] | None = getattr(app.state, "allow", None)
    if table is None:
        table = [
            (compile_path(template)[0], sorted(op.upper() for op in operations))
            for template, operations in app.openapi()["paths"].items()
        ]
        app.state.allow = table
    return sorted({m for pattern, methods in table if pattern.match(path) for m in methods})


async def _validation_error(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    return JSONResponse(
        validation_body(exc.errors()), status_code=status.HTTP_422_UNPROCESSABLE_CONTENT
    )


def validation_body(raw: Sequence[Any]) -> dict[str, Any]:
    errors = [
        {
            "loc": list(e.get("loc", ())),
            "msg": str(e.get("msg", "")),
            "type": str(e.get("type", "")),
        }
        for e in raw
    ]
    lines = [f"{_where(e['loc'])}: {e['msg']}" for e in errors]
    return {"detail": errors, "message": "; ".join(lines[:5])}


async def _websocket_validation_error(websocket: WebSocket, exc: Exception) -> None:
    """A bad query parameter on a WebSocket gets the same 422 as over HTTP, before any
    WebSocket is opened (where the server supports denial responses)."""
    assert isinstance(exc, WebSocketRequestValidationError)
    body = validation_body(exc.errors())
    if "websocket.http.response" in websocket.scope.get("extensions", {}):
        response = JSONResponse(body, status_code=status.HTTP_422_UNPROCESSABLE_CONTENT)
        await websocket.send_denial_response(response)
        return
    await websocket.close(status.WS_1008_POLICY_VIOLATION, body["message"][:120])


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(DomainError, _domain_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(WebSocketRequestValidationError, _websocket_validation_error)


_WHY = {
    401: "missing, unknown, expired or revoked bearer token (`WWW-Authenticate: Bearer`), "
    "or a wrong username or password",
    403: "the token's role may not do this; `detail` names the role needed",
    404: "no such ride or robot",
    408: "the request body did not arrive within TOWFLEET_BODY_TIMEOUT_S",
    409: "the current state forbids it; `detail` says why",
    413: "request body larger than TOWFLEET_MAX_BODY_BYTES",
    502: "the identity provider did not answer or answered nonsense; `detail` says what",
    422: "an input is invalid, a station unknown or no route exists; `message` names it",
    429: "too many requests for this credential, or an account locked after failed sign-ins; "
    "retry after `Retry-After` seconds",
}
_RETRY_AFTER = {"Retry-After": {"description": "seconds to wait", "schema": {"type": "integer"}}}


def responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` for error statuses, each with the ``ErrorPublic`` body."""
    out: dict[int | str, dict[str, Any]] = {}
    for code in codes:
        out[code] = {"model": ErrorPublic, "description": _WHY[code]}
        if code == 429:
            out[code]["headers"] = _RETRY_AFTER
    return out


AUTH = (401, 403, 429)  # every endpoint behind a token
WITH_BODY = (*AUTH, 408, 413, 422)  # an endpoint that reads a JSON body
