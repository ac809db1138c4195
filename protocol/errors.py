"""The root of every error a TowFleet library raises for a person to act on.

Each layer raises its own domain errors; only ``cli`` turns them into exit codes
and one-line messages, by catching ``TowFleetError``::

    TowFleetError
    ├── protocol: MapError, LinkMessageError
    ├── maps: GenerationFailed
    ├── routing: RouteError, UndrivableMap
    ├── robot_agent: BevError, LaneColorError, LinkClosedError
    ├── sim: WorldError
    ├── server: DomainError (HTTP-mapped), DatabaseUrlError
    ├── web: DispatcherError (ApiError)
    ├── harness: HarnessError (CourseError, TraceError, DemoError)
    └── cli: CliError (a bad command line), BrowserBenchError, LoadClientError

A library keeps the standard base that callers already catch (``MapError`` is
still a ``ValueError``); the message is what the person reads, so it names the
field, file or station at fault.
"""

from __future__ import annotations


class TowFleetError(Exception):
    """An error whose message a person can act on (a bad field, file, name or state)."""
