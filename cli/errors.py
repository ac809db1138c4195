"""Errors a command reports to its user as one line, without a traceback."""

from __future__ import annotations


class CliError(Exception):
    """A user-facing command error: bad flag value, unreadable file, unknown name."""
