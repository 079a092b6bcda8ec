"""Grids of training runs on a local process pool or a Ray cluster, and their aggregate statistics.

``r2wrap bench run GRID.yaml`` expands a grid file (:mod:`r2wrap.bench.grid`) into run folders,
``r2wrap bench report DIR`` turns them into the tidy ``results.csv`` (:mod:`r2wrap.bench.tidy`: one
row per evaluation, with each run's settings and commit), a Table 1 and rliable aggregates, and
``python -m r2wrap.bench.pages`` makes the results pages from the committed tables
(:mod:`r2wrap.bench.goals` judges their goals). Only :mod:`r2wrap.bench.grid`,
:mod:`r2wrap.bench.results` and :mod:`r2wrap.bench.tidy` load without the optional extras.
"""

from __future__ import annotations

from r2wrap.bench.grid import Grid, RunSpec, expand_grid, load_grid
from r2wrap.bench.results import iterations_to_converge, steps_to_threshold, table1

__all__ = ["Grid", "RunSpec", "expand_grid", "iterations_to_converge", "load_grid", "steps_to_threshold", "table1"]
