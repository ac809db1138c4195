"""Routing errors.

::

    RouteError            no route can be given; ``reason`` says why, naming the station
    UndrivableMap         a map the map check finds errors in; lists them, one per line
"""

from __future__ import annotations

from protocol.errors import TowFleetError


class RouteError(TowFleetError):
    """No route between the requested places; ``reason`` is fit to show a person."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class UndrivableMap(TowFleetError):
    """A map robots cannot work on (``routing.map_check``); the message lists every error."""

    def __init__(self, source: str, problems: list[str]) -> None:
        count = f"{len(problems)} error{'s' * (len(problems) != 1)}"
        super().__init__(f"{source}: the map check found {count}\n  " + "\n  ".join(problems))
        self.problems = problems
