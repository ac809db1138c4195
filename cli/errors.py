"""Errors a command reports to its user as one line, without a traceback."""

from __future__ import annotations

from protocol.errors import TowFleetError


class CliError(TowFleetError):
    """A bad command line: a flag value out of range, flags that go together, an unknown name."""
