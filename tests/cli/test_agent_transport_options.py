"""``towfleet agent --transport mqtt``: bad broker options get one line naming the option,
before any simulated floor is built."""

from __future__ import annotations

import pytest

from cli.main import main


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--transport", "mqtt"], "--broker: the MQTT broker's URL is required"),
        (
            ["--transport", "mqtt", "--broker", "http://b:1883"],
            "scheme must be mqtt:// or mqtts://",
        ),
        (["--transport", "mqtt", "--broker", "mqtt://b:port"], "the port is not a number"),
        (["--transport", "mqtt", "--broker", "mqtt://u:hunter2@b:x"], "mqtt://u:***@b:x"),
        (
            ["--transport", "mqtt", "--broker", "mqtt://b", "--vda-interface", "a/b"],
            "interface: 'a/b' is not a valid MQTT topic level",
        ),
        (["--transport", "ws"], "--dispatcher: the dispatcher's URL is required"),
    ],
)
def test_a_bad_broker_option_is_named(
    argv: list[str],
    message: str,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("TOWFLEET_MQTT_URL", raising=False)
    assert main(["agent", "--robot-id", "r1", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and "hunter2" not in err, err
