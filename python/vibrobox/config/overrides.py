"""Dotted-key overrides (``system.layers = 3``) applied to the keys a config was given."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

from vibrobox.config.limits import EXCLUSIVE
from vibrobox.config.messages import Tables, config_keys
from vibrobox.errors import ConfigError

__all__ = ["check_dotted", "plain", "set_dotted"]


def plain(value: Any) -> Any:
    """Deep copy with numpy scalars turned into Python numbers (strict validation wants those)."""
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    item = getattr(value, "item", None)
    if callable(item) and type(value).__module__ == "numpy":
        return item()
    return copy.deepcopy(value)


#: The lists of tables of the config (``[[species]]``): an override names an entry by its index,
#: ``species.0.mass``.
LIST_TABLES: frozenset[tuple[str, ...]] = frozenset({("species",)})


def check_dotted(dotted: str, tables: Tables) -> list[str]:
    """Split a dotted override key, checking it names a key or table of the config (an entry
    of a list of tables by its index: ``species.0.mass``)."""
    parts = dotted.split(".")
    if not dotted or any(not part for part in parts):
        message = f"override key '{dotted}' is not a dotted key like 'system.layers'"
        raise ConfigError(message, [(dotted, message)])
    for depth in range(len(parts)):
        table = tuple(p for p in parts[:depth] if not p.isdigit())
        if table in LIST_TABLES and not (depth and parts[depth - 1].isdigit()):
            if not parts[depth].isdigit():
                message = (f"unknown key '{'.'.join(parts[: depth + 1])}' ({'.'.join(table)} "
                           f"is a list of tables: give an entry's index, e.g. "
                           f"{'.'.join(table)}.0.{parts[depth]})")
                raise ConfigError(message, [(dotted, message)])
            continue
        if table not in tables:
            parent = ".".join(table)
            message = f"unknown key '{dotted}' ({parent} is a value, not a table)"
            raise ConfigError(message, [(dotted, message)])
        fields = config_keys(tables[table])
        if parts[depth] not in fields:
            message = (f"unknown key '{'.'.join(parts[: depth + 1])}' "
                       f"(allowed: {', '.join(fields)})")
            raise ConfigError(message, [(dotted, message)])
    return parts


def set_dotted(data: dict[str, Any], dotted: str, value: Any, tables: Tables) -> None:
    """Set ``dotted`` in the nested ``data``; setting one key of an exclusive pair drops the
    other."""
    parts = check_dotted(dotted, tables)
    node: Any = data
    for depth, part in enumerate(parts[:-1]):
        if isinstance(node, list):  # an entry of a list of tables, by its index
            where = ".".join(parts[:depth])
            if int(part) >= len(node):
                message = (f"{where}.{part}: {where} has {len(node)} entries (indices 0 to "
                           f"{len(node) - 1})")
                raise ConfigError(message, [(dotted, message)])
            node = node[int(part)]
            continue
        child = node.get(part)
        if isinstance(child, list) and parts[depth + 1].isdigit():
            node = child
            continue
        if not isinstance(child, dict):
            # The key names a table that an earlier override made a plain value.
            if part in node:
                where = ".".join(parts[:depth + 1])
                message = (f"{where} = {child!r}: is a table of the config; cannot also set "
                           f"{dotted}")
                raise ConfigError(message, [(where, message)])
            child = node[part] = {}
        node = child
    leaf = parts[-1]
    section = ".".join(parts[:-1])
    for table, first, second in EXCLUSIVE:
        if section == table and leaf in (first, second):
            node.pop(second if leaf == first else first, None)
    node[leaf] = value
