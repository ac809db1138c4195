"""Errors of the composition layer: a harness run that cannot go on.

::

    TowFleetError (protocol.errors)
    └── HarnessError        a ride, fleet, trace or demo run cannot go on; the message says why
        ├── CourseError     a course or lane the map does not have
        ├── TraceError      a trace run refused before it started
        └── DemoError       a demo process failed to start or died
"""

from __future__ import annotations

from protocol.errors import TowFleetError


class HarnessError(TowFleetError):
    """A harness run that cannot go on; the message names what is wrong."""
