"""``towfleet dashboard``: serve the viser 3D fleet view of a running dispatcher.

Every flag has an environment variable, so the same command works in a shell, in
``towfleet demo`` and in docker-compose::

    --api-url      TOWFLEET_API_URL            dispatcher base URL (http://host:port)
    --host         TOWFLEET_DASHBOARD_HOST     address the dashboard listens on
    --port         TOWFLEET_DASHBOARD_PORT     port the dashboard listens on
    --token        TOWFLEET_STAFF_TOKEN        staff bearer token (reads, ride requests)
    --admin-token  TOWFLEET_ADMIN_TOKEN        admin bearer token (pause, e-stop); optional
"""

from __future__ import annotations

import argparse
import os
from urllib.parse import urlsplit

from cli.errors import CliError

# Every environment variable the dashboard reads (docker-compose.yml is checked against it).
ENVIRONMENT = (
    "TOWFLEET_API_URL",
    "TOWFLEET_DASHBOARD_HOST",
    "TOWFLEET_DASHBOARD_PORT",
    "TOWFLEET_STAFF_TOKEN",
    "TOWFLEET_ADMIN_TOKEN",
)
DEFAULT_API_URL = "http://127.0.0.1:8000"
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080


def _env_port(name: str, default: int) -> int:
    raw = os.environ.get(name)
    if raw is None or raw == "":
        return default
    try:
        port = int(raw)
    except ValueError:
        raise CliError(f"{name}={raw!r} is not a port number") from None
    return port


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
        "--token",
        default=env.get("TOWFLEET_STAFF_TOKEN"),
        help="staff bearer token for reads and ride requests [env TOWFLEET_STAFF_TOKEN]",
    )
    parser.add_argument(
        "--admin-token",
        default=env.get("TOWFLEET_ADMIN_TOKEN"),
        help="admin bearer token; shows pause and e-stop buttons [env TOWFLEET_ADMIN_TOKEN]",
    )
    parser.set_defaults(run=run)


def check_args(args: argparse.Namespace) -> tuple[str, int]:
    """The validated (api_url, port); raises ``CliError`` naming the bad flag."""
    api_url = str(args.api_url).rstrip("/")
    parts = urlsplit(api_url)
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise CliError(f"--api-url must look like http://host:port, got {args.api_url!r}")
    port = (
        args.port if args.port is not None else _env_port("TOWFLEET_DASHBOARD_PORT", DEFAULT_PORT)
    )
    if not 1 <= port <= 65535:
        raise CliError(f"--port must be 1..65535, got {port}")
    if not args.token:
        raise CliError("a staff token is needed: pass --token or set TOWFLEET_STAFF_TOKEN")
    return api_url, port


def run(args: argparse.Namespace) -> int:
    api_url, port = check_args(args)
    from web.app import run_dashboard  # viser is heavy: import only when serving

    run_dashboard(
        api_url,
        host=args.host,
        port=port,
        staff_token=args.token,
        admin_token=args.admin_token or None,
    )
    return 0
