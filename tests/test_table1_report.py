"""benchmarks/table1_report.py's stability column: issue 12's "no drop > .10 after first reaching .90"."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _report() -> Any:
    spec = importlib.util.spec_from_file_location("table1_report", ROOT / "benchmarks" / "table1_report.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize(
    ("rates", "expected"),
    [
        ([0.0, 0.42, 1.0, 1.0, 0.34, 0.26, 0.52], (2, 0.66)),  # stir2-ln seed 1's dip
        ([0.0, 0.9, 0.85, 0.95], (1, 0.05)),  # within the goal
        ([0.0, 0.88, 0.12, 0.96, 0.9], (3, 0.06)),  # a drop before .90 is not counted
        ([0.0, 0.95, 1.0], (1, 0.0)),
    ],
)
def test_first_step_at_90_and_largest_drop_after(rates: list[float], expected: tuple[int, float]) -> None:
    at, drop = _report().stability(list(range(len(rates))), rates)
    assert (at, drop) == (expected[0], pytest.approx(expected[1]))


def test_never_reaching_90() -> None:
    at, drop = _report().stability([0, 2500], [0.0, 0.89])
    assert at is None and math.isnan(drop)
