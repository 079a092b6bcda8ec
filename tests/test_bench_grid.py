"""Grid files: expansion, run names, per-task steps, sweep unions, bonus_scale, and every bad input."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from r2wrap.baselines.registry import METHODS
from r2wrap.bench.grid import expand_grid, load_grid, run_name
from r2wrap.bound import max_bonus
from r2wrap.errors import InvalidParameterError

ROOT = Path(__file__).resolve().parents[1]
TAGGED = "r2wrap.testing.envs:TaggedEnv"


def _grid(**changes: Any) -> dict[str, Any]:
    return {"tasks": [TAGGED], "methods": ["r2"], "seeds": [0], **changes}


def test_product_of_tasks_methods_sweep_and_seeds_in_seed_major_order() -> None:
    grid = expand_grid(
        {
            "tasks": {TAGGED: {"steps": 40}, "metaworld/reach-v3": {"steps": 25000}},
            "methods": ["sac", "r2"],
            "seeds": [0, 1],
            "sweep": {"learning_rate": [1e-3, 3e-4]},
        }
    )
    assert len(grid.runs) == 2 * 2 * 2 * 2
    assert [r.seed for r in grid.runs] == [0] * 8 + [1] * 8
    first = grid.runs[0]
    assert first.name == "r2wrap.testing.envs-TaggedEnv/sac-learning_rate0.001-seed0"
    assert first.settings == {"learning_rate": 1e-3} and first.config["hyper"] == {"learning_rate": 1e-3}
    steps = {(r.task, r.steps) for r in grid.runs}
    assert steps == {(TAGGED, 40), ("metaworld/reach-v3", 25000)}
    assert all(r.config["threads"] == 1 and r.config["progress"] is False for r in grid.runs)


def test_demos_auto_gives_the_task_dataset_except_to_sac() -> None:
    grid = expand_grid({"tasks": ["metaworld/reach-v3"], "methods": ["sac", "r2", "bconly"], "demo_episodes": 10})
    demos = {r.method: r.config["demos"] for r in grid.runs}
    assert demos == {
        "sac": None,
        "r2": "r2wrap/metaworld-reach-v3/expert-v0",
        "bconly": "r2wrap/metaworld-reach-v3/expert-v0",
    }
    assert all(r.config["demo_episodes"] == 10 for r in grid.runs)


def test_settings_merge_in_order_top_set_task_method_sweep() -> None:
    grid = expand_grid(
        _grid(
            eval_every=100,
            set={"eval_every": 200, "batch_size": 8, "env.max_episode_steps": 5},
            tasks={TAGGED: {"batch_size": 16}},
            methods={"r2": {"batch_size": 32, "hyper.tau": 0.01}},
            sweep={"gamma": [0.9]},
        )
    )
    [run] = grid.runs
    assert run.config["eval_every"] == 200
    assert run.config["hyper"] == {"batch_size": 32, "tau": 0.01, "gamma": 0.9}
    assert run.config["env_options"] == {"max_episode_steps": 5}


def test_sweep_union_shares_the_common_point_and_bonus_scale_is_times_the_bound() -> None:
    grid = load_grid(ROOT / "benchmarks" / "figure2.yaml")
    assert grid.swept == ["horizon", "bonus_scale"]
    settings = [r.settings for r in grid.runs if r.seed == 0]
    assert len(settings) == 8  # 5 horizons + 4 bonuses, L=5 at the bound once
    assert len(grid.runs) == 24
    for r in grid.runs:
        h, scale = r.settings["horizon"], r.settings["bonus_scale"]
        assert r.config["hyper"]["horizon"] == h
        assert r.config["hyper"]["bonus"] == pytest.approx(scale * max_bonus(100.0, h, 0.95), abs=1e-5)
    assert grid.runs[0].name == "metaworld-button-press-v3/r2-horizon1-bonus_scale1-seed0"


def test_table1_grid_runs_every_task_at_its_budget_on_the_papers_settings() -> None:
    grid = load_grid(ROOT / "benchmarks" / "table1.yaml")
    budgets = {r.task: r.steps for r in grid.runs}
    assert budgets == {
        "metaworld/reach-v3": 25000,
        "metaworld/button-press-v3": 25000,
        "metaworld/drawer-close-v3": 15000,
        "metaworld/sweep-into-v3": 50000,
        **{f"pybullet/{t}-v0": 15000 for t in ("reach-target", "push-button", "flip-switch", "slide-block")},
    }
    assert sorted({r.method for r in grid.runs}) == sorted(METHODS)
    assert len(grid.runs) == 8 * 10 * 3
    assert {(r.config["eval_every"], r.config["eval_episodes"], r.config["recipe"]) for r in grid.runs} == {
        (2500, 50, "paper")
    }
    names = {r.name for r in grid.runs}
    assert {"reach-v3/r2-seed0", "pybullet-slide-block-v0/sac-seed2"} <= names  # the committed folders' names
    assert all(r.config["env_options"] == {} for r in grid.runs)  # the paper's raw observations


def test_a_labelled_row_has_its_method_settings_tasks_seeds_and_folder() -> None:
    grid = expand_grid(
        {
            "tasks": {TAGGED: {"folder": "tagged", "steps": 40}, "metaworld/reach-v3": {"seeds": [2]}},
            "methods": {
                "r2": {},
                "r2-ln-100": {"method": "r2", "critic_layer_norm": True, "steps": 100, "tasks": [TAGGED]},
                "sac-few": {"method": "sac", "seeds": {"metaworld/reach-v3": [0, 1]}},
            },
            "seeds": [0],
        }
    )
    runs = {r.name: r for r in grid.runs}
    assert sorted(runs) == [
        "metaworld-reach-v3/r2-seed2",
        "metaworld-reach-v3/sac-few-seed0",
        "metaworld-reach-v3/sac-few-seed1",
        "tagged/r2-ln-100-seed0",
        "tagged/r2-seed0",
    ]
    labelled = runs["tagged/r2-ln-100-seed0"]
    assert (labelled.method, labelled.row, labelled.steps, labelled.settings) == ("r2", "r2-ln-100", 100, {})
    assert labelled.config["hyper"]["critic_layer_norm"] is True and runs["tagged/r2-seed0"].steps == 40
    assert runs["tagged/r2-seed0"].row == "r2" and runs["metaworld-reach-v3/sac-few-seed0"].config["demos"] is None
    assert [r.seed for r in grid.runs] == [0, 0, 0, 1, 2]  # seed-major over every entry's seeds


def test_run_names_are_path_safe_and_name_only_swept_settings() -> None:
    assert run_name("a/b:C", "r2", 3, {}) == "a-b-C/r2-seed3"
    assert run_name("t", "r2", 0, {"mode": "replace", "adaptive": False}) == "t/r2-modereplace-adaptivefalse-seed0"
    assert run_name("t", "r2", 0, {"x": {"a": 1}}).startswith("t/r2-xh")


@pytest.mark.parametrize(
    ("grid", "message"),
    [
        ({"tasks": [TAGGED], "methods": ["r2"], "seedz": [0]}, r"unknown key\(s\) \['seedz'\]; valid: name, tasks"),
        ({"methods": ["r2"]}, "`tasks` should be a non-empty list of names"),
        (_grid(tasks=[]), "`tasks` should be a non-empty list"),
        (_grid(methods=["ddpg"]), r"unknown method\(s\) \['ddpg'\] under `methods`; valid: sac, demo"),
        (_grid(seeds=[0, 0]), "`seeds` should be a list of distinct integers >= 0. Received \\[0, 0\\]"),
        (_grid(seeds=[-1]), "`seeds` should be a list of distinct integers"),
        (_grid(seeds="0,1"), "`seeds` should be a list"),
        (_grid(steps=0), r"`steps` should be an integer >= 1. Received 0 \(run"),
        (_grid(set={"seed": 3}), "`set` cannot set `seed`: list it under `seeds`"),
        (_grid(set={"threads": 4}), "`set` cannot set `threads`: each job runs on one torch thread"),
        (_grid(set={"learnin_rate": 1e-3}), r"does not know: \['learnin_rate'\]"),
        (_grid(set=[1, 2]), "`set` should be a mapping of settings"),
        (_grid(sweep={"horizon": []}), r"`sweep.horizon` should list at least one value"),
        (_grid(sweep=[{"horizon": [1]}, 3]), r"`sweep\[1\]` should be a mapping of settings"),
        (_grid(sweep="horizon"), "`sweep` should be a mapping of settings to lists of values"),
        (_grid(demos=3), "`demos` should be auto, none or a dataset id. Received 3"),
        (_grid(methods=["bconly"]), "method 'bconly' needs demonstrations and task .* has none"),
        (_grid(sweep={"bonus_scale": [1.5]}), r"`bonus_scale` 1.5 puts b above the bound .*allow_above_bound: true"),
        (_grid(sweep={"bonus_scale": [-1]}), "`bonus_scale` should be a finite number >= 0"),
        (_grid(methods=["sac"], sweep={"bonus_scale": [1]}), "`bonus_scale` needs an R² method"),
        (_grid(set={"bonus": 3}, sweep={"bonus_scale": [1]}), "set `bonus` or `bonus_scale`, not both"),
        (_grid(name=""), "`name` should be a non-empty string"),
        (_grid(set={"hyper": 3}), "`hyper` should be a mapping"),
        (_grid(methods={"x": {"method": "ddpg"}}), r"unknown method\(s\) \['ddpg'\]"),
        (_grid(methods={"a/b": {"method": "r2"}}), "the row name `a/b` should be letters, digits"),
        (
            _grid(methods={"r2x": {"method": "r2", "tasks": ["nope"]}}),
            r"`methods.r2x.tasks` names \['nope'\], not among",
        ),
        (_grid(methods={"r2x": {"method": "r2", "seeds": {"nope": [0]}}}), r"`methods.r2x.seeds` names \['nope'\]"),
        (_grid(methods={"r2x": {"method": "r2", "seeds": {TAGGED: [0]}, "tasks": [TAGGED]}}), "keep one"),
        (_grid(methods={"r2x": {"method": "r2", "seeds": [-1]}}), "`methods.r2x.seeds` should be a list of distinct"),
        (_grid(tasks={TAGGED: {"folder": "a/b"}}), r"`tasks.r2wrap.testing.envs:TaggedEnv.folder` should be a folder"),
        (_grid(recipe="fast"), "`recipe` should be one of best, paper"),
    ],
)
def test_bad_grids_name_the_key_and_what_is_valid(grid: dict[str, Any], message: str) -> None:
    with pytest.raises(InvalidParameterError, match=message):
        expand_grid(grid)


def test_two_runs_in_one_folder_are_refused() -> None:
    # two values that print alike ("%g") would share a folder name
    with pytest.raises(InvalidParameterError, match="two different runs would share the folder"):
        expand_grid(_grid(sweep={"learning_rate": [0.001, 0.0010000001]}))


def test_load_grid_reports_a_missing_or_broken_file(tmp_path: Path) -> None:
    with pytest.raises(InvalidParameterError, match="cannot read config file"):
        load_grid(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("tasks: [a\n")
    with pytest.raises(InvalidParameterError, match="is not valid YAML"):
        load_grid(bad)


def test_cli_prints_one_line_naming_the_bad_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from r2wrap.cli.main import main

    bad = tmp_path / "grid.yaml"
    bad.write_text(f"tasks: ['{TAGGED}']\nmethods: [r2]\nsweep: {{horizon: [1, 2]}}\nset: {{seed: 1}}\n")
    assert main(["bench", "run", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "r2wrap bench: error: grid: `set` cannot set `seed`: list it under `seeds`"
    assert not (tmp_path / "out").exists()  # refused before anything was written


def test_cli_list_shows_each_run_and_its_state(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from r2wrap.cli.main import main

    path = tmp_path / "grid.yaml"
    path.write_text(f"tasks: ['{TAGGED}']\nmethods: [r2]\nseeds: [0, 1]\n")
    assert main(["bench", "run", str(path), "--list", "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == [
        "new        r2wrap.testing.envs-TaggedEnv/r2-seed0  (20000 steps)",
        "new        r2wrap.testing.envs-TaggedEnv/r2-seed1  (20000 steps)",
        f"2 runs under {tmp_path / 'out'}",
    ]
