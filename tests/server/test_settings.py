"""Settings from TOWFLEET_* environment variables."""

from __future__ import annotations

from pathlib import Path

import pytest

from maps import DEMO_HOSPITAL as DEFAULT_MAP
from server.settings import Settings


def test_environment_variables_configure_the_service(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("TOWFLEET_PORT", "9100")
    monkeypatch.setenv("TOWFLEET_CORS_ORIGINS", "https://a.example, https://b.example")
    monkeypatch.setenv("TOWFLEET_MAP", "maps/other.yaml")
    monkeypatch.setenv("TOWFLEET_BOOTSTRAP_ADMIN_TOKEN", "s3cret-" + "x" * 30)
    monkeypatch.setenv("TOWFLEET_DATA_DIR", "/var/lib/towfleet")
    settings = Settings()
    assert settings.port == 9100
    assert settings.cors_origins == ["https://a.example", "https://b.example"]
    assert settings.map_path == Path("maps/other.yaml")
    assert settings.resolved_database_url() == "sqlite:////var/lib/towfleet/towfleet.db"
    assert "s3cret" not in repr(settings)  # a secret never shows in logs or tracebacks


def test_defaults_are_closed_and_local(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("TOWFLEET_CORS_ORIGINS", "TOWFLEET_BOOTSTRAP_ADMIN_TOKEN", "TOWFLEET_MAP"):
        monkeypatch.delenv(name, raising=False)
    settings = Settings()
    assert settings.host == "127.0.0.1" and settings.cors_origins == []
    assert settings.bootstrap_admin_token is None
    assert settings.map_path == DEFAULT_MAP and DEFAULT_MAP.name == "demo_hospital.yaml"


def test_hardening_settings_come_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("TOWFLEET_HEADER_TIMEOUT_S", "2.5")
    monkeypatch.setenv("TOWFLEET_BODY_TIMEOUT_S", "4")
    monkeypatch.setenv("TOWFLEET_RATE_LIMIT_PER_S", "0")
    monkeypatch.setenv("TOWFLEET_WS_MAX_PER_CREDENTIAL", "3")
    monkeypatch.setenv("TOWFLEET_METRICS_TOKEN", "scrape-" + "m" * 20)
    settings = Settings()
    assert (settings.header_timeout_s, settings.body_timeout_s) == (2.5, 4.0)
    assert settings.rate_limit_per_s == 0 and settings.ws_max_per_credential == 3
    assert settings.metrics_token is not None and "scrape" not in repr(settings)


def test_a_short_metrics_token_is_refused_without_echoing_it() -> None:
    with pytest.raises(ValueError) as refused:
        Settings(metrics_token="guessable")
    assert "must be at least 24 characters" in str(refused.value)
    assert "guessable" not in str(refused.value)
