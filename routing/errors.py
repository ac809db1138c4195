"""Routing errors.

::

    RouteError            no route can be given; ``reason`` says why, naming the station
"""

from __future__ import annotations

from protocol.errors import TowFleetError


class RouteError(TowFleetError):
    """No route between the requested places; ``reason`` is fit to show a person."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason
