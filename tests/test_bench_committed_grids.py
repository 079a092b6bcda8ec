"""The committed grid files rerun every committed run: each run of results.csv is a run of one of them,
in the same folder, on the same task, row, method and seed, with the same budget, demos and settings."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from r2wrap.bench.grid import RunSpec, load_grid
from r2wrap.bench.results import RunRecord
from r2wrap.bench.tidy import given_settings, read_results_csv

ROOT = Path(__file__).resolve().parents[1]
GRIDS = ("table1", "table1_probes", "few_demo")


@pytest.fixture(scope="module")
def specs() -> dict[str, RunSpec]:
    out: dict[str, RunSpec] = {}
    for name in GRIDS:
        for spec in load_grid(ROOT / "benchmarks" / f"{name}.yaml").runs:
            assert spec.name not in out, f"{spec.name} is in two grid files"
            out[spec.name] = spec
    return out


@pytest.fixture(scope="module")
def committed() -> dict[str, RunRecord]:
    return {r.name: r for r in read_results_csv(ROOT / "benchmarks" / "results" / "table1" / "results.csv")}


def _given(spec: RunSpec) -> dict[str, object]:
    """What the spec sets beyond the method's defaults, less what the paper recipe writes for itself (the
    committed runs predate the recipes and trained with those settings)."""
    from r2wrap.training.config import _recipe_hyper

    config = {k: v for k, v in spec.config.items() if k != "recipe"}
    own = _recipe_hyper(spec.method, "paper")
    config["hyper"] = {k: v for k, v in config["hyper"].items() if not (k in own and own[k] == v)}
    return given_settings(spec.task, spec.method, config)


def test_every_committed_run_is_a_run_of_a_grid_file(
    specs: dict[str, RunSpec], committed: dict[str, RunRecord]
) -> None:
    missing = sorted(set(committed) - set(specs))
    assert not missing, f"{len(missing)} committed runs no grid file reruns, e.g. {missing[:5]}"


def test_each_grid_run_trains_as_the_committed_run_did(
    specs: dict[str, RunSpec], committed: dict[str, RunRecord]
) -> None:
    for name, rec in committed.items():
        spec = specs[name]
        assert (spec.task, spec.row, spec.method, spec.seed) == (rec.task, rec.row or rec.method, rec.method, rec.seed)
        assert str(spec.steps) == rec.info["budget"], name
        assert (spec.config["demos"] or "") == rec.info["demos"], name
        assert _given(spec) == json.loads(rec.info["settings"]), name
        assert spec.config["recipe"] == "paper" and spec.config["eval_episodes"] == int(rec.curve[0]["episodes"])


def test_the_probe_and_few_demo_grids_hold_only_committed_runs(
    specs: dict[str, RunSpec], committed: dict[str, RunRecord]
) -> None:
    for name in GRIDS[1:]:
        extra = [r.name for r in load_grid(ROOT / "benchmarks" / f"{name}.yaml").runs if r.name not in committed]
        assert not extra, f"{name}.yaml lists runs that were never run: {extra[:5]}"
    queued = sorted(set(specs) - set(committed))
    assert {n.split("/")[1].rsplit("-seed", 1)[0] for n in queued} <= {"ibrl"}  # the Table 1 grid's ibrl rows
