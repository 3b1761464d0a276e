"""The identity of a sweep point: its *statepoint* (the complete resolved config as a nested
dict, every default filled in, ``vibrobox_version`` left out) and its id, the md5 of the
statepoint's JSON with sorted keys (the rule signac uses for its job ids). Two sweeps that contain
the same config share its directory."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from typing import Any

from vibrobox.config import Config

__all__ = ["point_id", "statepoint"]


def statepoint(cfg: Config) -> dict[str, Any]:
    """The parameters that identify a run: the complete resolved config without
    ``vibrobox_version``."""
    sp = cfg.to_dict()
    sp.pop("vibrobox_version", None)
    return sp


def point_id(sp: Mapping[str, Any]) -> str:
    """md5 of the statepoint's JSON with sorted keys (32 hex digits)."""
    blob = json.dumps(sp, sort_keys=True)
    return hashlib.md5(blob.encode()).hexdigest()
