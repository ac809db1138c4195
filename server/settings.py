"""The dispatcher's configuration: one ``Settings`` object read from ``TOWFLEET_*``.

Every field is an environment variable named ``TOWFLEET_<FIELD>`` (for example
``TOWFLEET_DATABASE_URL``); ``towfleet serve`` flags override them. The table in
docs/api.md lists them all. Secrets have no default value.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated, Literal

from pydantic import AliasChoices, Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from maps import DEMO_HOSPITAL

MIN_SECRET_LENGTH = 24  # [chars] as the bootstrap admin token's (server.security)
_TOKEN = re.compile(r"^tft_([a-z0-9]{12})_[A-Za-z0-9_-]{43}$")  # as server.security's
_TOKEN_ID = re.compile(r"^[a-z0-9]{12}$")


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
    session_hours: float = Field(
        default=8.0,
        gt=0,
        le=168,
        description="how long a person's sign-in (a session bearer) lasts, in hours",
    )
    login_max_failures: int = Field(
        default=5,
        ge=1,
        description="failed sign-ins in a row that lock a sign-in name (with or without "
        "an account)",
    )
    login_lockout_s: float = Field(
        default=900.0,
        gt=0,
        description="how long a locked name refuses sign-ins; a run of failures is "
        "forgotten this long after its last one",
    )
    login_slowdown_s: float = Field(
        default=0.5,
        ge=0,
        le=5,
        description="each failed sign-in in a row holds its answer this much longer",
    )
    session_retention_hours: float = Field(
        default=24.0,
        ge=0,
        description="an expired or signed-out session is deleted this long after it ended "
        "(until then a late bearer is told the session ended)",
    )
    session_purge_interval_s: float = Field(
        default=3600.0,
        gt=0,
        description="how often the dispatcher deletes ended sessions and forgotten "
        "sign-in failures",
    )
    trusted_proxy_tokens: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="comma-separated ids of machine tokens (the dashboard's viewer token), "
        "or the tokens themselves (only their ids are kept), whose X-Forwarded-For on "
        "sign-in requests is trusted as the browser's address; from every other caller "
        "the header is ignored",
    )
    oidc_issuer: str | None = Field(
        default=None,
        description="OpenID Connect issuer URL of the hospital's identity provider; "
        "unset: no OIDC sign-in",
    )
    oidc_client_id: str | None = Field(default=None, description="this service's OIDC client id")
    oidc_client_secret: SecretStr | None = Field(
        default=None, description="this service's OIDC client secret (a secret)"
    )
    oidc_redirect_url: str | None = Field(
        default=None,
        description="the callback URL registered at the provider, as browsers reach it "
        "(https://.../api/v1/auth/oidc/callback); default: derived from the request",
    )
    oidc_scopes: str = Field(default="openid profile email", description="scopes asked for")
    oidc_role_claim: str = Field(
        default="groups", description="ID token claim (a string or a list) holding the roles"
    )
    oidc_role_map: Annotated[dict[str, str], NoDecode] = Field(
        default_factory=dict,
        description="comma-separated VALUE=ROLE pairs: a role claim value and the staff or "
        "admin role it gives, e.g. towfleet-admins=admin,nurses=staff",
    )
    oidc_username_claim: str = Field(
        default="preferred_username", description="ID token claim naming the person"
    )
    oidc_provider_name: str = Field(
        default="single sign-on",
        max_length=64,
        description="what the dashboard's sign-in link calls the identity provider "
        '("Sign in with ..."), e.g. St Mary\'s account',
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
        default=False,
        description="traffic management: robots drive only into resources reserved for "
        "them (docs/traffic.md); off by default until the fleet flows with it and the "
        "server suite passes with it on; off: every order is released whole",
    )
    assignment_interval_s: float = Field(
        default=1.0, gt=0, description="longest wait between two assignment passes"
    )
    mqtt_url: str | None = Field(
        default=None,
        description="VDA 5050 robots: the MQTT broker, mqtt://HOST:PORT or mqtts:// (TLS), "
        "with the dispatcher's own user in it (mqtts://dispatcher@broker:8883); "
        "unset: WebSocket robots only",
    )
    mqtt_password: SecretStr | None = Field(
        default=None, description="the dispatcher's broker password (instead of one in the URL)"
    )
    mqtt_ca_file: Path | None = Field(
        default=None, description="CA certificate file the broker's TLS certificate is checked with"
    )
    mqtt_cert_file: Path | None = Field(
        default=None, description="client certificate for a broker that wants one (with its key)"
    )
    mqtt_key_file: Path | None = Field(default=None, description="the client certificate's key")
    vda_interface: str = Field(default="uagv", description="the first level of the VDA 5050 topics")
    vda_map_id: str | None = Field(
        default=None, description="the mapId in VDA 5050 positions (default: the map's name)"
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

    @field_validator("cors_origins", "trusted_proxy_tokens", mode="before")
    @classmethod
    def _split_list(cls, value: object) -> object:
        if isinstance(value, str):
            return [part.strip() for part in value.split(",") if part.strip()]
        return value

    @field_validator("trusted_proxy_tokens")
    @classmethod
    def _token_ids(cls, value: list[str]) -> list[str]:
        ids: list[str] = []
        for entry in value:
            token = _TOKEN.match(entry)
            if token is None and not _TOKEN_ID.match(entry):
                # never echo the entry: it may be a mistyped token
                raise ValueError(
                    f"entry {len(ids) + 1} is neither a token id (12 letters and digits) "
                    "nor a machine token (tft_...)"
                )
            ids.append(token.group(1) if token else entry)
        return ids

    @field_validator("oidc_role_map", mode="before")
    @classmethod
    def _parse_role_map(cls, value: object) -> object:
        if not isinstance(value, str):
            return value
        pairs: dict[str, str] = {}
        for part in (p.strip() for p in value.split(",")):
            if not part:
                continue
            claim, sep, role = part.rpartition("=")
            if not sep or not claim.strip():
                raise ValueError(f"{part!r} is not VALUE=ROLE")
            pairs[claim.strip()] = role.strip()
        return pairs

    @field_validator("oidc_role_map")
    @classmethod
    def _known_roles(cls, value: dict[str, str]) -> dict[str, str]:
        for claim, role in value.items():
            if role not in ("staff", "admin"):
                raise ValueError(f"{claim}={role}: the role must be staff or admin")
        return value

    @model_validator(mode="after")
    def _oidc_complete(self) -> Settings:
        if self.oidc_issuer and not (self.oidc_client_id and self.oidc_client_secret):
            raise ValueError(
                "TOWFLEET_OIDC_ISSUER is set: TOWFLEET_OIDC_CLIENT_ID and "
                "TOWFLEET_OIDC_CLIENT_SECRET are needed too"
            )
        return self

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
