"""Credentials the way a deployment makes them: ``towfleet tokens create``.

The demo and ``bench fleet`` provision their dispatcher through the same command an
operator runs, never by writing the dispatcher's tables, so a change to how tokens
are stored cannot leave the harnesses behind.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor

from harness.errors import HarnessError

TOKEN_TIMEOUT_S = 180.0  # [s] one ``tokens create`` (it migrates the database on first use;
# a machine busy with other work can take minutes to import and migrate)


def towfleet(*args: str) -> list[str]:
    """The command line of a ``towfleet`` subcommand with this very interpreter."""
    return [sys.executable, "-m", "cli.main", *args]


def create_token(
    database_url: str, role: str, robot: str | None = None, *, label: str = "demo"
) -> str:
    """``towfleet tokens create``; it prints the token as the last word of its output."""
    args = ["tokens", "create", "--role", role, "--database-url", database_url, "--label", label]
    if robot is not None:
        args += ["--robot", robot]
    done = subprocess.run(
        towfleet(*args), capture_output=True, text=True, timeout=TOKEN_TIMEOUT_S, check=False
    )
    words = done.stdout.split()
    if done.returncode != 0 or not words:
        reason = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["no output"]
        raise HarnessError(f"towfleet tokens create --role {role}: {reason[0]}")
    return words[-1]


def agent_tokens(
    database_url: str, robots: Iterable[str], *, label: str = "demo"
) -> dict[str, str]:
    """One agent token per robot, four ``tokens create`` at a time (migrate first)."""
    with ThreadPoolExecutor(max_workers=4) as pool:
        futures = {
            r: pool.submit(create_token, database_url, "agent", r, label=label) for r in robots
        }
        return {robot: future.result() for robot, future in futures.items()}
