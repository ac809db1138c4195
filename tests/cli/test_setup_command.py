"""``towfleet setup`` (compose's init service) and ``TOWFLEET_<NAME>_FILE`` secrets."""

from __future__ import annotations

import asyncio
import stat
from pathlib import Path

import pytest

from cli.errors import CliError
from cli.main import main
from cli.secret_files import load_secret_files
from server.accounts import LoginPolicy, SignedIn, sign_in
from server.db.session import Database
from server.security import authenticate_token, revoke_token

PASSWORD = "first admin passphrase"


def _db(tmp_path: Path) -> Database:
    return Database(f"sqlite:///{tmp_path / 'towfleet.db'}")


async def _roles(tmp_path: Path, folder: Path) -> dict[str, tuple[str, str | None]]:
    db = _db(tmp_path)
    try:
        async with db.read() as session:
            out = {}
            for path in sorted(folder.glob("*.token")):
                p = await authenticate_token(session, path.read_text().strip())
                out[path.name] = (p.role, p.robot_id)
            return out
    finally:
        await db.dispose()


async def _sign_in(tmp_path: Path, name: str, password: str) -> object:
    db = _db(tmp_path)
    try:
        async with db.write() as session:
            return await sign_in(session, name, password, policy=LoginPolicy(slowdown_s=0))
    finally:
        await db.dispose()


async def _revoke(tmp_path: Path, token_id: str) -> None:
    db = _db(tmp_path)
    try:
        async with db.write() as session:
            assert await revoke_token(session, token_id)
    finally:
        await db.dispose()


def test_setup_writes_credentials_once_and_the_first_admin_from_the_environment(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "credentials"
    folder.mkdir()
    monkeypatch.setenv("TOWFLEET_BOOTSTRAP_ADMIN_PASSWORD", PASSWORD)
    argv = ["setup", "--credentials-dir", str(folder), "--agents", "tow-01,tow-02",
            "--admin", "admin", "--database-url", f"sqlite:///{tmp_path / 'towfleet.db'}"]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "setup: created admin account 'admin'" in out
    assert PASSWORD not in out
    assert asyncio.run(_roles(tmp_path, folder)) == {
        "dashboard.token": ("viewer", None),
        "tow-01.token": ("agent", "tow-01"),
        "tow-02.token": ("agent", "tow-02"),
    }
    for path in folder.iterdir():
        assert stat.S_IMODE(path.stat().st_mode) == 0o600, path
    assert isinstance(asyncio.run(_sign_in(tmp_path, "admin", PASSWORD)), SignedIn)
    before = {p.name: p.read_text() for p in folder.iterdir()}

    # a revoked token is replaced on the next start; the others and the admin are kept
    revoked = before["tow-02.token"].split("_")[1]
    asyncio.run(_revoke(tmp_path, revoked))
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert f"kept {folder / 'tow-01.token'} (agent)" in out
    assert f"wrote {folder / 'tow-02.token'} (agent token" in out
    assert "admin accounts exist (admin); none created" in out
    after = {p.name: p.read_text() for p in folder.iterdir()}
    assert after["tow-01.token"] == before["tow-01.token"]
    assert after["dashboard.token"] == before["dashboard.token"]
    assert after["tow-02.token"] != before["tow-02.token"]


def test_setup_without_a_password_prints_a_generated_one_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("TOWFLEET_BOOTSTRAP_ADMIN_PASSWORD", raising=False)
    argv = ["setup", "--credentials-dir", str(tmp_path), "--admin", "root",
            "--database-url", f"sqlite:///{tmp_path / 'towfleet.db'}"]  # fmt: skip
    assert main(argv) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith("setup: the password of 'root' is shown this once")
    password = line.split()[-1]
    assert len(password) == 24
    assert isinstance(asyncio.run(_sign_in(tmp_path, "root", password)), SignedIn)
    assert main(argv) == 0
    assert password not in capsys.readouterr().out  # never again


def test_setup_refuses_bad_input_naming_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    url = ["--database-url", f"sqlite:///{tmp_path / 'towfleet.db'}"]
    assert main(["setup", "--credentials-dir", str(tmp_path / "nope"), *url]) == 2
    assert f"--credentials-dir: {tmp_path / 'nope'} is not a directory" in capsys.readouterr().err
    monkeypatch.setenv("TOWFLEET_BOOTSTRAP_ADMIN_PASSWORD", "short")
    assert main(["setup", "--credentials-dir", str(tmp_path), "--admin", "a", *url]) == 2
    assert "TOWFLEET_BOOTSTRAP_ADMIN_PASSWORD: a password must be 12 to 256" in (
        capsys.readouterr().err
    )
    assert main(["setup", "--credentials-dir", str(tmp_path), "--agents", "tow 1", *url]) == 2
    assert "--agents: robot id 'tow 1' must match" in capsys.readouterr().err


def test_a_secret_is_read_from_its_file_unless_set_directly(tmp_path: Path) -> None:
    secret = tmp_path / "agent.token"
    secret.write_text("tft_abc_secret\n")
    env = {"TOWFLEET_AGENT_TOKEN_FILE": str(secret), "OTHER_FILE": "/nonexistent"}
    assert load_secret_files(env) == ["TOWFLEET_AGENT_TOKEN"]
    assert env["TOWFLEET_AGENT_TOKEN"] == "tft_abc_secret"
    direct = {"TOWFLEET_AGENT_TOKEN_FILE": str(secret), "TOWFLEET_AGENT_TOKEN": "given"}
    assert load_secret_files(direct) == [] and direct["TOWFLEET_AGENT_TOKEN"] == "given"
    missing = {"TOWFLEET_VIEWER_TOKEN_FILE": str(tmp_path / "gone.token")}
    with pytest.raises(CliError, match=r"TOWFLEET_VIEWER_TOKEN_FILE: cannot read .*gone\.token"):
        load_secret_files(missing)
    (tmp_path / "empty").write_text("\n")
    with pytest.raises(CliError, match="is empty"):
        load_secret_files({"TOWFLEET_X_FILE": str(tmp_path / "empty")})
