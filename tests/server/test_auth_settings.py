"""Sign-in settings: the OIDC role map and a provider configured only in part."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from server.settings import Settings


def test_the_role_map_is_read_from_value_role_pairs(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("TOWFLEET_OIDC_ROLE_MAP", "towfleet-admins=admin, ward=3=staff ,")
    assert Settings().oidc_role_map == {"towfleet-admins": "admin", "ward=3": "staff"}


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("nurses", "'nurses' is not VALUE=ROLE"),
        ("nurses=doctor", "nurses=doctor: the role must be staff or admin"),
        ("=staff", "'=staff' is not VALUE=ROLE"),
    ],
)
def test_a_bad_role_map_is_refused_naming_the_pair(
    monkeypatch: pytest.MonkeyPatch, value: str, message: str
) -> None:
    monkeypatch.setenv("TOWFLEET_OIDC_ROLE_MAP", value)
    with pytest.raises(ValidationError, match="oidc_role_map") as refused:
        Settings()
    assert message in str(refused.value)


def test_an_issuer_without_its_client_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("TOWFLEET_OIDC_ISSUER", "https://login.hospital.example")
    with pytest.raises(ValidationError, match="TOWFLEET_OIDC_CLIENT_ID and"):
        Settings()
    monkeypatch.setenv("TOWFLEET_OIDC_CLIENT_ID", "towfleet")
    monkeypatch.setenv("TOWFLEET_OIDC_CLIENT_SECRET", "s" * 30)
    assert Settings().oidc_client_secret is not None
    assert "s" * 30 not in repr(Settings())


def test_trusted_proxies_are_token_ids_or_tokens_and_only_ids_are_kept(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    token = "tft_0123456789ab_" + "x" * 43
    monkeypatch.setenv("TOWFLEET_TRUSTED_PROXY_TOKENS", f"ba9876543210, {token}")
    assert Settings().trusted_proxy_tokens == ["ba9876543210", "0123456789ab"]
    monkeypatch.setenv("TOWFLEET_TRUSTED_PROXY_TOKENS", "ba9876543210,tft_secret-ish-typo")
    with pytest.raises(ValidationError, match="trusted_proxy_tokens") as refused:
        Settings()
    assert "entry 2 is neither a token id" in str(refused.value)
    assert "secret-ish" not in str(refused.value)  # a mistyped token is never echoed
