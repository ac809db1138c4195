"""A raw TCP client on loopback for the tests of what a slow or partial request gets."""

from __future__ import annotations

import asyncio
from dataclasses import dataclass


@dataclass(frozen=True)
class Ending:
    """What a connection received before the server closed it, and when [s]."""

    received: bytes
    closed_after_s: float | None  # None: still open at the deadline

    @property
    def status_line(self) -> str:
        return self.received.split(b"\r\n", 1)[0].decode(errors="replace")


async def send_and_wait_close(port: int, data: bytes, *, deadline_s: float) -> Ending:
    """Send ``data`` (perhaps an unfinished request), then read until the server closes."""
    loop = asyncio.get_running_loop()
    # before the connect: the server's deadline runs from its accept, which the
    # client's connect returns after (a clock started then read 0.1994 for a 0.2 s one)
    start = loop.time()
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    received = b""
    try:
        if data:
            writer.write(data)
            await writer.drain()
        async with asyncio.timeout(deadline_s):
            while chunk := await reader.read(4096):
                received += chunk
        return Ending(received, loop.time() - start)
    except TimeoutError:
        return Ending(received, None)
    except ConnectionResetError:
        return Ending(received, loop.time() - start)
    finally:
        writer.close()
