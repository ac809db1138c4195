"""``towfleet dashboard``: serve the viser 3D fleet view of a running dispatcher.

Every flag has an environment variable, so the same command works in a shell, in
``towfleet demo`` and in docker-compose::

    --api-url         TOWFLEET_API_URL                    dispatcher base URL (http://host:port)
    --host            TOWFLEET_DASHBOARD_HOST             address the dashboard listens on
    --port            TOWFLEET_DASHBOARD_PORT             port the dashboard listens on
    --idle-timeout-s  TOWFLEET_DASHBOARD_IDLE_TIMEOUT_S   sign a tab out after this long idle
    (no flag)         TOWFLEET_VIEWER_TOKEN               a viewer token for the shared floor

The dashboard holds no token that changes the fleet: every person signs in on the
page with their own account (``towfleet users create``) and acts with their own
bearer. A viewer token (``towfleet tokens create --role viewer``, from the
environment only: a flag would show in ``ps``) keeps the floor live while nobody
is signed in; without one it is live while someone is.
"""

from __future__ import annotations

import argparse
import os
import sys
from urllib.parse import urlsplit

from cli.errors import CliError

# Every environment variable the dashboard reads (docker-compose.yml is checked against it).
ENVIRONMENT = (
    "TOWFLEET_API_URL",
    "TOWFLEET_DASHBOARD_HOST",
    "TOWFLEET_DASHBOARD_PORT",
    "TOWFLEET_DASHBOARD_IDLE_TIMEOUT_S",
    "TOWFLEET_VIEWER_TOKEN",
)
# What earlier versions read; a deployment still setting them is told they are ignored.
RETIRED_ENVIRONMENT = ("TOWFLEET_STAFF_TOKEN", "TOWFLEET_ADMIN_TOKEN")
DEFAULT_API_URL = "http://127.0.0.1:8000"
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080
DEFAULT_IDLE_TIMEOUT_S = 15 * 60.0  # [s] web.session.IDLE_TIMEOUT_S (viser is heavy to import)


def _env_port(name: str, default: int) -> int:
    raw = os.environ.get(name)
    if raw is None or raw == "":
        return default
    try:
        port = int(raw)
    except ValueError:
        raise CliError(f"{name}={raw!r} is not a port number") from None
    return port


def _env_seconds(name: str, default: float) -> float:
    raw = os.environ.get(name)
    if raw is None or raw == "":
        return default
    try:
        return float(raw)
    except ValueError:
        raise CliError(f"{name}={raw!r} is not a number of seconds") from None


def configure(parser: argparse.ArgumentParser) -> None:
    env = os.environ
    parser.add_argument(
        "--api-url",
        default=env.get("TOWFLEET_API_URL", DEFAULT_API_URL),
        help="dispatcher base URL [env TOWFLEET_API_URL, default %(default)s]",
    )
    parser.add_argument(
        "--host",
        default=env.get("TOWFLEET_DASHBOARD_HOST", DEFAULT_HOST),
        help="address to listen on [env TOWFLEET_DASHBOARD_HOST, default %(default)s]",
    )
    parser.add_argument(
        "--port",
        type=int,
        default=None,
        help=f"port to listen on [env TOWFLEET_DASHBOARD_PORT, default {DEFAULT_PORT}]",
    )
    parser.add_argument(
        "--idle-timeout-s",
        type=float,
        default=None,
        help="a signed-in tab left alone this long is signed out "
        f"[env TOWFLEET_DASHBOARD_IDLE_TIMEOUT_S, default {DEFAULT_IDLE_TIMEOUT_S:.0f}]",
    )
    parser.add_argument(
        "--floor-feed",
        default=env.get("TOWFLEET_FLOOR_FEED") or None,
        metavar="URL",
        help="a simulator's floor to draw too: its people and parked beds and carts "
        "(towfleet agent --publish-floor prints the URL) [env TOWFLEET_FLOOR_FEED]",
    )
    for retired in ("--token", "--admin-token"):  # caught to say why, not "unrecognized"
        parser.add_argument(retired, default=None, help=argparse.SUPPRESS)
    parser.set_defaults(run=run)


def check_args(args: argparse.Namespace) -> tuple[str, int, float]:
    """The validated (api_url, port, idle_timeout_s); raises ``CliError`` naming the
    bad flag."""
    for flag, value in (("--token", args.token), ("--admin-token", args.admin_token)):
        if value is not None:
            raise CliError(
                f"{flag}: the dashboard no longer holds a token; people sign in on the "
                "page with their own accounts (towfleet users create NAME --role staff)"
            )
    api_url = str(args.api_url).rstrip("/")
    parts = urlsplit(api_url)
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise CliError(f"--api-url must look like http://host:port, got {args.api_url!r}")
    port = (
        args.port if args.port is not None else _env_port("TOWFLEET_DASHBOARD_PORT", DEFAULT_PORT)
    )
    if not 1 <= port <= 65535:
        raise CliError(f"--port must be 1..65535, got {port}")
    idle_s = args.idle_timeout_s
    if idle_s is None:
        idle_s = _env_seconds("TOWFLEET_DASHBOARD_IDLE_TIMEOUT_S", DEFAULT_IDLE_TIMEOUT_S)
    if not 0 < idle_s < float("inf"):
        raise CliError(f"--idle-timeout-s must be a positive number of seconds, got {idle_s}")
    feed = getattr(args, "floor_feed", None)
    if feed is not None and urlsplit(feed).scheme not in ("http", "https"):
        raise CliError(f"--floor-feed must look like http://host:port/floor, got {feed!r}")
    return api_url, port, idle_s


def run(args: argparse.Namespace) -> int:
    api_url, port, idle_timeout_s = check_args(args)
    for name in RETIRED_ENVIRONMENT:
        if os.environ.get(name):
            print(f"towfleet dashboard: {name} is ignored: people sign in on the page",
                  file=sys.stderr)  # fmt: skip
    from web.app import run_dashboard  # viser is heavy: import only when serving

    run_dashboard(
        api_url,
        host=args.host,
        port=port,
        viewer_token=os.environ.get("TOWFLEET_VIEWER_TOKEN") or None,
        idle_timeout_s=idle_timeout_s,
        floor_feed_url=args.floor_feed,
    )
    return 0
