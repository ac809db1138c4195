"""Suite-wide test settings."""

from __future__ import annotations

import faulthandler
import os
import sys
from collections.abc import Generator

import pytest
from hypothesis import settings

# Property tests check behaviour, not speed: hypothesis's per-example deadline (200 ms) is a
# timing assertion that a loaded 2-core machine fails at random. Speed lives in `towfleet bench`.
settings.register_profile("towfleet", deadline=None)
settings.load_profile("towfleet")

# pytest-timeout (300 s, pyproject) fails a slow test through SIGALRM, which needs the main
# thread back in the interpreter. A test stuck where Python cannot run (a C call holding the
# GIL, a deadlocked finaliser) would hang the whole run instead; faulthandler's own C thread
# then prints every thread's stack to the terminal and ends the run.
HARD_LIMIT_S = 420.0  # [s] per test, setup and teardown included
_terminal_fd: int | None = None


def pytest_configure(config: pytest.Config) -> None:
    global _terminal_fd
    # capture is suspended while pytest configures, so this is the terminal's stderr
    _terminal_fd = os.dup(sys.__stderr__.fileno() if sys.__stderr__ else 2)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item: pytest.Item) -> Generator[None, object, object]:
    if _terminal_fd is not None:
        faulthandler.dump_traceback_later(HARD_LIMIT_S, exit=True, file=_terminal_fd)
    try:
        return (yield)
    finally:
        faulthandler.cancel_dump_traceback_later()
