"""Routing errors.

::

    RouteError            no route can be given; ``reason`` says why, naming the station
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
