"""docker-compose.yml and the Dockerfile, checked without a Docker engine (none runs
here): Debian's ``docker-compose config`` validates and resolves the file; every
service runs a real ``towfleet`` subcommand whose flags parse and whose ``--help``
works; every environment variable it sets is one that command reads; and the
credentials the init service writes are the ones the agents and dashboard read."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import pytest
import yaml

from cli.commands import dashboard, setup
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
    its command module looks up itself, each also as ``<NAME>_FILE`` (cli.secret_files)."""
    names = _known(subcommand)
    return names | {f"{name}_FILE" for name in names}


def _known(subcommand: str) -> set[str]:
    if subcommand == "serve":
        return {f"TOWFLEET_{name.upper()}" for name in Settings.model_fields}
    if subcommand == "setup":
        return {f"TOWFLEET_{name.upper()}" for name in Settings.model_fields} | set(
            setup.ENVIRONMENT
        )
    if subcommand == "agent":
        fields = {f"TOWFLEET_AGENT_{name.upper()}" for name in AgentSettings.model_fields}
        return fields | {"TOWFLEET_AGENT_TOKEN"}
    if subcommand == "dashboard":
        return set(dashboard.ENVIRONMENT)
    raise AssertionError(f"no settings known for towfleet {subcommand}")


def test_the_stack_has_the_services_the_issue_names() -> None:
    assert set(SERVICES) == {
        "postgres", "init", "dispatcher", "agent-1", "agent-2", "agent-3", "dashboard"
    }  # fmt: skip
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
    init = [str(a) for a in SERVICES["init"]["command"]]
    folder = init[init.index("--credentials-dir") + 1]
    assert SERVICES["init"]["volumes"] == [f"credentials:{folder}"]
    robots = []
    for k in (1, 2, 3):
        argv = [str(a) for a in SERVICES[f"agent-{k}"]["command"]]
        assert argv[argv.index("--dispatcher") + 1] == api
        robots.append(argv[argv.index("--robot-id") + 1])
        env = SERVICES[f"agent-{k}"]["environment"]
        assert env == {"TOWFLEET_AGENT_TOKEN_FILE": f"{folder}/{robots[-1]}.token"}
        assert SERVICES[f"agent-{k}"]["volumes"] == [f"credentials:{folder}:ro"]
    assert robots == ["tow-01", "tow-02", "tow-03"]
    # init writes exactly the tokens the agents read, and the first admin account
    assert init[init.index("--agents") + 1].split(",") == robots
    assert init[init.index("--admin") + 1] == "admin"
    for name in ("agent-1", "agent-2", "agent-3", "dashboard"):
        assert SERVICES[name]["depends_on"]["dispatcher"]["condition"] == "service_healthy"
    assert SERVICES["dispatcher"]["depends_on"]["init"] == {
        "condition": "service_completed_successfully"
    }
    assert SERVICES["init"]["depends_on"]["postgres"]["condition"] == "service_healthy"


def test_nothing_in_the_file_holds_a_staff_or_admin_credential() -> None:
    """The dashboard gets a viewer token only; people sign in with their own accounts."""
    init = [str(a) for a in SERVICES["init"]["command"]]
    folder = init[init.index("--credentials-dir") + 1]
    dash = SERVICES["dashboard"]
    assert dash["environment"]["TOWFLEET_VIEWER_TOKEN_FILE"] == f"{folder}/{setup.DASHBOARD_FILE}"
    assert dash["volumes"] == [f"credentials:{folder}:ro"]
    proxy = SERVICES["dispatcher"]["environment"]["TOWFLEET_TRUSTED_PROXY_TOKENS_FILE"]
    assert proxy == f"{folder}/{setup.DASHBOARD_FILE}"
    for name, svc in SERVICES.items():
        for variable in svc.get("environment", {}):
            if "TOKEN" in variable:
                assert variable in {
                    "TOWFLEET_AGENT_TOKEN_FILE",
                    "TOWFLEET_VIEWER_TOKEN_FILE",
                    "TOWFLEET_TRUSTED_PROXY_TOKENS_FILE",  # the same viewer token
                }, (
                    name,
                    variable,
                )
    assert setup.plan_of(build_parser(init).parse_args(init)).files[setup.DASHBOARD_FILE] == (
        "viewer",
        None,
    )
    assert "TOWFLEET_BOOTSTRAP_ADMIN_PASSWORD" in (REPO / "README.md").read_text()
    assert not (REPO / "docker" / "make-env.sh").exists()


DOCKER_COMPOSE = shutil.which("docker-compose") or "/usr/bin/docker-compose"


@pytest.mark.skipif(
    not Path(DOCKER_COMPOSE).exists(),
    reason="docker-compose is not installed (Debian: apt-get install docker-compose; "
    ".ci/run installs it)",
)
def test_docker_compose_validates_and_resolves_the_file(tmp_path: Path) -> None:
    """A real compose implementation parses the file (no engine needed for ``config``)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("TOWFLEET_", "POSTGRES_"))}
    done = subprocess.run(
        [DOCKER_COMPOSE, "--project-directory", str(REPO), "-f", str(REPO / "docker-compose.yml"),
         "config"],
        capture_output=True, text=True, timeout=60, check=False, env=env, cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    resolved = yaml.safe_load(done.stdout)
    services = resolved["services"]
    assert set(services) == set(SERVICES)
    assert services["dispatcher"]["depends_on"] == {
        "init": {"condition": "service_completed_successfully"},
        "postgres": {"condition": "service_healthy"},
    }
    url = "postgresql://towfleet:towfleet@postgres:5432/towfleet"
    for name in ("init", "dispatcher"):
        assert services[name]["environment"]["TOWFLEET_DATABASE_URL"] == url
    assert services["init"]["environment"]["TOWFLEET_BOOTSTRAP_ADMIN_PASSWORD"] == ""
    assert services["init"]["restart"] == "no" and services["agent-1"]["restart"] == (
        "unless-stopped"
    )
    assert {"credentials", "postgres-data"} == set(resolved["volumes"])
    # docker-compose 1.29 keeps the short form; later versions expand it
    mount = services["agent-1"]["volumes"][0]
    if isinstance(mount, dict):
        mount = f"{mount['source']}:{mount['target']}" + (":ro" if mount.get("read_only") else "")
    assert services["agent-1"]["volumes"] == [mount] and mount == "credentials:/credentials:ro"
    for name in ("postgres", "dispatcher", "dashboard"):
        assert services[name]["healthcheck"]["test"][0] == "CMD"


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
    # a new credentials volume takes the folder's owner: the service user, not root
    assert "chown towfleet:towfleet /credentials" in dockerfile
