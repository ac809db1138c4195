"""docs/map-format.md stays true: its example loads and its printed output is real."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from cli.main import main
from protocol.hospital_map import MapError, load_map

DOC = Path(__file__).resolve().parents[2] / "docs" / "map-format.md"


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)


@pytest.fixture
def example() -> str:
    """The document's minimal example map."""
    return _blocks("yaml")[0]


def test_minimal_example_loads(example: str, tmp_path: Path) -> None:
    path = tmp_path / "one_corridor.yaml"
    path.write_text(example, encoding="utf-8")
    hospital = load_map(path)
    assert [s.name for s in hospital.stations] == ["ward-1", "lab-1"]
    red = hospital.lane("red-xray")
    # 7 m straight less the 1 m tangent, a quarter circle of 1 m, then 0.2 m north
    assert red.length_m == pytest.approx(6.0 + math.pi / 2 + 0.2, abs=1e-3)


def test_console_example_is_the_commands_output(
    example: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "one_corridor.yaml"
    path.write_text(example, encoding="utf-8")
    assert main(["stations", "--map", str(path)]) == 0
    console = _blocks("console")[0].splitlines()
    assert console[0] == "$ towfleet stations --map one_corridor.yaml"
    assert capsys.readouterr().out.splitlines() == console[1:]


@pytest.mark.parametrize(
    ("edits", "block"),
    [
        (
            {
                "[200, 30, 40]": "[200, 30, 400]",
                "{id: 0, x: 3.9, y: 3.27}": "{id: 0, x: 3.9, y: 3.27, colour: red}",
            },
            0,
        ),
        ({"lane: yellow-lab": "lane: yelow-lab", "y: 3.27}": "y: 3.03}"}, 1),
    ],
)
def test_error_examples_are_real(
    example: str, tmp_path: Path, edits: dict[str, str], block: int
) -> None:
    for old, new in edits.items():
        assert old in example
        example = example.replace(old, new)
    path = tmp_path / "bad.yaml"
    path.write_text(example, encoding="utf-8")
    with pytest.raises(MapError) as info:
        load_map(path)
    documented = _blocks("text")[block].splitlines()
    assert str(info.value).splitlines()[1:] == documented[1:]
