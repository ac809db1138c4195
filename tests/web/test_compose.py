"""docker-compose.yml and the Dockerfile, checked without Docker (it cannot run here):
every service runs a real ``towfleet`` subcommand whose flags parse and whose
``--help`` works, and every environment variable it sets is one that command reads."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import pytest
import yaml

from cli.commands import dashboard
from cli.main import COMMANDS, build_parser
from robot_agent.settings import AgentSettings
from server.settings import Settings

REPO = Path(__file__).resolve().parents[2]
COMPOSE = yaml.safe_load((REPO / "docker-compose.yml").read_text())
SERVICES: dict[str, dict[str, Any]] = COMPOSE["services"]
TOWFLEET = {name: svc for name, svc in SERVICES.items() if svc.get("image") == "towfleet:latest"}
POSTGRES_IMAGE_SETTINGS = {"POSTGRES_USER", "POSTGRES_PASSWORD", "POSTGRES_DB"}


def known_environment(subcommand: str) -> set[str]:
    """The variables a subcommand reads: its settings objects' fields, plus the ones
    its command module looks up itself."""
    if subcommand == "serve":
        return {f"TOWFLEET_{name.upper()}" for name in Settings.model_fields}
    if subcommand == "agent":
        fields = {f"TOWFLEET_AGENT_{name.upper()}" for name in AgentSettings.model_fields}
        return fields | {"TOWFLEET_AGENT_TOKEN"}
    if subcommand == "dashboard":
        return set(dashboard.ENVIRONMENT)
    raise AssertionError(f"no settings known for towfleet {subcommand}")


def test_the_stack_has_the_services_the_issue_names() -> None:
    assert set(SERVICES) == {"postgres", "dispatcher", "agent-1", "agent-2", "agent-3", "dashboard"}
    assert set(TOWFLEET) == set(SERVICES) - {"postgres"}
    assert all(svc["build"] == "." for svc in TOWFLEET.values())


@pytest.mark.parametrize("name", sorted(TOWFLEET))
def test_every_command_is_a_towfleet_subcommand_whose_flags_parse(name: str) -> None:
    argv = [str(a) for a in TOWFLEET[name]["command"]]
    assert argv[0] in COMMANDS, f"{name}: {argv[0]!r} is not a towfleet subcommand"
    try:
        args = build_parser(argv).parse_args(argv)
    except SystemExit as exc:
        raise AssertionError(f"{name}: towfleet {' '.join(argv)} does not parse") from exc
    assert callable(getattr(args, "run", None))


@pytest.mark.parametrize("subcommand", sorted({str(s["command"][0]) for s in TOWFLEET.values()}))
@pytest.mark.slow
def test_every_subcommand_used_has_a_working_help(subcommand: str) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "cli.main", subcommand, "--help"],
        cwd=REPO, capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert f"usage: towfleet {subcommand}" in done.stdout


@pytest.mark.parametrize("name", sorted(SERVICES))
def test_every_environment_variable_is_a_known_setting(name: str) -> None:
    env = set(SERVICES[name].get("environment", {}))
    if name == "postgres":
        assert env <= POSTGRES_IMAGE_SETTINGS
        return
    known = known_environment(str(SERVICES[name]["command"][0]))
    assert env - known == set(), f"{name} sets variables its command never reads"


def test_the_services_are_wired_to_each_other() -> None:
    dispatcher = SERVICES["dispatcher"]["environment"]
    assert re.fullmatch(r"postgresql://towfleet:\$\{POSTGRES_PASSWORD:-\w+\}@postgres:5432/towfleet",
                        dispatcher["TOWFLEET_DATABASE_URL"])  # fmt: skip
    assert SERVICES["dispatcher"]["ports"] == [f"{dispatcher['TOWFLEET_PORT']}:8000"]
    api = f"http://dispatcher:{dispatcher['TOWFLEET_PORT']}"
    assert SERVICES["dashboard"]["environment"]["TOWFLEET_API_URL"] == api
    robots = []
    for k in (1, 2, 3):
        argv = [str(a) for a in SERVICES[f"agent-{k}"]["command"]]
        assert argv[argv.index("--dispatcher") + 1] == api
        robots.append(argv[argv.index("--robot-id") + 1])
        token = SERVICES[f"agent-{k}"]["environment"]["TOWFLEET_AGENT_TOKEN"]
        assert token == f"${{TOWFLEET_AGENT_TOKEN_TOW_0{k}:-}}"
    assert robots == ["tow-01", "tow-02", "tow-03"]
    for name in ("agent-1", "agent-2", "agent-3", "dashboard"):
        assert SERVICES[name]["depends_on"]["dispatcher"]["condition"] == "service_healthy"
    # docker/make-env.sh writes exactly the tokens the agents read
    script = (REPO / "docker" / "make-env.sh").read_text()
    assert re.search(r"for robot in (.+); do", script).group(1).split() == robots  # type: ignore[union-attr]


def test_the_image_holds_every_package_and_runs_towfleet() -> None:
    dockerfile = (REPO / "Dockerfile").read_text()
    copied = set(re.findall(r"^COPY (\S+?)/? ", dockerfile, flags=re.M))
    packages = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"][
        "packages"
    ]["find"]["include"]
    wanted = {p.rstrip("*") for p in packages}
    assert wanted | {"maps"} <= copied, f"not copied: {sorted(wanted - copied)}"
    assert 'ENTRYPOINT ["towfleet"]' in dockerfile
    assert "USER towfleet" in dockerfile  # not root
