"""rliable's intervals through ``r2wrap.bench.aggregate``: the same seed gives the same interval, whatever
numpy's global generator holds (rliable 1.2.0 resamples with the global ``np.random.choice``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rliable")

from r2wrap.bench.aggregate import aggregates, curve_band, improvement_probabilities, performance_profiles

# five seeds of spread-out rates: every band edge here moves when the resampled runs change
RATES = np.random.RandomState(7).uniform(size=(5, 6)).round(2)
SCORES = {"a": RATES[:, :3], "b": RATES[:, 3:]}

CALLS: dict[str, Callable[[], Any]] = {
    "curve_band": lambda: curve_band(RATES, reps=300),
    "aggregates": lambda: aggregates(SCORES, reps=300),
    "improvement_probabilities": lambda: improvement_probabilities(SCORES, "b", reps=300),
    "performance_profiles": lambda: performance_profiles(SCORES, np.array([0.25, 0.5, 0.75]), reps=300),
}


def _flat(result: Any) -> np.ndarray:
    if isinstance(result, dict):
        return np.concatenate([_flat(result[k]) for k in sorted(result)])
    if isinstance(result, tuple | list):
        return np.concatenate([_flat(r) for r in result])
    return np.ravel(np.asarray(result, dtype=float))


@pytest.mark.parametrize("name", sorted(CALLS))
def test_the_interval_does_not_depend_on_the_global_generator(name: str) -> None:
    call = CALLS[name]
    results = []
    for global_seed in (1, 2, 3):
        np.random.seed(global_seed)
        results.append(_flat(call()))
    for r in results[1:]:
        np.testing.assert_array_equal(r, results[0])


def test_the_global_generator_is_given_back_untouched() -> None:
    np.random.seed(11)
    expected = np.random.uniform(size=4)
    np.random.seed(11)
    curve_band(RATES, reps=50)
    np.testing.assert_array_equal(np.random.uniform(size=4), expected)


def test_another_seed_gives_another_band() -> None:
    # the seed reaches the resampling: the test above would also pass if nothing were random
    assert not np.array_equal(curve_band(RATES, reps=300, seed=0)[1], curve_band(RATES, reps=300, seed=1)[1])


def test_plot_curves_writes_the_same_png_whatever_the_global_generator_and_makes_its_folder(tmp_path: Any) -> None:
    pytest.importorskip("matplotlib")
    from r2wrap.bench.plots import plot_curves
    from r2wrap.bench.results import RunRecord

    records = [
        RunRecord(f"m-seed{s}", "t", "m", s, {}, [{"step": str(i), "success_rate": str(v)} for i, v in enumerate(row)])
        for s, row in enumerate(RATES)
    ]
    pngs = []
    for global_seed in (1, 2):
        np.random.seed(global_seed)
        (path,) = plot_curves(records, tmp_path / f"out{global_seed}" / "nested", reps=300)
        pngs.append(path.read_bytes())
    assert pngs[0][:4] == b"\x89PNG" and pngs[0] == pngs[1]
