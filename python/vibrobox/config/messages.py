"""Turning every problem of a config into a :class:`~vibrobox.errors.ConfigError` whose message
names the dotted key, the value given and what is allowed (a raw pydantic error never
escapes)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel, ValidationError

from vibrobox.errors import ConfigError

__all__ = ["allowed_text", "config_error", "fmt_num", "fmt_value", "missing", "problem"]

#: The model of each table of the config, by its dotted path.
Tables = Mapping[tuple[str, ...], type[BaseModel]]


def fmt_num(x: float) -> str:
    """Shortest readable form of a number for messages (``0.002``, ``1e-05``, ``200``)."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    return f"{x:.6g}"


def allowed_text(gt: float | None = None, ge: float | None = None, lt: float | None = None,
             le: float | None = None) -> str:
    lo = "(" + fmt_num(gt) if gt is not None else ("[" + fmt_num(ge) if ge is not None else None)
    hi = fmt_num(lt) + ")" if lt is not None else (fmt_num(le) + "]" if le is not None else None)
    if lo and hi:
        return f"in {lo}, {hi}"
    if gt is not None:
        return f"> {fmt_num(gt)}"
    if ge is not None:
        return f">= {fmt_num(ge)}"
    if lt is not None:
        return f"< {fmt_num(lt)}"
    if le is not None:
        return f"<= {fmt_num(le)}"
    return ""


def fmt_value(value: Any) -> str:
    """A value as it would be written in TOML (strings quoted, tables summarised)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {fmt_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(fmt_value(v) for v in value) + "]"
    return repr(value)


def config_keys(model: Any) -> dict[str, Any]:
    """A table's keys as a user writes them (a field's alias where it has one: ``from`` for
    ``from_``), each with its pydantic field."""
    return {(f.alias or name): f for name, f in model.model_fields.items()}


def table_of(loc: tuple[str, ...], tables: Tables) -> Any:
    """The model of the table a key's location is in (list indices dropped: ``species.0`` is
    a ``[[species]]`` table), or None."""
    return tables.get(tuple(part for part in loc if not part.isdigit()))


def field_allowed(loc: tuple[str, ...], tables: Tables) -> str:
    model = table_of(loc[:-1], tables)
    if model is None or loc[-1] not in config_keys(model):
        return ""
    extra = config_keys(model)[loc[-1]].json_schema_extra
    return str(extra.get("allowed", "")) if isinstance(extra, dict) else ""


def field_is_int(loc: tuple[str, ...], tables: Tables) -> bool:
    model = table_of(loc[:-1], tables)
    if model is None or loc[-1] not in config_keys(model):
        return False
    annotation = config_keys(model)[loc[-1]].annotation
    return annotation is int or annotation == (int | None)


TYPE_WORDS = {
    "int_type": "an integer", "int_from_float": "an integer", "int_parsing": "an integer",
    "float_type": "a number", "float_parsing": "a number", "string_type": "a string",
    "bool_type": "true or false", "finite_number": "a finite number",
}
RANGE_ERRORS = {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}


def config_error(exc: ValidationError, tables: Tables) -> ConfigError:
    """One ConfigError listing every problem pydantic found (``tables``: the config's models by
    dotted path, for the allowed keys and ranges)."""
    problems: list[tuple[str, str]] = []
    for err in exc.errors():
        loc = tuple(str(part) for part in err["loc"])
        key = ".".join(loc)
        kind = err["type"]
        value = err.get("input")
        ctx = err.get("ctx") or {}
        if kind == "value_error" and isinstance(ctx.get("error"), ConfigError):
            problems.extend(ctx["error"].problems)
            continue
        if kind == "extra_forbidden":
            model = table_of(loc[:-1], tables)
            allowed = ", ".join(config_keys(model)) if model is not None else ""
            message = f"unknown key '{key}' (allowed: {allowed})"
        elif kind in ("model_type", "model_attributes_type", "dict_type"):
            message = f"{key} = {fmt_value(value)}: must be a table"
        elif kind == "literal_error":
            message = f"{key} = {fmt_value(value)}: must be one of {ctx.get('expected', '?')}"
        elif kind in TYPE_WORDS:
            allowed = field_allowed(loc, tables)
            message = (f"{key} = {fmt_value(value)}: must be {TYPE_WORDS[kind]}"
                       + (f" {allowed}" if allowed else ""))
        elif kind in RANGE_ERRORS:
            allowed = field_allowed(loc, tables) or err["msg"]
            if field_is_int(loc, tables):
                allowed = f"an integer {allowed}"
            message = f"{key} = {fmt_value(value)}: must be {allowed}"
        elif kind == "missing":
            message = f"{key} is required"
        else:
            message = f"{key} = {fmt_value(value)}: {err['msg']}" if key else err["msg"]
        problems.append((key, message))
    return ConfigError("\n".join(m for _, m in problems), problems)


def problem(key: str, value: Any, what: str) -> ConfigError:
    """``key = value: what``."""
    message = f"{key} = {fmt_value(value)}: {what}"
    return ConfigError(message, [(key, message)])


def missing(key: str, what: str) -> ConfigError:
    """``key is required: what``."""
    message = f"{key} is required: {what}"
    return ConfigError(message, [(key, message)])
