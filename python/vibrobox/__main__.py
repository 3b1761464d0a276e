"""``python -m vibrobox``: the same command line as ``vibrobox``."""

from vibrobox.cli import main

main()
