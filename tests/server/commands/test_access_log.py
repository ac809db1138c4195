"""Tokens never reach the logs, through uvicorn's own access and default formatters."""

from __future__ import annotations

import io
import logging
from typing import Any

from uvicorn.logging import AccessFormatter, DefaultFormatter

from cli.commands.serve import RedactTokens, log_config

SECRET = "tft_abc_SECRET"


class _Strict(logging.StreamHandler[io.StringIO]):
    def handleError(self, record: logging.LogRecord) -> None:
        raise AssertionError(f"the log line could not be formatted: {record.msg!r}")


def _emit(formatter: logging.Formatter, handler_name: str, msg: str, *args: Any) -> str:
    config = log_config("info")
    assert config["handlers"][handler_name]["filters"] == ["redact_tokens"]
    out = io.StringIO()
    handler = _Strict(out)
    handler.setFormatter(formatter)
    handler.addFilter(RedactTokens())
    logger = logging.Logger(f"test.{handler_name}")  # not registered: global logging untouched
    logger.addHandler(handler)
    logger.info(msg, *args)
    return out.getvalue()


def test_an_access_line_with_a_token_query_is_logged_redacted_not_dropped() -> None:
    fmt = log_config("info")["formatters"]["access"]["fmt"]
    line = _emit(
        AccessFormatter(fmt=fmt, use_colors=False),
        "access",
        '%s - "%s %s HTTP/%s" %d',
        "127.0.0.1:5000",
        "GET",
        f"/api/v1/events?since=4&token={SECRET}",
        "1.1",
        200,
    )
    assert SECRET not in line
    assert '127.0.0.1:5000 - "GET /api/v1/events?since=4&token=*** HTTP/1.1" 200' in line


def test_a_websocket_accept_line_with_a_token_is_redacted() -> None:
    fmt = log_config("info")["formatters"]["default"]["fmt"]
    line = _emit(
        DefaultFormatter(fmt=fmt, use_colors=False),
        "default",
        '%s - "WebSocket %s" [accepted]',
        "127.0.0.1:5001",
        f"/api/v1/events?token={SECRET}&types=ride.updated",
    )
    assert SECRET not in line
    assert '"WebSocket /api/v1/events?token=***&types=ride.updated" [accepted]' in line


def test_a_token_inside_a_non_text_argument_is_redacted_too() -> None:
    fmt = log_config("info")["formatters"]["default"]["fmt"]
    line = _emit(
        DefaultFormatter(fmt=fmt, use_colors=False),
        "default",
        "headers %s",
        {"authorization": f"Bearer {SECRET}"},
    )
    assert SECRET not in line and "Bearer ***" in line
