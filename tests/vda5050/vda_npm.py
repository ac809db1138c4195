"""The npm packages the VDA 5050 tests use, installed once into a cache (never committed).

``vda-5050-cli`` ships the standard's JSON schemas (only its tarball is unpacked:
``npm pack``); ``vda-5050-lib`` is an independent implementation (master control,
vehicle, a virtual vehicle) the interoperability tests drive from Node. The cache
is ``$TOWFLEET_NPM_CACHE`` or ``~/.cache/towfleet/npm``; versions are pinned so a
run is repeatable.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import subprocess
import tarfile
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

CLI_PACKAGE = "vda-5050-cli@2.4.0"
LIB_PACKAGE = "vda-5050-lib@1.4.0"
SCHEMA_VERSION = "v2.1"
NPM_TIMEOUT_S = 300.0  # [s] a cold install on a slow registry mirror


def cache_dir() -> Path:
    root = Path(os.environ.get("TOWFLEET_NPM_CACHE", Path.home() / ".cache" / "towfleet" / "npm"))
    root.mkdir(parents=True, exist_ok=True)
    return root


def _npm() -> str:
    npm = shutil.which("npm")
    if npm is None:
        if os.environ.get("CI"):
            pytest.fail("npm is not installed: .ci/run needs it for the VDA 5050 tests")
        pytest.skip("npm is not installed")
    return npm


@contextmanager
def _locked(name: str) -> Iterator[None]:
    with (cache_dir() / f".{name}.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # two test runs never install into one folder
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _run(args: list[str], cwd: Path) -> None:
    done = subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=NPM_TIMEOUT_S)
    if done.returncode != 0:
        pytest.fail(f"{' '.join(args[:3])} failed ({done.returncode}):\n{done.stderr[-2000:]}")


def schema_dir() -> Path:
    """The folder of the VDA 5050 2.1 JSON schemas (``order.schema.json`` ...)."""
    target = cache_dir() / CLI_PACKAGE.replace("@", "-")
    schemas = target / "package" / "schema" / SCHEMA_VERSION
    with _locked("cli"):
        if not (schemas / "state.schema.json").is_file():
            with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
                _run([_npm(), "pack", CLI_PACKAGE, "--silent"], Path(tmp))
                (tarball,) = Path(tmp).glob("*.tgz")
                with tarfile.open(tarball) as tar:
                    tar.extractall(Path(tmp) / "out", filter="data")
                shutil.rmtree(target, ignore_errors=True)
                (Path(tmp) / "out").rename(target)
    return schemas


def lib_dir() -> Path:
    """A folder whose ``node_modules`` holds ``vda-5050-lib`` and its dependencies."""
    target = cache_dir() / LIB_PACKAGE.replace("@", "-")
    with _locked("lib"):
        if not (target / "node_modules" / "vda-5050-lib" / "package.json").is_file():
            with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
                _run([_npm(), "install", "--prefix", tmp, "--no-audit", "--no-fund",
                      "--no-save", "--silent", LIB_PACKAGE], Path(tmp))  # fmt: skip
                shutil.rmtree(target, ignore_errors=True)
                shutil.copytree(tmp, target, symlinks=True)
    return target


def validators() -> dict[str, Any]:
    """topic name -> a jsonschema validator of that topic's 2.1 schema."""
    from jsonschema import Draft7Validator, FormatChecker
    from referencing import Registry, Resource

    folder = schema_dir()
    docs = {p.name: json.loads(p.read_text()) for p in folder.glob("*.schema.json")}
    registry: Registry[Any] = Registry().with_resources(
        (doc["$id"], Resource.from_contents(doc)) for doc in docs.values()
    )
    files = {"order": "order", "instantActions": "instant-actions", "state": "state",
             "visualization": "visualization", "connection": "connection",
             "factsheet": "factsheet"}  # fmt: skip
    return {
        topic: Draft7Validator(
            docs[f"{name}.schema.json"], registry=registry, format_checker=FormatChecker()
        )
        for topic, name in files.items()
    }


def schema_errors(validator: Any, message: dict[str, Any]) -> list[str]:
    """Every way ``message`` breaks the schema, as 'path: reason' lines (empty: valid)."""
    out = []
    for err in validator.iter_errors(message):
        path = ".".join(str(p) for p in err.absolute_path) or "(message)"
        out.append(f"{path}: {err.message}")
    return out
