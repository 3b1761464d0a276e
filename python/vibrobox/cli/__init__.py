"""The ``vibrobox`` command line.

``vibrobox run [CONFIG.toml] --out DIR [--set section.key=value ...]`` runs one simulation and
writes its results into DIR; ``vibrobox config [CONFIG.toml] [--set ...]`` prints the resolved
config; ``vibrobox sweep SWEEP.toml --out DIR`` runs a parameter sweep on
dask.distributed; ``vibrobox reproduce TARGET --out DIR`` reproduces a figure or study of
McNamara & Falcon (2005); ``vibrobox bench`` times the engine. Exit codes: 0 success, 1 engine
failure (for a sweep: some point failed), 2 invalid config or command line (or an output
directory that would be overwritten), 130 interrupted by Ctrl-C (partial results are still
written).
"""


from vibrobox.cli.app import app, main
from vibrobox.cli.common import parse_set

__all__ = ["app", "main", "parse_set"]
