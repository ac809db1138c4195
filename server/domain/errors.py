"""Errors the dispatcher's services raise; the API layer maps them to HTTP statuses.

::

    DomainError                    a request the service refuses, with a reason
    ├── NotFound                   404  no such ride / robot / token
    ├── InvalidRequest             422  a field's value cannot be served
    │   ├── UnknownStation         422  a station name the map does not have
    │   ├── RouteUnavailable       422  no lane route between two stations
    │   └── IdempotencyKeyReused   422  same Idempotency-Key, different request body
    ├── Conflict                   409  the current state forbids the action
    │   ├── IllegalTransition      409  not in the transition table
    │   └── RobotUnreachable       409  the robot's agent is not connected
    └── AuthError
        ├── Unauthenticated        401  missing, unknown or revoked token; a wrong password
        ├── Forbidden              403  valid token, wrong role or robot
        └── TooManyAttempts        429  an account locked after repeated failed sign-ins

Every error carries ``reason``: one sentence a person can act on.
"""

from __future__ import annotations

from protocol.errors import TowFleetError


class DomainError(TowFleetError):
    """Base of every refusal; ``reason`` is shown to the client verbatim."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class NotFound(DomainError):
    def __init__(self, kind: str, key: object) -> None:
        super().__init__(f"{kind} {key!s} not found")
        self.kind = kind
        self.key = key


class InvalidRequest(DomainError):
    """A syntactically valid value that cannot be served; ``field`` names it."""

    location = "body"  # where the field is: body, query or header

    def __init__(self, field: str, reason: str, *, kind: str = "value_error") -> None:
        super().__init__(reason)
        self.field = field
        self.kind = kind


class UnknownStation(InvalidRequest):
    def __init__(self, field: str, name: str, known: list[str]) -> None:
        shown = ", ".join(known[:12]) + (", ..." if len(known) > 12 else "")
        super().__init__(
            field, f"unknown station {name!r} (known: {shown})", kind="unknown_station"
        )
        self.name = name


class RouteUnavailable(InvalidRequest):
    def __init__(self, field: str, reason: str) -> None:
        super().__init__(field, reason, kind="route_unavailable")


class IdempotencyKeyReused(InvalidRequest):
    """Reusing a key with another body is a client error (IETF idempotency-key draft: 422)."""

    location = "header"

    def __init__(self, key: str, ride_id: int) -> None:
        super().__init__(
            "Idempotency-Key",
            f"Idempotency-Key {key!r} was already used for ride {ride_id} with a different "
            "request body; use a new key for a new ride",
            kind="idempotency_key_reused",
        )
        self.ride_id = ride_id


class Conflict(DomainError):
    pass


class IllegalTransition(Conflict):
    def __init__(self, entity: str, key: object, current: str, target: str, why: str = "") -> None:
        tail = f": {why}" if why else ""
        super().__init__(f"{entity} {key!s} cannot go from {current} to {target}{tail}")
        self.entity = entity
        self.current = current
        self.target = target


class RobotUnreachable(Conflict):
    def __init__(self, robot_id: str) -> None:
        super().__init__(f"robot {robot_id} is not connected; the command cannot be delivered")
        self.robot_id = robot_id


class AuthError(DomainError):
    pass


class Unauthenticated(AuthError):
    pass


class Forbidden(AuthError):
    pass


class TooManyAttempts(AuthError):
    """429: an account locked after repeated failed sign-ins; retry after ``retry_after_s``."""

    def __init__(self, reason: str, retry_after_s: float) -> None:
        super().__init__(reason)
        self.retry_after_s = retry_after_s
