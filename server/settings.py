"""The dispatcher's configuration: one ``Settings`` object read from ``TOWFLEET_*``.

Every field is an environment variable named ``TOWFLEET_<FIELD>`` (for example
``TOWFLEET_DATABASE_URL``); ``towfleet serve`` flags override them. The table in
docs/api.md lists them all. Secrets have no default value.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import AliasChoices, Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from maps import DEMO_HOSPITAL

MIN_SECRET_LENGTH = 24  # [chars] as the bootstrap admin token's (server.security)


class Settings(BaseSettings):
    # hide_input_in_errors: a refused secret (a short metrics token) is not echoed.
    model_config = SettingsConfigDict(
        env_prefix="TOWFLEET_", extra="ignore", hide_input_in_errors=True
    )

    host: str = Field(default="127.0.0.1", description="address `towfleet serve` listens on")
    port: int = Field(
        default=8000, ge=1, le=65535, description="TCP port `towfleet serve` listens on"
    )
    database_url: str | None = Field(
        default=None,
        description="sqlite:///PATH or postgresql://USER@HOST:PORT/DB; "
        "default: a SQLite file in the data folder",
    )
    database_schema: str | None = Field(
        default=None, description="PostgreSQL schema for the tables (default: the search_path)"
    )
    data_dir: Path = Field(
        default=Path("data"), description="folder of the default SQLite database"
    )
    map_path: Path = Field(
        default=DEMO_HOSPITAL,
        # TOWFLEET_MAP, like the --map flag; map_path for keyword construction
        validation_alias=AliasChoices("TOWFLEET_MAP", "map_path"),
        description="hospital map file (YAML or JSON)",
    )
    bootstrap_admin_token: SecretStr | None = Field(
        default=None, description="an admin bearer token accepted at start (store it as a secret)"
    )
    token_cache_ttl_s: float = Field(
        default=10.0, ge=0, description="how long a verified token is trusted without a lookup"
    )
    cors_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="comma-separated browser origins allowed by CORS; empty: CORS closed",
    )
    max_body_bytes: int = Field(
        default=65_536, ge=1_024, description="largest accepted request body"
    )
    header_timeout_s: float = Field(
        default=10.0,
        gt=0,
        description="a request's line and headers must arrive within this long of its first "
        "byte (or of the connection opening); otherwise 408 and the connection is closed",
    )
    body_timeout_s: float = Field(
        default=30.0,
        gt=0,
        description="a request body must arrive whole within this long; otherwise 408 and "
        "the connection is closed",
    )
    max_connections: int = Field(
        default=4_096,
        ge=1,
        description="open connections (HTTP and WebSocket) served at once; beyond, 503",
    )
    rate_limit_per_s: float = Field(
        default=100.0,
        ge=0,
        description="requests per second each credential may make, sustained; 0: no limit",
    )
    rate_limit_burst: int = Field(
        default=400, ge=1, description="requests a credential may make at once above the rate"
    )
    auth_failures_per_s: float = Field(
        default=2.0,
        ge=0,
        description="refused credentials per second one client address may present, "
        "sustained; 0: no limit",
    )
    auth_failure_burst: int = Field(
        default=60, ge=1, description="refused credentials a client address may present at once"
    )
    ws_max_connections: int = Field(
        default=1_000, ge=1, description="open WebSockets (event streams and agent links)"
    )
    ws_max_per_credential: int = Field(
        default=16, ge=1, description="open WebSockets per credential (or per address without one)"
    )
    metrics_token: SecretStr | None = Field(
        default=None,
        description="a bearer token for /metrics only (admin tokens are accepted too); "
        "a secret, 24+ characters",
    )
    heartbeat_timeout_s: float = Field(
        default=5.0, gt=0, description="an agent silent this long is offline and its ride stalled"
    )
    command_ack_timeout_s: float = Field(
        default=3.0,
        gt=0,
        description="an operator's pause, resume, e-stop or release outweighs agent states "
        "contradicting it until one shows it, at most this long",
    )
    stall_requeue_s: float = Field(
        default=120.0,
        gt=0,
        description="a ride stalled before pickup this long goes back to the queue",
    )
    stall_fail_s: float = Field(
        default=60.0,
        gt=0,
        description="a ride stalled with a patient on board this long fails, so staff attend",
    )
    battery_margin_soc: float = Field(
        default=0.10, ge=0, le=1, description="state of charge kept in reserve beyond a ride's need"
    )
    charge_below_soc: float = Field(
        default=0.25, ge=0, le=1, description="idle robots below this state of charge go to charge"
    )
    charge_until_soc: float = Field(
        default=0.95,
        ge=0,
        le=1,
        description="a charging robot is idle again from this state of charge",
    )
    transfer_cost_m: float = Field(
        default=5.0, ge=0, description="route-planning cost of changing lanes, in metres"
    )
    standalone_speed_mps: float = Field(
        default=0.6, gt=0, description="robot speed without a wheelchair, for ETAs"
    )
    towing_speed_mps: float = Field(default=0.5, gt=0, description="towing speed, for ETAs")
    traffic: bool = Field(
        default=True,
        description="traffic management: robots drive only into resources reserved for "
        "them (off: every order is released whole, robots pass like ghosts)",
    )
    assignment_interval_s: float = Field(
        default=1.0, gt=0, description="longest wait between two assignment passes"
    )
    opentelemetry: bool = Field(
        default=False,
        description="FastAPI's native OpenTelemetry spans, metrics and logs, "
        "to the globally configured providers",
    )
    log_level: Literal["critical", "error", "warning", "info", "debug"] = Field(
        default="info", description="log level of the service"
    )
    access_log: bool = Field(
        default=True, description="log one line per HTTP request (tokens redacted)"
    )

    @field_validator("cors_origins", mode="before")
    @classmethod
    def _split_origins(cls, value: object) -> object:
        if isinstance(value, str):
            return [part.strip() for part in value.split(",") if part.strip()]
        return value

    @field_validator("metrics_token")
    @classmethod
    def _long_enough(cls, value: SecretStr | None) -> SecretStr | None:
        if value is not None and len(value.get_secret_value()) < MIN_SECRET_LENGTH:
            # a guessable scrape token would show the fleet's state to anyone
            raise ValueError(f"must be at least {MIN_SECRET_LENGTH} characters")
        return value

    def resolved_database_url(self) -> str:
        """The configured URL, or the default SQLite file under ``data_dir``."""
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'towfleet.db').as_posix()}"
