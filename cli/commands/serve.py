"""``towfleet serve``: run the dispatcher (REST API, event stream, agent link).

Every flag has an environment variable (``TOWFLEET_HOST`` ...); a flag wins.
The schema is migrated before the port opens, so a database that cannot be
reached or migrated is reported in one line instead of a traceback; then the map
is checked (``towfleet map check``): errors refuse to serve, warnings are logged.
"""

from __future__ import annotations

import argparse
import asyncio
import copy
import logging
import re
import socket
from pathlib import Path
from typing import TYPE_CHECKING, Any

import uvicorn
from pydantic import ValidationError
from sqlalchemy.engine import make_url

from cli.errors import CliError
from cli.heap import settle_heap
from protocol.agent_link import MAX_MESSAGE_BYTES
from protocol.hospital_map import HospitalMap, load_map
from protocol.vda5050.broker import BrokerUrlError
from routing.map_check import MapCheck, require_drivable
from server.api.header_timeout import with_header_timeout
from server.db.session import Database, DatabaseUrlError, SecondServerError
from server.settings import Settings

if TYPE_CHECKING:  # the tokens command imports this module and needs none of the service
    from server.services.dispatcher import Dispatcher

log = logging.getLogger("towfleet.serve")
_TOKEN_IN_TEXT = re.compile(r"(token=)[^&\s\"']+|(Bearer\s+)[A-Za-z0-9._~+/=-]+", re.IGNORECASE)


def redact_tokens(text: str) -> str:
    return _TOKEN_IN_TEXT.sub(lambda m: (m.group(1) or m.group(2)) + "***", text)


class RedactTokens(logging.Filter):
    """Blank out ``?token=...`` and bearer tokens in any log line (access logs included).

    The arguments are redacted one by one, keeping their number: uvicorn's access
    formatter unpacks exactly five (client, method, path with query, version, status).
    """

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.msg, str):
            record.msg = redact_tokens(record.msg)
        if isinstance(record.args, tuple):
            record.args = tuple(redact_tokens(a) if isinstance(a, str) else a for a in record.args)
        message = record.getMessage()
        if _TOKEN_IN_TEXT.search(message) and "***" not in message:
            record.msg, record.args = redact_tokens(message), ()  # a token inside a non-str arg
        return True


def log_config(level: str) -> dict[str, Any]:
    """uvicorn's logging setup plus the token filter on every handler."""
    config = copy.deepcopy(uvicorn.config.LOGGING_CONFIG)
    config["filters"] = {"redact_tokens": {"()": RedactTokens}}
    for handler in config["handlers"].values():
        handler.setdefault("filters", []).append("redact_tokens")
    config["loggers"]["towfleet"] = {"handlers": ["default"], "level": level.upper()}
    return config


class DispatcherServer(uvicorn.Server):
    """uvicorn that tells the dispatcher it is stopping before closing the agents' links.

    uvicorn closes every open connection before the app's lifespan shutdown; without
    this, each agent link it closes would look like a robot going silent.
    """

    def __init__(
        self, config: uvicorn.Config, *, dispatcher: Dispatcher, settle: bool = False
    ) -> None:
        super().__init__(config)
        self.dispatcher = dispatcher
        self.settle = settle  # ``settle_heap()`` once started: a process of its own only

    async def startup(self, sockets: list[socket.socket] | None = None) -> None:
        await super().startup(sockets)
        if self.settle:  # the app is built and its lifespan has run
            settle_heap()

    async def shutdown(self, sockets: list[socket.socket] | None = None) -> None:
        self.dispatcher.begin_shutdown()
        await super().shutdown(sockets)


def settings_from(overrides: dict[str, Any]) -> Settings:
    """Settings from the environment with flag ``overrides``; errors name the variable."""
    try:
        return Settings(**{k: v for k, v in overrides.items() if v is not None})
    except ValidationError as exc:
        err = exc.errors()[0]
        reason = str(err["msg"]).removeprefix("Value error, ")
        if not err["loc"]:  # a check across settings; its message names them
            raise CliError(reason) from None
        field = str(err["loc"][0])
        raise CliError(
            f"--{field.replace('_', '-')} / TOWFLEET_{field.upper()}: {reason}"
        ) from None


def shown_url(url: str) -> str:
    try:
        return make_url(url).render_as_string(hide_password=True)
    except Exception:
        return "(unparsable URL)"


async def _preflight(settings: Settings) -> str:
    """Reach and migrate the database; returns its dialect name."""
    db = Database(settings.resolved_database_url(), schema=settings.database_schema)
    try:
        await db.migrate()
        claim = db.claim_sole_server()  # released here; the server claims it for good
        if claim is not None:
            claim.close()
        return db.dialect
    finally:
        await db.dispose()


