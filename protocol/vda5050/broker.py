"""Where the MQTT broker is and how to log in: ``mqtt://`` or ``mqtts://`` (TLS) URLs.

``mqtts://robot-7:SECRET@broker.hospital.example:8883`` names the host, the TLS
port and one robot's own credentials; ``ca_file`` trusts a private CA and
``cert_file``/``key_file`` log in with a client certificate instead of (or beside)
the password. docs/vda5050.md, "Deploying with a broker", shows the broker side.
"""

from __future__ import annotations

import socket
import ssl
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlsplit

from protocol.errors import TowFleetError

DEFAULT_PORTS = {"mqtt": 1883, "mqtts": 8883}


class BrokerUrlError(TowFleetError, ValueError):
    """A broker URL or TLS file that cannot be used; the message names it."""


@dataclass(frozen=True)
class Broker:
    host: str
    port: int
    tls: bool
    username: str | None = None
    password: str | None = None
    ca_file: Path | None = None
    cert_file: Path | None = None
    key_file: Path | None = None

    @classmethod
    def from_url(
        cls,
        url: str,
        *,
        ca_file: Path | None = None,
        cert_file: Path | None = None,
        key_file: Path | None = None,
        password: str | None = None,
    ) -> Broker:
        """Parse ``mqtt[s]://[USER[:PASSWORD]@]HOST[:PORT]``; ``password`` overrides the URL's."""
        parts = urlsplit(url)
        if parts.scheme not in DEFAULT_PORTS:
            raise BrokerUrlError(
                f"broker URL {_safe(url)!r}: scheme must be mqtt:// or mqtts:// (TLS)"
            )
        if not parts.hostname:
            raise BrokerUrlError(f"broker URL {_safe(url)!r}: no host")
        try:
            port = parts.port or DEFAULT_PORTS[parts.scheme]
        except ValueError:
            raise BrokerUrlError(f"broker URL {_safe(url)!r}: the port is not a number") from None
        for what, path in (("ca file", ca_file), ("cert file", cert_file), ("key file", key_file)):
            if path is not None and not path.is_file():
                raise BrokerUrlError(f"broker {what} {str(path)!r} does not exist")
        if (cert_file is None) != (key_file is None):
            raise BrokerUrlError("broker TLS: give both the client cert file and its key file")
        return cls(
            host=parts.hostname,
            port=port,
            tls=parts.scheme == "mqtts",
            username=unquote(parts.username) if parts.username else None,
            password=password or (unquote(parts.password) if parts.password else None),
            ca_file=ca_file,
            cert_file=cert_file,
            key_file=key_file,
        )

    def client_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for ``aiomqtt.Client`` (host, port, login, TLS context)."""
        # Nagle's algorithm holds a small message back until the broker acknowledges the
        # last one, which a delayed ACK leaves for 40 ms: off, as the broker side should be
        # (docs/vda5050.md, ``set_tcp_nodelay``)
        nodelay = (socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        kwargs: dict[str, Any] = {"hostname": self.host, "port": self.port,
                                  "socket_options": [nodelay]}  # fmt: skip
        if self.username:
            kwargs["username"] = self.username
            kwargs["password"] = self.password
        if self.tls:
            context = ssl.create_default_context(cafile=str(self.ca_file) if self.ca_file else None)
            if self.cert_file and self.key_file:
                context.load_cert_chain(str(self.cert_file), str(self.key_file))
            kwargs["tls_context"] = context
        return kwargs

    def __str__(self) -> str:
        who = f"{self.username}@" if self.username else ""
        return f"{'mqtts' if self.tls else 'mqtt'}://{who}{self.host}:{self.port}"


def _safe(url: str) -> str:
    """The URL without its password, for error messages and logs."""
    parts = urlsplit(url)
    if parts.password is None:
        return url
    return url.replace(f":{parts.password}@", ":***@", 1)
