"""Regenerate the learning results from the tidy tables: ``python -m r2wrap.bench.pages`` for this checkout.

Reads only ``benchmarks/results/table1/results.csv`` and ``benchmarks/results/figure2/results.csv`` and
writes ``benchmarks/results/table1/TABLE1.md``, the generated blocks of ``docs/results/*.md`` and of the
README's at-a-glance table, and the figures in ``docs/results/_images/`` (see :mod:`r2wrap.bench.pages`).

    python benchmarks/table1_report.py              # everything
    python benchmarks/table1_report.py --no-images  # the tables only (seconds, not minutes)
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: Sequence[str] | None = None) -> int:
    from r2wrap.bench.pages import main as pages

    return pages(["--root", str(ROOT), *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    raise SystemExit(main())
