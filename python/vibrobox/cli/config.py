"""``vibrobox config``: the resolved config, as ``config.toml`` is written, without running."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from vibrobox.cli.common import EXIT_USAGE, SetOption, fail, overrides
from vibrobox.config import Config
from vibrobox.errors import ConfigError

__all__ = ["config"]


def config(
    config_file: Annotated[
        Path | None,
        typer.Argument(metavar="CONFIG", help="Config file (TOML). Without it: the default "
                                              "config, the paper's bed.", show_default=False),
    ] = None,
    set_: SetOption = None,
) -> None:
    """Print the resolved config: every default filled in and the derived numbers (number of
    disks, lid height, run lengths in seconds, snapshot times) as comments, exactly as a run
    writes it into its config.toml. Nothing runs.

    An invalid config exits 2 with the message naming every key that is wrong.
    """
    try:
        cfg = Config.from_toml(config_file) if config_file is not None else Config.default()
        if set_:
            cfg = cfg.with_overrides(overrides(set_))
        text = cfg.to_toml()
    except ConfigError as exc:
        raise fail(str(exc), EXIT_USAGE) from None
    sys.stdout.write(text if text.endswith("\n") else text + "\n")
