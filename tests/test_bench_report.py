"""``bench report`` on hand-made curves: Table 1 cells, iterations to converge, IQM and friends by hand."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from r2wrap.bench.results import iterations_to_converge, steps_to_threshold
from r2wrap.errors import InvalidParameterError

pytest.importorskip("matplotlib")

STEPS = [0, 1000, 2000, 3000, 4000]
# (method, task, seed) -> success rates at STEPS; the comments give iterations to converge by hand
CURVES = {
    ("a", "t1", 0): [0, 1, 1, 1, 1],  # running means 0 .5 .667 1 1: within .05 of 1 from 3000
    ("a", "t1", 1): [0, 0, 1, 1, 1],  # 0 0 .333 .667 1: 4000
    ("a", "t2", 0): [0, 0.2, 0.4, 0.6, 0.8],  # 0 .1 .2 .4 .6: 4000
    ("a", "t2", 1): [0.6] * 5,  # flat: 0
    ("b", "t1", 0): [0] * 5,  # 0
    ("b", "t1", 1): [0, 0, 0, 0, 0.3],  # 0 0 0 0 .1: 4000
    ("b", "t2", 0): [0, 0.1, 0.2, 0.3, 0.4],  # 0 .05 .1 .2 .3: 4000
    ("b", "t2", 1): [0.5] * 5,  # 0
}


def _write_run(folder: Path, rates: list[float], complete: bool = True) -> None:
    folder.mkdir(parents=True)
    with open(folder / "curve.csv", "w") as f:
        w = csv.writer(f)
        w.writerow(["step", "success_rate", "successes", "episodes"])
        for s, r in zip(STEPS, rates, strict=True):
            w.writerow([s, r, round(r * 10), 10])
    (folder / "summary.json").write_text(json.dumps({"complete": complete}))


def _grid_folder(root: Path, curves: dict[tuple[Any, ...], list[float]], swept: list[str] | None = None) -> Path:
    runs = []
    for key, rates in curves.items():
        method, task, seed, *settings = key
        extra = dict(settings[0]) if settings else {}
        name = f"{task}/{method}{''.join(f'-{k}{v}' for k, v in extra.items())}-seed{seed}"
        _write_run(root / name, rates)
        runs.append({"name": name, "task": task, "method": method, "seed": seed, "settings": extra})
    (root / "bench.json").write_text(json.dumps({"name": "hand", "swept": swept or [], "runs": runs}))
    return root


def test_iterations_to_converge_by_hand() -> None:
    for (_m, _t, _s), rates in CURVES.items():
        assert iterations_to_converge(STEPS, rates) in (0, 3000, 4000)
    assert iterations_to_converge(STEPS, CURVES[("a", "t1", 0)]) == 3000
    assert iterations_to_converge(STEPS, CURVES[("a", "t2", 1)]) == 0
    # the 3-evaluation mean must stay within .05 of where it ends: means 1 1 .9 .9 .9 end at .9
    assert iterations_to_converge(STEPS, [1, 1, 0.7, 1, 1]) == 2000
    assert iterations_to_converge(STEPS, [1, 1, 0.9, 1, 1]) == 0  # means 1 1 .967 .967 .967
    assert iterations_to_converge(STEPS, [1, 1, 0.9, 1, 1], window=1, tol=0.0) == 3000
    with pytest.raises(InvalidParameterError, match="`window` should be an integer >= 1"):
        iterations_to_converge(STEPS, [0] * 5, window=0)
    with pytest.raises(InvalidParameterError, match="`tol` should be a finite number >= 0"):
        iterations_to_converge(STEPS, [0] * 5, tol=-1)


def test_iterations_to_converge_matches_a_slow_loop(rng: np.random.Generator) -> None:
    def slow(steps: list[int], rates: list[float]) -> int:
        means = [np.mean(rates[max(0, i - 2) : i + 1]) for i in range(len(rates))]
        for i in range(len(rates)):
            if all(abs(means[j] - means[-1]) <= 0.05 + 1e-12 for j in range(i, len(rates))):
                return steps[i]
        raise AssertionError("unreachable")

    for _ in range(200):
        n = int(rng.integers(1, 12))
        rates = list(np.round(rng.random(n), 1))
        steps = [1000 * i for i in range(n)]
        assert iterations_to_converge(steps, rates) == slow(steps, rates)


def test_steps_to_threshold() -> None:
    assert steps_to_threshold(STEPS, CURVES[("a", "t2", 0)], 0.5) == 3000
    assert steps_to_threshold(STEPS, CURVES[("a", "t2", 0)], 0.9) is None
    assert steps_to_threshold(STEPS, [0, 0.9, 0.2, 1, 1], 0.9) == 1000  # the first time, not the last


def test_report_table_results_and_rliable_aggregates_by_hand(tmp_path: Path) -> None:
    from r2wrap.bench.report import write_report

    root = _grid_folder(tmp_path / "grid", CURVES)
    rep = write_report(root, reps=100, echo=lambda _m: None)
    table = (root / "table1.md").read_text()
    # final: mean ± population std over the 2 seeds; iterations: the same of the hand values above
    assert "| method | t1 | t2 |" in table
    assert "| a | 1.00 ± 0.00 / 3500 ± 500 (2) | 0.70 ± 0.10 / 2000 ± 2000 (2) |" in table
    assert "| b | 0.15 ± 0.15 / 2000 ± 2000 (2) | 0.45 ± 0.05 / 2000 ± 2000 (2) |" in table
    with open(root / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 8 * 5 and rows[0]["run"] == "t1/a-seed0" and rows[0]["complete"] == "1"
    # scores (seeds × tasks): a = [[1, .8], [1, .6]], b = [[0, .4], [.3, .5]]
    # IQM: the middle half of the 4 scores (a: .8, 1 -> .9; b: .3, .4 -> .35); optimality gap: mean(1 - x)
    assert rep.aggregates["a"]["iqm"] == pytest.approx(0.9)
    assert rep.aggregates["b"]["iqm"] == pytest.approx(0.35)
    assert rep.aggregates["a"]["optimality_gap"] == pytest.approx(0.15)
    assert rep.aggregates["b"]["optimality_gap"] == pytest.approx(0.7)
    a = rep.aggregates["a"]
    assert a["iqm_low"] <= a["iqm"] <= a["iqm_high"] and a["iqm_high"] <= 1.0
    # P(b > a) over the first group, a: every b run is below every a run on both tasks
    assert rep.improvement == {"b": (0.0, 0.0, 0.0)}
    for name in ("aggregate.md", "aggregate.png", "profiles.png", "curves-t1.png", "curves-t2.png"):
        assert (root / name).is_file(), name
    assert (root / "curves-t1.png").read_bytes()[:4] == b"\x89PNG"
    assert "| b | 2 | 0 | 0.350 [" in (root / "aggregate.md").read_text()

    from r2wrap.bench.aggregate import improvement_probabilities
    from r2wrap.bench.results import collect_runs, final_scores

    finals = final_scores(collect_runs(root)[0])
    scores, tasks = finals.scores, finals.tasks
    assert tasks == ["t1", "t2"] and scores["a"].tolist() == [[1, 0.8], [1, 0.6]]
    assert improvement_probabilities(scores, "b", reps=50)["a"][0] == pytest.approx(1.0)
    with pytest.raises(InvalidParameterError, match=r"`--baseline` should be one of \['a', 'b'\]. Received 'c'"):
        write_report(root, baseline="c", reps=50, echo=lambda _m: None)


def test_report_on_a_folder_without_runs_is_refused(tmp_path: Path) -> None:
    from r2wrap.bench.report import write_report

    with pytest.raises(InvalidParameterError, match="holds no run folder with a curve.csv"):
        write_report(tmp_path, echo=lambda _m: None)
    with pytest.raises(InvalidParameterError, match="is not a folder"):
        write_report(tmp_path / "missing", echo=lambda _m: None)


def test_figure2_points_by_hand(tmp_path: Path) -> None:
    from r2wrap.bench.report import write_report

    curves: dict[tuple[Any, ...], list[float]] = {}
    for h, rates in ((1, [0, 0.2, 0.5, 0.9, 1]), (5, [0, 0.6, 0.9, 1, 1])):
        for seed in (0, 1):
            curves[("r2", "bp", seed, (("horizon", h), ("bonus_scale", 1)))] = rates
    curves[("r2", "bp", 0, (("horizon", 5), ("bonus_scale", 0.5)))] = [0, 0.1, 0.2, 0.5, 0.6]
    curves[("r2", "bp", 1, (("horizon", 5), ("bonus_scale", 0.5)))] = [0, 0, 0, 0, 0.4]
    curves[("r2", "bp", 0, (("horizon", 10), ("bonus_scale", 1)))] = [0, 0, 0, 0, 0]
    root = _grid_folder(tmp_path / "f2", curves, swept=["horizon", "bonus_scale"])
    # a run still going (L = 10) is left out: whether it reaches the threshold is not known yet
    (root / "bp/r2-horizon10-bonus_scale1-seed0/summary.json").write_text('{"complete": false}')
    rep = write_report(root, figure2=True, reps=50, echo=lambda _m: None)
    assert {r["value"] for r in rep.figure2 if r["panel"] == "horizon"} == {1, 5}
    got = {(r["panel"], r["value"], r["threshold"]): (r["mean"], r["reached"]) for r in rep.figure2}
    assert got[("horizon", 1, 0.5)] == (2000, 2) and got[("horizon", 5, 0.9)] == (2000, 2)
    # one seed never reaches .5 within 4000 steps: counted at the budget, 1 of 2 reached
    assert got[("bonus_scale", 0.5, 0.5)] == ((3000 + 4000) / 2, 1)
    assert got[("bonus_scale", 1, 0.9)] == (2000, 2)
    assert (root / "figure2.png").read_bytes()[:4] == b"\x89PNG"
    assert (root / "figure2.csv").read_text().startswith("panel,value,threshold,mean,std,reached,seeds,budget\n")


def test_report_reads_any_folder_of_run_folders(tmp_path: Path) -> None:
    """Without bench.json (an `r2wrap compare` folder): runs found by their config.yaml; through the CLI."""
    for method, seed, folder_name in (
        ("sac", 0, "sac-seed0"),
        ("r2", 0, "r2-seed0"),
        ("sac", 0, "sac-fixedgoal-seed0"),
    ):
        folder = tmp_path / folder_name
        _write_run(folder, CURVES[("a", "t1", 0)] if method == "r2" else [0] * 5)
        (folder / "config.yaml").write_text(f"options:\n  task: t1\n  method: {method}\n  seed: {seed}\n")
    from r2wrap.cli.main import main

    assert main(["bench", "report", str(tmp_path), "--reps", "50", "--baseline", "sac"]) == 0
    table = (tmp_path / "table1.md").read_text()
    assert "| sac | 0.00 ± 0.00 / 0 ± 0 (1) |" in table and "| r2 | 1.00 ± 0.00 / 3000 ± 0 (1) |" in table
    assert "| sac-fixedgoal | 0.00 ± 0.00 / 0 ± 0 (1) |" in table  # a labelled recipe keeps its own row
    assert "P(better than sac)" in (tmp_path / "aggregate.md").read_text()


def test_report_merges_a_grid_into_a_results_table_kept_elsewhere(tmp_path: Path) -> None:
    from r2wrap.bench.tidy import read_results_csv
    from r2wrap.cli.main import main

    table = tmp_path / "kept.csv"
    first = _grid_folder(tmp_path / "g1", {k: v for k, v in CURVES.items() if k[1] == "t1"})
    second = _grid_folder(tmp_path / "g2", {("c", "t3", 0): [0, 0, 0, 1, 1]})
    assert main(["bench", "report", str(first), "--reps", "20", "--csv", str(table)]) == 0
    assert main(["bench", "report", str(second), "--reps", "20", "--csv", str(table), "--merge"]) == 0
    assert sorted(r.name for r in read_results_csv(table)) == sorted(
        [f"t1/{m}-seed{s}" for m in "ab" for s in (0, 1)] + ["t3/c-seed0"]
    )
    assert main(["bench", "report", str(second), "--reps", "20", "--csv", str(table)]) == 0  # no --merge: replaced
    assert [r.name for r in read_results_csv(table)] == ["t3/c-seed0"]
    assert main(["bench", "report", str(second), "--merge"]) == 2  # --merge needs --csv
