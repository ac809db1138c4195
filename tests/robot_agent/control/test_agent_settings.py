"""AgentSettings: documented defaults, environment overrides, clear validation errors."""

from __future__ import annotations

import typing

import pytest
from pydantic import ValidationError

from robot_agent.settings import AgentSettings


def test_every_setting_has_a_default_and_a_description() -> None:
    cfg = AgentSettings()
    for name, field in AgentSettings.model_fields.items():
        assert field.description, f"{name} has no description"
        assert not field.is_required(), f"{name} has no default"
        # None only where it means "off" (an optional law, e.g. tight_arc_controller)
        optional = type(None) in typing.get_args(field.annotation)
        assert getattr(cfg, name) is not None or optional, name
    assert cfg.control_rate_hz >= 50.0  # the controllers are tuned for a tick of 20 ms or less
    assert cfg.control_dt_s == pytest.approx(1.0 / cfg.control_rate_hz)
    assert 15.0 <= cfg.camera_rate_hz <= 30.0


def test_environment_overrides_use_the_towfleet_agent_prefix(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("TOWFLEET_AGENT_JERK_MAX_MPS3", "0.7")
    monkeypatch.setenv("TOWFLEET_AGENT_CONTROL_RATE_HZ", "50")
    cfg = AgentSettings()
    assert cfg.jerk_max_mps3 == 0.7
    assert cfg.control_dt_s == pytest.approx(0.02)


def test_a_bad_value_names_the_field(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("TOWFLEET_AGENT_ACCEL_LAT_MAX_MPS2", "-1")
    with pytest.raises(ValidationError, match="accel_lat_max_mps2"):
        AgentSettings()


def test_unknown_keyword_is_refused() -> None:
    with pytest.raises(ValidationError, match="jerk_max"):
        AgentSettings(jerk_max=1.0)  # type: ignore[call-arg]


def test_camera_may_not_outpace_the_control_loop() -> None:
    with pytest.raises(
        ValidationError, match=r"camera_rate_hz \(60.0\) must not exceed control_rate_hz \(50.0\)"
    ):
        AgentSettings(camera_rate_hz=60.0, control_rate_hz=50.0)
