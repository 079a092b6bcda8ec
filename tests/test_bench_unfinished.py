"""Unfinished runs stay out of the aggregate scores (IQM, optimality gap, P(improvement)), and the report says so."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from r2wrap.bench.results import RunRecord, final_scores


def _record(seed: int, final: float, complete: bool, method: str = "a") -> RunRecord:
    curve = [{"step": "0", "success_rate": "0"}, {"step": "1000", "success_rate": str(final)}]
    return RunRecord(f"t1/{method}-seed{seed}", "t1", method, seed, {}, curve, complete)


def test_final_scores_leave_out_unfinished_runs_and_count_them() -> None:
    finals = final_scores([_record(0, 1.0, True), _record(1, 1.0, True), _record(2, 0.0, False)])
    assert finals.scores["a"].tolist() == [[1.0], [1.0]] and finals.seeds == {"a": [0, 1]}
    assert finals.left_out == 1 and finals.unfinished == {"a": ["t1/a-seed2"]}
    # a group with only unfinished runs has no scores, but is still counted
    only = final_scores([_record(0, 1.0, True), _record(0, 0.5, False, method="b")])
    assert list(only.scores) == ["a"] and only.unfinished == {"b": ["t1/b-seed0"]}


def test_iqm_of_finished_runs_only() -> None:
    pytest.importorskip("rliable")
    from r2wrap.bench.aggregate import aggregates

    finals = final_scores([_record(0, 1.0, True), _record(1, 1.0, True), _record(2, 0.0, False)])
    assert aggregates(finals.scores, reps=50)["a"]["iqm"] == pytest.approx(1.0)  # not 0.667


def test_report_leaves_unfinished_runs_out_and_says_how_many(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from r2wrap.bench.report import write_report

    runs = []
    for seed, (final, complete) in enumerate([(1.0, True), (1.0, True), (0.0, False)]):
        name = f"t1/a-seed{seed}"
        (tmp_path / name).mkdir(parents=True)
        with open(tmp_path / name / "curve.csv", "w") as f:
            w = csv.writer(f)
            w.writerow(["step", "success_rate"])
            w.writerows([[0, 0.0], [1000, final]])
        (tmp_path / name / "summary.json").write_text(json.dumps({"complete": complete}))
        runs.append({"name": name, "task": "t1", "method": "a", "seed": seed, "settings": {}})
    (tmp_path / "bench.json").write_text(json.dumps({"name": "g", "swept": [], "runs": runs}))
    printed: list[str] = []
    rep = write_report(tmp_path, reps=50, echo=printed.append)
    assert rep.aggregates["a"]["iqm"] == pytest.approx(1.0)
    assert rep.unfinished == {"a": ["t1/a-seed2"]}
    text = (tmp_path / "aggregate.md").read_text()
    assert "Unfinished runs left out of the aggregate scores: 1 (t1/a-seed2)." in text
    assert "| a | 2 | 1 | 1.000 [" in text
    assert any("Unfinished runs left out of the aggregate scores: 1" in line for line in printed)
    assert "(3)*" in (tmp_path / "table1.md").read_text()  # the table still shows every run, starred


def test_glance_table_stars_a_cell_with_an_unfinished_run() -> None:
    from r2wrap.bench.results import glance_table

    table = glance_table([_record(0, 1.0, True), _record(1, 0.0, False), _record(0, 0.5, True, method="b")])
    assert "| `a` | 0.50 (2)* |" in table and "| `b` | 0.50 (1) |" in table
