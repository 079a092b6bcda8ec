"""The tidy results table: run folders become rows with every measured value, and read back unchanged."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from r2wrap.bench.results import CURVE_COLUMNS, RunRecord
from r2wrap.bench.tidy import TIDY_COLUMNS, main, read_results_csv, read_runs, tidy_text, write_results_csv
from r2wrap.errors import InvalidParameterError

ROOT = Path(__file__).resolve().parents[1]
TABLE1 = ROOT / "benchmarks" / "results" / "table1"
#: Two committed run folders as the Table 1 grid wrote them: one with every curve column, one from
#: before ``train_success`` was recorded.
SAMPLE = TABLE1 / "sample"


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture
def runs(tmp_path: Path) -> Path:
    folder = tmp_path / "runs"
    shutil.copytree(SAMPLE, folder)
    return folder


def test_every_value_of_the_run_folders_is_a_cell_of_the_table(runs: Path, tmp_path: Path) -> None:
    out = tmp_path / "results.csv"
    assert main([str(runs), "--out", str(out)]) == 0
    rows = _csv(out)
    assert list(rows[0]) == list(TIDY_COLUMNS)
    for folder in sorted(p.parent for p in runs.rglob("curve.csv")):
        name = folder.relative_to(runs).as_posix()
        mine = [r for r in rows if r["run"] == name]
        curve = _csv(folder / "curve.csv")
        assert len(mine) == len(curve) > 0
        for row, point in zip(mine, curve, strict=True):
            assert {k: row[k] for k in point} == point  # each value as curve.csv wrote it
            assert all(row[k] == "" for k in CURVE_COLUMNS if k not in point)
        summary = json.loads((folder / "summary.json").read_text())
        first = mine[0]
        assert first["complete"] == str(int(summary["complete"])) and first["budget"] == str(summary["steps"])
        assert first["wall_time_s"] == str(summary["wall_time_s"])
        assert first["commit"] == (folder / "source.txt").read_text().split()[0]
    ln = next(r for r in rows if r["run"] == "reach-v3/r2-rel-ln-seed0")
    assert (ln["task"], ln["row"], ln["method"], ln["seed"]) == ("metaworld/reach-v3", "r2-rel-ln", "r2", "0")
    assert (ln["relative_features"], ln["critic_layer_norm"], ln["demo_episodes"], ln["lambda_bc"]) == (
        "true",
        "true",
        "",
        "",
    )
    assert json.loads(ln["settings"]) == {"critic_layer_norm": True, "env.relative_features": True}
    sac = next(r for r in rows if r["run"] == "pybullet-reach-target-v0/sac-seed0")
    assert (sac["row"], sac["demos"], sac["settings"], sac["swept"]) == ("sac", "", "{}", "{}")


def test_the_committed_table_holds_the_sample_folders_rows_unchanged(runs: Path) -> None:
    committed = {r["run"]: r for r in _csv(TABLE1 / "results.csv") if r["step"] == "0"}
    made = {r["run"]: r for r in csv.DictReader(tidy_text(read_runs(runs)).splitlines()) if r["step"] == "0"}
    assert made and all(committed[name] == row for name, row in made.items())


def test_read_back_gives_the_same_records_and_the_same_text(runs: Path, tmp_path: Path) -> None:
    records = read_runs(runs)
    out = tmp_path / "results.csv"
    write_results_csv(out, records)
    back = read_results_csv(out)
    assert [(r.name, r.task, r.method, r.seed, r.row, r.complete) for r in back] == [
        (r.name, r.task, r.method, r.seed, r.row, r.complete) for r in records
    ]
    assert [r.rates for r in back] == [r.rates for r in records]
    assert tidy_text(back) == out.read_text()


def test_merge_keeps_other_runs_and_replaces_those_of_the_same_name(runs: Path, tmp_path: Path) -> None:
    out = tmp_path / "results.csv"
    write_results_csv(out, read_runs(runs))
    newer = RunRecord(
        "reach-v3/r2-rel-ln-seed0", "metaworld/reach-v3", "r2", 0, {}, [{"step": "0", "success_rate": "1.0"}]
    )
    newer.row = "r2-rel-ln"
    extra = RunRecord("reach-v3/sac-seed0", "metaworld/reach-v3", "sac", 0, {}, [{"step": "0", "success_rate": "0.0"}])
    assert write_results_csv(out, [newer, extra], merge=True) == (1, 1)
    back = {r.name: r for r in read_results_csv(out)}
    assert sorted(back) == ["pybullet-reach-target-v0/sac-seed0", "reach-v3/r2-rel-ln-seed0", "reach-v3/sac-seed0"]
    assert back["reach-v3/r2-rel-ln-seed0"].rates == [1.0] and back["reach-v3/r2-rel-ln-seed0"].row == "r2-rel-ln"
    assert write_results_csv(out, [extra]) == (1, 0) and len(read_results_csv(out)) == 1  # no merge: replaced


def test_a_curve_column_the_table_has_no_place_for_is_refused(runs: Path) -> None:
    [rec, *_] = read_runs(runs)
    rec.curve[0]["new_measure"] = "1"
    with pytest.raises(InvalidParameterError, match=r"has column\(s\) \['new_measure'\] that the tidy table"):
        tidy_text([rec])


def test_a_file_that_is_not_a_tidy_table_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "old.csv"
    bad.write_text("run,task,method,seed,step,success_rate\n")
    with pytest.raises(InvalidParameterError, match=r"is not a tidy one: it lacks the column\(s\) \['row'"):
        read_results_csv(bad)
    with pytest.raises(InvalidParameterError, match="cannot be read"):
        read_results_csv(tmp_path / "missing.csv")


def test_an_earlier_grid_table_converts_with_its_grid_and_commit(tmp_path: Path) -> None:
    old = tmp_path / "old.csv"
    old.write_text(
        "run,task,method,seed,horizon,step,success_rate,complete\n"
        "r2wrap.testing.envs-TaggedEnv/r2-horizon5-seed0,r2wrap.testing.envs:TaggedEnv,r2,0,5,0,0.0,1\n"
        "r2wrap.testing.envs-TaggedEnv/r2-horizon5-seed0,r2wrap.testing.envs:TaggedEnv,r2,0,5,40,0.5,1\n"
    )
    grid = tmp_path / "grid.yaml"
    grid.write_text("tasks: ['r2wrap.testing.envs:TaggedEnv']\nmethods: [r2]\nsteps: 40\nsweep: {horizon: [5]}\n")
    out = tmp_path / "results.csv"
    assert main([str(old), "--grid", str(grid), "--commit", "abcdef1", "--out", str(out)]) == 0
    [rec] = read_results_csv(out)
    assert rec.settings == {"horizon": 5} and rec.rates == [0.0, 0.5] and rec.complete
    assert rec.info["commit"] == "abcdef1" and rec.info["budget"] == "40"
    assert json.loads(rec.info["settings"])["horizon"] == 5