def prepare(settings: Settings) -> tuple[HospitalMap, MapCheck]:
    """Load the map, migrate the database and check the map, or raise saying what is wrong:
    ``CliError`` for the database, ``MapError`` for an invalid map, ``UndrivableMap`` for
    one the map check finds errors in (``towfleet map check``)."""
    hospital = load_map(settings.map_path)
    url = settings.resolved_database_url()
    try:
        asyncio.run(_preflight(settings))
    except DatabaseUrlError as exc:
        raise CliError(f"--database-url: {exc}") from None
    except SecondServerError as exc:
        raise CliError(str(exc)) from None
    except Exception as exc:  # driver errors differ per backend; show the reason, not a trace
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise CliError(f"database {shown_url(url)}: {reason}") from None
    return hospital, require_drivable(hospital, str(settings.map_path))


def configure(parser: argparse.ArgumentParser) -> None:
    env = "environment variable"
    parser.add_argument(
        "--host", metavar="HOST", help=f"listen address ({env} TOWFLEET_HOST, default 127.0.0.1)"
    )
    parser.add_argument(
        "--port", metavar="PORT", type=int, help="TCP port (TOWFLEET_PORT, default 8000)"
    )
    parser.add_argument(
        "--database-url",
        metavar="URL",
        help="sqlite:///PATH or postgresql://USER@HOST:PORT/DB (TOWFLEET_DATABASE_URL; "
        "default: data/towfleet.db)",
    )
    parser.add_argument(
        "--map",
        dest="map_path",
        metavar="FILE",
        type=Path,
        help="hospital map (TOWFLEET_MAP, default maps/demo_hospital.yaml)",
    )
    parser.add_argument(
        "--data-dir",
        metavar="DIR",
        type=Path,
        help="folder of the default SQLite file (TOWFLEET_DATA_DIR)",
    )
    parser.add_argument(
        "--log-level",
        choices=["critical", "error", "warning", "info", "debug"],
        help="TOWFLEET_LOG_LEVEL, default info",
    )
    parser.add_argument(
        "--mqtt-url",
        metavar="URL",
        help="also serve VDA 5050 robots on this MQTT broker, mqtt:// or mqtts:// "
        "(TOWFLEET_MQTT_URL; docs/vda5050.md)",
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from server.app import create_app  # the whole service: only when serving, not for tokens

    settings = settings_from(
        {
            "host": args.host,
            "port": args.port,
            "database_url": args.database_url,
            "map_path": args.map_path,
            "data_dir": args.data_dir,
            "log_level": args.log_level,
            "mqtt_url": args.mqtt_url,
        }
    )
    hospital, check = prepare(settings)
    try:
        app = create_app(settings, hospital=hospital)
    except BrokerUrlError as exc:
        raise CliError(f"--mqtt-url / TOWFLEET_MQTT_URL: {exc}") from None
    config = uvicorn_config(app, settings, log_config=log_config(settings.log_level))
    for problem in check.warnings:  # the log is set up by the uvicorn config
        log.warning("map %s: %s", settings.map_path, problem)
    DispatcherServer(config, dispatcher=app.state.dispatcher, settle=True).run()
    return 0


def uvicorn_config(app: Any, settings: Settings, **overrides: Any) -> uvicorn.Config:
    """How the dispatcher is served (the tests' loopback server uses it too)."""
    options: dict[str, Any] = {
        "host": settings.host,
        "port": settings.port,
        "log_level": settings.log_level,
        "access_log": settings.access_log,
        # The largest frame the agent link accepts (a state with two 64 KiB thumbnails
        # is far below it); a bigger one is closed with 1009 before it is read whole.
        "ws_max_size": MAX_MESSAGE_BYTES,
        # Agent frames are small JSON at 5 Hz or JPEG thumbnails: deflate costs more CPU
        # than the hospital LAN saves.
        "ws_per_message_deflate": False,
        "timeout_graceful_shutdown": 5,
        # A request's head must arrive in time (slowloris); its body is bounded in time
        # and size by the app's BodyReader.
        "http": with_header_timeout(settings.header_timeout_s),
        # Beyond this many connections at once, 503 rather than file descriptors running out.
        "limit_concurrency": settings.max_connections,
        "server_header": False,  # no server name and version for a scanner to match
        # X-Forwarded-For is trusted from a credential (TOWFLEET_TRUSTED_PROXY_TOKENS),
        # never from an address: uvicorn's default trusts any local process's header.
        "proxy_headers": False,
    }
    options.update(overrides)
    return uvicorn.Config(app, **options)
