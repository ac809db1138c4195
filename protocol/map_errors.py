"""Pydantic and YAML errors turned into the readable lines of a ``MapError``.

``validation_problems`` gives one line per problem, ``field.path: reason (got value)``,
with typo hints listing a model's allowed fields and at most a dozen lines
shown; ``yaml_where`` gives the line and column of a YAML syntax error. The root
model is passed in, so this module needs nothing from ``protocol.hospital_map``.
"""

from __future__ import annotations

import json
import re
from typing import Any, get_args

import yaml
from pydantic import BaseModel, ValidationError
from pydantic_core import ErrorDetails

_PATH_PREFIX = re.compile(r"^[A-Za-z_][\w.\[\]]*(\.\.[\w.\[\]]+)?: ")
_MAX_PROBLEM_LINES = 12  # more are counted, not shown


def validation_problems(exc: ValidationError, root: type[BaseModel]) -> str:
    """The problems of ``exc``, one per line indented by two spaces, capped with a count."""
    lines = [line for e in exc.errors() for line in _describe(e, root)]
    shown = lines[:_MAX_PROBLEM_LINES]
    more = len(lines) - len(shown)
    tail = f"\n  ... and {more} more" if more > 0 else ""
    return "  " + "\n  ".join(shown) + tail


def yaml_where(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return f"{at}: {problem}"


def _format_location(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in ("function-after", "function-before") or "[" in str(part):
            continue
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def _describe(err: ErrorDetails, root: type[BaseModel]) -> list[str]:
    """One line per problem: ``field.path: reason (got value)``."""
    loc = tuple(err["loc"])
    where = _format_location(loc)
    msg = str(err["msg"]).removeprefix("Value error, ")
    if err["type"] == "missing" and loc and isinstance(loc[-1], int):
        return [f"{_format_location(loc[:-1])}: too few items (got {_shown(err['input'])})"]
    if err["type"] == "missing":
        return [f"{where}: required field is missing"]
    if err["type"] == "model_type" and err.get("ctx", {}).get("class_name") == "Vertex":
        msg = "a vertex is [x, y] or {x: .., y: .., arc_radius_m: ..}"
    if err["type"] == "extra_forbidden":
        allowed = _allowed_fields(tuple(err["loc"]), root)
        return [f"{where}: unknown field" + (f" (allowed: {allowed})" if allowed else "")]
    value = err.get("input")
    if isinstance(value, dict):  # a model-level rule: its message names the fields itself
        return [_join(where, line) for line in msg.splitlines()]
    return [f"{where}: {msg} (got {_shown(value)})"]


def _shown(value: Any) -> str:
    shown = json.dumps(value, default=str)
    return shown if len(shown) <= 80 else shown[:77] + "..."


def _join(where: str, line: str) -> str:
    if where == "(top level)":
        return line
    return f"{where}.{line}" if _PATH_PREFIX.match(line) else f"{where}: {line}"


def _allowed_fields(loc: tuple[int | str, ...], root: type[BaseModel]) -> str:
    """The field names of the model that holds ``loc``'s last part, for typo hints."""
    model: type[BaseModel] | None = root
    for part in loc[:-1]:
        if isinstance(part, int) or model is None:
            continue
        field = model.model_fields.get(str(part))
        model = _model_in(field.annotation) if field else None
    return ", ".join(model.model_fields) if model else ""


def _model_in(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in get_args(annotation):
        if (found := _model_in(arg)) is not None:
            return found
    return None
