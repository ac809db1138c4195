"""Routing errors.

::

    RouteError            no route can be given; ``reason`` says why, naming the station
    UndrivableMap         a map the map check finds errors in; lists them, one per line
"""

from __future__ import annotations

from typing import Literal

from protocol.errors import TowFleetError

RouteEnd = Literal["start", "goal"]


class RouteError(TowFleetError):
    """No route between the requested places; ``reason`` is fit to show a person.

    ``at`` says which end of the route is at fault when one is (a pickup whose
    chair faces away from every route: ``"start"``), else None.
    """

    def __init__(self, reason: str, *, at: RouteEnd | None = None) -> None:
        super().__init__(reason)
        self.reason = reason
        self.at = at


class UndrivableMap(TowFleetError):
    """A map robots cannot work on (``routing.map_check``); the message lists every error."""

    def __init__(self, source: str, problems: list[str]) -> None:
        count = f"{len(problems)} error{'s' * (len(problems) != 1)}"
        super().__init__(f"{source}: the map check found {count}\n  " + "\n  ".join(problems))
        self.problems = problems
