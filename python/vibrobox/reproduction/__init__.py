"""The reproduction of McNamara & Falcon, PRE 71, 031302 (2005): ``vibrobox reproduce``.

- :mod:`~vibrobox.reproduction.studies`: the sweeps of every target, at the full or quick scale;
- :mod:`~vibrobox.reproduction.runner`: :func:`reproduce` runs them into one shared points
  folder and hands each target's tables to its module;
- one module per target (:mod:`~vibrobox.reproduction.fig1` … ``fig4``, ``convergence``,
  ``tc``, ``gap``, ``rough``, ``width``, ``gamma``), each with ``tables(ctx)`` (the derived
  tables), ``claims(ctx, derived)`` (the paper's claims with a verdict) and ``draw(ctx,
  derived)`` (the figures). The tables and claims need no matplotlib: it is imported by the
  drawing functions only (through :mod:`~vibrobox.reproduction.plotting`).
"""

from vibrobox.reproduction.runner import TARGET_NAMES, TARGETS, machine_description, reproduce

__all__ = ["TARGETS", "TARGET_NAMES", "machine_description", "reproduce"]
