"""The results pages from the tidy results table: the stability measure, the at-a-glance and every-run
tables (r2wrap.bench.results), the goal checks (r2wrap.bench.goals), and the generated files
(r2wrap.bench.pages: TABLE1.md, docs/results/*.md, the README's glance table) against the committed ones."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from r2wrap.bench import goals, pages
from r2wrap.bench.paper import PAPER_TABLE1, paper_cell
from r2wrap.bench.results import RunRecord, glance_table, run_label, run_table, stability

ROOT = Path(__file__).resolve().parents[1]


def _rec(
    task: str, method: str, seed: int, rates: list[float], variant: str | None = None, complete: bool = True
) -> RunRecord:
    curve = [{"step": str(2500 * i), "success_rate": str(r)} for i, r in enumerate(rates)]
    row = f"{method}-{variant}" if variant else ""
    return RunRecord(f"{method}-{seed}", task, method, seed, {}, curve, complete, row=row)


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
    at, drop = stability(list(range(len(rates))), rates)
    assert (at, drop) == (expected[0], pytest.approx(expected[1]))


def test_never_reaching_90() -> None:
    at, drop = stability([0, 2500], [0.0, 0.89])
    assert at is None and math.isnan(drop)


def test_a_tagged_recipe_keeps_its_own_row_and_gets_no_paper_cell() -> None:
    recs = [
        _rec("metaworld/reach-v3", "r2", 0, [0.0, 0.4]),
        _rec("metaworld/reach-v3", "r2", 1, [0.0, 0.2]),
        _rec("metaworld/reach-v3", "r2", 0, [0.0, 1.0], variant="b5"),
    ]
    assert [run_label(r) for r in recs] == ["r2", "r2", "r2-b5"]
    rows = run_table(recs, order=("r2",)).splitlines()[2:]
    assert len(rows) == 2
    cells = [c.strip() for c in rows[0].split("|")[1:-1]]
    assert cells[1] == "`r2`" and cells[2].startswith("0.30 ± 0.10 /") and "(n=2)" in cells[2]
    assert cells[4] == "–"  # no training success recorded in these curves
    assert cells[5] == "0.90 / 25k" and cells[6] == "0.40, 0.20" and cells[7] == "never, never"
    tagged = [c.strip() for c in rows[1].split("|")[1:-1]]
    assert tagged[1] == "`r2-b5`" and tagged[5] == "–" and tagged[7] == "2.5k / 0.00"


def test_training_success_column_takes_train_success_then_zeta() -> None:
    recs = [_rec("metaworld/reach-v3", "r2", s, [0.0, 0.5]) for s in range(3)]
    recs[0].curve[-1]["train_success"] = "0.6"
    recs[1].curve[-1]["zeta"] = "0.2"  # older runs: R²'s ζ only
    cells = [c.strip() for c in run_table(recs).splitlines()[2].split("|")[1:-1]]
    assert cells[4] == "0.40 (2)"  # the mean over the 2 seeds that have it


def test_rows_follow_the_given_task_and_method_order() -> None:
    recs = [
        _rec("pybullet/reach-target-v0", "stir2", 0, [0.0, 1.0]),
        _rec("metaworld/reach-v3", "stir2", 0, [0.0, 0.5]),
        _rec("metaworld/reach-v3", "bconly", 0, [0.0, 0.9]),
    ]
    rows = run_table(recs, order=("bconly", "stir2"), tasks=("metaworld/reach-v3", "pybullet/reach-target-v0"))
    firsts = [[c.strip() for c in line.split("|")[1:3]] for line in rows.splitlines()[2:]]
    assert firsts == [
        ["metaworld/reach-v3", "`bconly`"],
        ["metaworld/reach-v3", "`stir2`"],
        ["pybullet/reach-target-v0", "`stir2`"],
    ]


def test_glance_leaves_out_tagged_recipes_and_counts_seeds() -> None:
    recs = [
        _rec("metaworld/reach-v3", "r2", 0, [0.0, 0.4]),
        _rec("metaworld/reach-v3", "r2", 1, [0.0, 0.2]),
        _rec("metaworld/reach-v3", "r2", 0, [0.0, 1.0], variant="b5"),
        _rec("pybullet/flip-switch-v0", "sac", 0, [0.0, 0.0]),
    ]
    lines = glance_table(recs, order=("sac", "r2")).splitlines()
    assert lines[0] == "| method | metaworld/reach-v3 (2.5k) | pybullet/flip-switch-v0 (2.5k) |"
    assert lines[2:] == ["| `sac` | – | 0.00 (1) |", "| `r2` | 0.30 (2) | – |"]


def test_paper_cells() -> None:
    assert set(PAPER_TABLE1) == set(pages.TASKS)
    assert paper_cell("metaworld/button-press-v3", "bc") == "1.00 / 5k"
    assert paper_cell("metaworld/button-press-v3", "bconly") == "–"


def test_generated_blocks_are_filled_and_the_prose_kept() -> None:
    text = "intro\n<!-- BEGIN results:glance -->\nold\ntable\n<!-- END results:glance -->\nprose\n"
    out = pages.fill(text, {"glance": "| new |"})
    assert out == "intro\n<!-- BEGIN results:glance -->\n| new |\n<!-- END results:glance -->\nprose\n"
    assert pages.fill(out, {"other": "x"}) == out  # a block it has no text for is left alone
    readme = "<!-- BEGIN table1_report:glance -->\n<!-- END table1_report:glance -->"
    assert pages.fill(readme, {"glance": "t"}, "table1_report").count("\nt\n") == 1


def _committed_root(tmp_path: Path) -> Path:
    """A copy of the files the pages are made from and into: the two tidy tables, the pages, TABLE1.md, README."""
    for rel in (pages.TABLE1_CSV, pages.FIGURE2_CSV, pages.TABLE1_MD, pages.README):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / rel, tmp_path / rel)
    shutil.copytree(ROOT / pages.PAGES, tmp_path / pages.PAGES, ignore=shutil.ignore_patterns("*.png"))
    return tmp_path


def test_committed_pages_are_what_the_tidy_tables_make(tmp_path: Path) -> None:
    """The docs cannot drift from the data: regenerate every page from results.csv and compare."""
    root = _committed_root(tmp_path)
    written = pages.generate(root, images=False, echo=lambda _m: None)
    assert {p.relative_to(root).as_posix() for p in written} >= {
        "benchmarks/results/table1/TABLE1.md",
        "docs/results/table1.md",
        "docs/results/few-demo.md",
        "docs/results/figure2.md",
        "README.md",
    }
    for path, text in written.items():
        rel = path.relative_to(root)
        assert text == (ROOT / rel).read_text(), f"{rel} is stale: run `python -m r2wrap.bench.pages` and commit it"


def test_every_generated_block_of_the_pages_is_known_and_every_figure_exists() -> None:
    from r2wrap.bench.tidy import read_results_csv

    known = pages.page_blocks(read_results_csv(ROOT / pages.TABLE1_CSV), read_results_csv(ROOT / pages.FIGURE2_CSV))
    for page in sorted((ROOT / pages.PAGES).glob("*.md")):
        text = page.read_text()
        unknown = [n for n in pages.block_names(text) if n not in known]
        assert not unknown, f"{page.name}: blocks {unknown} have no generator"
        for image in re.findall(r"!\[[^]]*\]\(([^)]+\.png)\)", text):
            assert (page.parent / image).is_file(), f"{page.name}: {image} is missing"
    assert "table1-every" in known and "few-demo-goal" in known and "figure2-table" in known


def test_the_script_prints_help_and_runs_nothing() -> None:
    out = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "table1_report.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0 and out.stdout.startswith("usage:") and "--no-images" in out.stdout
    assert "written" not in out.stdout and "unchanged" not in out.stdout


def test_few_demo_plots_one_per_demo_count_with_a_colour_per_method(tmp_path: Path) -> None:
    task = "metaworld/coffee-push-v3"
    recs = [
        _rec(task, "stir2", 0, [0.0, 0.3], variant="3demos"),
        _rec(task, "stir2", 0, [0.0, 0.2], variant="rel-3demos"),
        _rec(task, "bconly", 0, [0.0, 0.6], variant="rel-3demos"),
        _rec(task, "bconly", 0, [0.0, 0.8], variant="10demos"),
        _rec("metaworld/reach-v3", "r2", 0, [0.0, 0.1]),
    ]
    names = sorted(p.name for p in pages.plots(recs, tmp_path, reps=20))
    assert [n for n in names if "coffee" in n] == [
        "metaworld-coffee-push-v3-10demos.png",
        "metaworld-coffee-push-v3-3demos.png",
    ]
    assert "metaworld-reach-v3.png" in names  # a main task keeps its one figure
    styles = [pages.few_demo_style(run_label(r)) for r in recs[:3]]
    assert styles[0]["color"] == styles[1]["color"] != styles[2]["color"]
    assert (styles[0]["ls"], styles[1]["ls"]) == ("--", "-")


def test_line_colors_do_not_repeat_up_to_20_rows() -> None:
    from r2wrap.bench.plots import line_colors

    assert len(set(line_colors(11))) == 11 and len(set(line_colors(20))) == 20


def _goal(recs: list[RunRecord], min_seeds: int = goals.GOAL_SEEDS) -> str:
    return goals.few_demo_goal(recs, pages.FEW_DEMO_TASKS, 3, pages.few_demo_row(3), min_seeds=min_seeds)


def test_few_demo_goal_takes_each_familys_best_row_by_seed_mean_and_judges_it() -> None:
    task, other = "metaworld/assembly-v3", "metaworld/stick-pull-v3"
    recs = [
        _rec(task, "bconly", 0, [0.0, 0.5], variant="3demos"),
        _rec(task, "bconly", 0, [0.0, 0.7], variant="rel-3demos"),
        _rec(task, "bconly", 1, [0.0, 0.5], variant="rel-3demos"),  # rel: mean .60, the best BC row
        _rec(task, "rlpd", 0, [0.0, 0.1], variant="rel-3demos"),
        _rec(task, "stir2", 0, [0.0, 0.9], variant="rel-3demos"),
        _rec(task, "stir2", 1, [0.0, 0.7], variant="rel-3demos"),  # .80 = BC + .20: met, at the edge
        _rec(task, "stir2", 0, [0.0, 1.0], variant="rel-3demos-100k"),  # another budget: left out
        _rec(task, "r2", 0, [0.0, 1.0], variant="rel-10demos"),  # another demo count: left out
        _rec(other, "bconly", 0, [0.0, 0.8], variant="3demos"),
        _rec(other, "stir2", 0, [0.0, 0.9], variant="rel-3demos"),  # no rlpd row on this task
    ]
    lines = _goal(recs, min_seeds=1).splitlines()
    assert lines[2] == (
        f"| {task} | .60 `bconly-rel` [.70 .50] | .10 `rlpd-rel` [.10] | .80 `stir2-rel` [.90 .70] | met |"
    )
    assert lines[3].endswith("| – | .90 `stir2-rel` [.90] | not measured |")
    recs[5] = _rec(task, "stir2", 1, [0.0, 0.6], variant="rel-3demos")  # .75 < .80
    assert _goal(recs, min_seeds=1).splitlines()[2].endswith("[.90 .60] | not met |")
    recs[3] = _rec(task, "rlpd", 0, [0.0, 0.95], variant="rel-3demos")  # beats BC + .20 but not rlpd
    recs[5] = _rec(task, "stir2", 1, [0.0, 0.9], variant="rel-3demos")
    assert _goal(recs, min_seeds=1).splitlines()[2].endswith("| not met |")
    recs[1] = _rec(task, "bconly", 0, [0.0, 1.0], variant="rel-3demos")
    recs[2] = _rec(task, "bconly", 1, [0.0, 0.9], variant="rel-3demos")  # .95: no rate reaches 1.15
    out_of_reach = "| not met: out of reach, BC alone + .20 > 1 |"
    assert _goal(recs, min_seeds=1).splitlines()[2].endswith(out_of_reach)
    recs[2] = _rec(task, "bconly", 1, [0.0, 0.6], variant="rel-3demos")  # .80 + .20 = 1: still reachable
    assert _goal(recs, min_seeds=1).splitlines()[2].endswith("| not met |")


def test_few_demo_goal_counts_only_rows_with_three_seeds() -> None:
    task = "metaworld/assembly-v3"
    recs = [_rec(task, "bconly", s, [0.0, 0.3], variant="rel-3demos") for s in range(3)]
    recs += [_rec(task, "rlpd", s, [0.0, 0.1], variant="rel-3demos") for s in range(3)]
    recs += [_rec(task, "stir2", s, [0.0, 0.4], variant="rel-3demos") for s in range(3)]  # .40 < .50
    recs += [_rec(task, "r2", 0, [0.0, 0.9], variant="rel-cql1-3demos")]  # one seed: a probe, not a verdict
    line = _goal(recs).splitlines()[2]
    assert line.endswith("| .40 `stir2-rel` [.40 .40 .40] | not met |")
    assert _goal(recs, min_seeds=1).splitlines()[2].endswith("[.90] | met |")
    # a family with no 3-seed row: not measured; BC alone at .90 with 3 seeds: out of reach whatever the rest
    two = [r for r in recs if r.method != "rlpd"] + [
        _rec(task, "rlpd", s, [0.0, 0.1], variant="rel-3demos") for s in (0, 1)
    ]
    assert _goal(two).splitlines()[2].endswith("| – | .40 `stir2-rel` [.40 .40 .40] | not measured on 3 seeds |")
    high = [_rec(task, "bconly", s, [0.0, 0.9], variant="rel-3demos") for s in range(3)] + two[3:]
    assert _goal(high).splitlines()[2].endswith("| not met: out of reach, BC alone + .20 > 1 |")


def test_few_demo_goal_leaves_unfinished_runs_out() -> None:
    task = "metaworld/assembly-v3"
    recs = [_rec(task, "bconly", s, [0.0, 0.3], variant="rel-3demos") for s in range(3)]
    recs += [_rec(task, "rlpd", s, [0.0, 0.1], variant="rel-3demos") for s in range(3)]
    recs += [_rec(task, "stir2", s, [0.0, 0.6], variant="rel-3demos") for s in range(3)]
    recs += [_rec(task, "r2", s, [0.0, 0.9], variant="rel-ln-3demos", complete=s < 2) for s in range(3)]
    line = _goal(recs).splitlines()[2]
    # r2-rel-ln has 2 finished seeds: not a row of the goal; its unfinished seed's .90 is not a final score
    assert line.endswith("| .60 `stir2-rel` [.60 .60 .60] | met |")
    assert _goal(recs, min_seeds=1).splitlines()[2].endswith("| .90 `r2-rel-ln` [.90 .90] | met |")
    unfinished_bc = [*recs[:2], _rec(task, "bconly", 2, [0.0, 1.0], variant="rel-3demos", complete=False), *recs[3:]]
    assert "| .30 `bconly-rel` [.30 .30] |" in _goal(unfinished_bc, min_seeds=2)


def test_paper_row_and_stability_goals_judge_each_task() -> None:
    reach, press = "metaworld/reach-v3", "metaworld/button-press-v3"
    recs = [_rec(reach, "r2", s, [0.0, 0.1]) for s in range(3)]
    recs += [_rec(reach, "r2", s, [0.0, 0.96, 1.0, 0.9], variant="rel") for s in range(3)]
    recs += [_rec(press, "r2", s, [0.0, 0.5]) for s in range(3)]
    recs += [_rec(press, "stir2", s, [0.0, 1.0, 0.5 if s == 2 else 1.0]) for s in range(3)]
    paper = goals.paper_row_goal(recs, pages.TASKS).splitlines()
    assert (
        paper[2]
        == "| metaworld/reach-v3 | .90 | .10 `r2` [.10 .10 .10] | .90 `r2-rel` [.90 .90 .90] | met (every seed) |"
    )
    assert paper[3].endswith("| .50 `r2` [.50 .50 .50] | not met |")
    stable = goals.stability_goal(recs, pages.STABILITY_TASKS).splitlines()
    assert stable[2] == "| metaworld/reach-v3 | `r2-rel` | `r2` 0/3 | met |"
    assert stable[3] == "| metaworld/button-press-v3 | – | `r2` 0/3, `stir2` 2/3 | not met |"


def test_doctests() -> None:
    import doctest

    from r2wrap.bench import tidy

    for module in (pages, goals, tidy):
        result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
        assert result.attempted > 0 and result.failed == 0, module.__name__
