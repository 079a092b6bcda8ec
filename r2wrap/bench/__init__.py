"""Grids of training runs on a local process pool or a Ray cluster, and their aggregate statistics.

``r2wrap bench run GRID.yaml`` expands a grid file (:mod:`r2wrap.bench.grid`) into run folders,
``r2wrap bench report DIR`` turns them into ``results.csv``, a Table 1 and rliable aggregates.
Only :mod:`r2wrap.bench.grid` and :mod:`r2wrap.bench.results` load without the optional extras.
"""

from __future__ import annotations

from r2wrap.bench.grid import Grid, RunSpec, expand_grid, load_grid
from r2wrap.bench.results import iterations_to_converge, steps_to_threshold, table1

__all__ = ["Grid", "RunSpec", "expand_grid", "iterations_to_converge", "load_grid", "steps_to_threshold", "table1"]
