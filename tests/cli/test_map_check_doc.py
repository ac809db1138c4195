"""docs/map-check.md stays true: its console examples are the commands' output."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from cli.main import main

DOCS = Path(__file__).resolve().parents[2] / "docs"


def _blocks(doc: str, language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", (DOCS / doc).read_text(encoding="utf-8"), re.S)


@pytest.fixture
def corridor(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    """docs/map-format.md's minimal example as one_corridor.yaml in the working folder."""
    monkeypatch.chdir(tmp_path)
    example = _blocks("map-format.md", "yaml")[0]
    Path("one_corridor.yaml").write_text(example, encoding="utf-8")
    turned = example.replace(
        "pose: {x: 10.0, y: 2.9, yaw_rad: 0.0}", "pose: {x: 10.0, y: 2.9, yaw_rad: 3.1416}"
    )
    assert turned != example
    Path("bad_corridor.yaml").write_text(turned, encoding="utf-8")
    return example


@pytest.mark.parametrize(("block", "status"), [(0, 0), (1, 2)])
def test_check_examples_are_the_commands_output(
    corridor: str, capsys: pytest.CaptureFixture[str], block: int, status: int
) -> None:
    command, *expected = _blocks("map-check.md", "console")[block].splitlines()
    assert command.startswith("$ towfleet map check ")
    assert main(command.split()[2:]) == status
    assert capsys.readouterr().out.splitlines() == expected


def test_json_example_is_the_first_error(corridor: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["map", "check", "bad_corridor.yaml", "--json"]) == 2
    report = json.loads(capsys.readouterr().out)
    assert (len(report["errors"]), len(report["warnings"])) == (2, 2)
    assert report["errors"][0] == json.loads(_blocks("map-check.md", "json")[0])


def test_generate_example_is_the_commands_output(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    command, *expected = _blocks("map-check.md", "console")[2].splitlines()
    assert command == "$ towfleet map generate --seed 1 --out floor.yaml"
    assert main(command.split()[2:]) == 0
    assert capsys.readouterr().err.splitlines() == expected
