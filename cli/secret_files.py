"""``TOWFLEET_<NAME>_FILE``: a secret read from a file, the Docker secrets convention.

``TOWFLEET_AGENT_TOKEN_FILE=/credentials/tow-01.token`` sets ``TOWFLEET_AGENT_TOKEN``
to the file's content (trailing whitespace dropped) before any command reads its
environment, so a token need not sit in a compose file, an ``.env`` or ``ps``. A
variable set directly wins over its file.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

from cli.errors import CliError

SUFFIX = "_FILE"
MAX_BYTES = 4096  # a secret, not a document


def load_secret_files(environ: MutableMapping[str, str] = os.environ) -> list[str]:
    """Fill each unset ``TOWFLEET_X`` from ``TOWFLEET_X_FILE``; the names filled."""
    filled = []
    for name, path in sorted(environ.items()):
        if not (name.startswith("TOWFLEET_") and name.endswith(SUFFIX)) or not path:
            continue
        target = name.removesuffix(SUFFIX)
        if environ.get(target):
            continue
        try:
            with Path(path).open("rb") as f:
                raw = f.read(MAX_BYTES + 1)
        except OSError as exc:
            raise CliError(f"{name}: cannot read {path}: {exc.strerror or exc}") from None
        if len(raw) > MAX_BYTES:
            raise CliError(f"{name}: {path} is over {MAX_BYTES} bytes; it should hold one secret")
        value = raw.decode("utf-8", errors="replace").strip()
        if not value:
            raise CliError(f"{name}: {path} is empty")
        environ[target] = value
        filled.append(target)
    return filled
