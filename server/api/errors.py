"""Domain errors -> HTTP answers. Every body has ``detail``; 422s keep FastAPI's list form.

A 422 from the service (unknown station, unreachable route) has the same shape as
one from request validation, ``{"detail": [{"loc": [...], "msg": ..., "type": ...}]}``,
plus ``message``: ``"pickup: unknown station 'Ward Z' (known: ...)"``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI, Request, status
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from server.domain.errors import (
    Conflict,
    DomainError,
    Forbidden,
    InvalidRequest,
    NotFound,
    Unauthenticated,
)
from server.schemas import Problem

_STATUS: list[tuple[type[DomainError], int]] = [
    (NotFound, status.HTTP_404_NOT_FOUND),
    (InvalidRequest, status.HTTP_422_UNPROCESSABLE_CONTENT),
    (Conflict, status.HTTP_409_CONFLICT),
    (Unauthenticated, status.HTTP_401_UNAUTHORIZED),
    (Forbidden, status.HTTP_403_FORBIDDEN),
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


async def _domain_error(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, DomainError)
    code = status_of(exc)
    if isinstance(exc, InvalidRequest):
        body = invalid_body([exc.location, exc.field], exc.reason, exc.kind)
        return JSONResponse(body, status_code=code)
    headers = {"WWW-Authenticate": "Bearer"} if code == 401 else None
    return JSONResponse({"detail": exc.reason}, status_code=code, headers=headers)


async def _validation_error(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = [
        {
            "loc": list(e.get("loc", ())),
            "msg": str(e.get("msg", "")),
            "type": str(e.get("type", "")),
        }
        for e in exc.errors()
    ]
    lines = [f"{_where(e['loc'])}: {e['msg']}" for e in errors]
    return JSONResponse(
        {"detail": errors, "message": "; ".join(lines[:5])},
        status_code=status.HTTP_422_UNPROCESSABLE_CONTENT,
    )


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(DomainError, _domain_error)
    app.add_exception_handler(RequestValidationError, _validation_error)


def responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` for error statuses, each documented with its body model."""
    text = {
        401: "missing or invalid bearer token",
        403: "the token's role may not do this",
        404: "no such ride or robot",
        409: "the current state forbids it; ``detail`` says why",
        422: "a field is invalid, a station unknown or no route exists; ``message`` names it",
    }
    return {
        code: {"model": Problem, "description": text[code]}
        if code != 422
        else {"description": text[code]}
        for code in codes
    }
