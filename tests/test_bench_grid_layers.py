"""Grid layers: one order (top-level, set, task, method, sweep; later wins) whatever a setting's spelling."""

from __future__ import annotations

import csv
import itertools
from pathlib import Path
from typing import Any

import pytest

from r2wrap.bench.grid import expand_grid, load_grid
from r2wrap.errors import InvalidParameterError

ROOT = Path(__file__).resolve().parents[1]
TAGGED = "r2wrap.testing.envs:TaggedEnv"

# the three spellings of a learner setting and of an env option
HYPER = (
    lambda v: {"learning_rate": v},
    lambda v: {"hyper.learning_rate": v},
    lambda v: {"hyper": {"learning_rate": v}},
)
ENV = (
    lambda v: {"env.max_episode_steps": v},
    lambda v: {"env_options.max_episode_steps": v},
    lambda v: {"env_options": {"max_episode_steps": v}},
)


def _trained(kind: str, run: Any) -> Any:
    return run.config["hyper"]["learning_rate"] if kind == "hyper" else run.config["env_options"]["max_episode_steps"]


@pytest.mark.parametrize(
    ("kind", "spellings", "values"), [("hyper", HYPER, (1e-3, 2e-3, 3e-3, 4e-3)), ("env", ENV, (5, 6, 7, 8))]
)
def test_later_layers_win_whatever_the_spelling(kind: str, spellings: tuple[Any, ...], values: tuple[Any, ...]) -> None:
    in_set, in_task, in_method, in_sweep = values
    for s_set, s_task, s_method in itertools.product(spellings, repeat=3):
        grid = {
            "tasks": {TAGGED: s_task(in_task)},
            "methods": {"r2": s_method(in_method)},
            "set": s_set(in_set),
        }
        [run] = expand_grid(grid).runs
        assert _trained(kind, run) == in_method, (s_set(0), s_task(0), s_method(0))
        assert _trained(kind, expand_grid({**grid, "methods": ["r2"]}).runs[0]) == in_task
        assert _trained(kind, expand_grid({**grid, "methods": ["r2"], "tasks": [TAGGED]}).runs[0]) == in_set
        for s_sweep in spellings:
            sweep = {k: [v] for k, v in s_sweep(in_sweep).items()}
            [run] = expand_grid({**grid, "sweep": sweep}).runs
            assert _trained(kind, run) == in_sweep, (s_set(0), s_task(0), s_method(0), s_sweep(0))


def test_a_sweep_beats_set_and_a_methods_hyper_and_the_name_says_what_trained() -> None:
    grid = expand_grid(
        {
            "tasks": [TAGGED],
            "methods": {"r2": {"hyper.learning_rate": 0.01}},
            "set": {"learning_rate": 0.001},
            "sweep": {"learning_rate": [0.001, 0.0003]},
        }
    )
    trained = {r.name.split("/")[1]: r.config["hyper"]["learning_rate"] for r in grid.runs}
    assert trained == {"r2-learning_rate0.001-seed0": 0.001, "r2-learning_rate0.0003-seed0": 0.0003}


def test_a_swept_setting_is_named_alike_whatever_its_spelling() -> None:
    names = set()
    for sweep in ({"learning_rate": [3e-4]}, {"hyper.learning_rate": [3e-4]}, {"hyper": [{"learning_rate": 3e-4}]}):
        grid = expand_grid({"tasks": [TAGGED], "methods": ["r2"], "sweep": sweep})
        assert grid.swept == ["learning_rate"]
        names |= {r.name for r in grid.runs}
    assert names == {"r2wrap.testing.envs-TaggedEnv/r2-learning_rate0.0003-seed0"}
    env = expand_grid({"tasks": [TAGGED], "methods": ["r2"], "sweep": {"env_options.max_episode_steps": [5]}})
    assert env.swept == ["env.max_episode_steps"] and env.runs[0].name.endswith("/r2-env.max_episode_steps5-seed0")


def test_two_spellings_of_one_setting_in_one_layer_are_refused() -> None:
    cases = [
        ({"set": {"learning_rate": 1e-3, "hyper.learning_rate": 1e-2}}, "`set` gives hyper.learning_rate twice"),
        ({"methods": {"r2": {"tau": 0.1, "hyper": {"tau": 0.2}}}}, "`methods.r2` gives hyper.tau twice"),
        ({"set": {"env.max_episode_steps": 5, "env_options.max_episode_steps": 6}}, "gives env_options.max_episode"),
        ({"sweep": {"learning_rate": [1e-3], "hyper.learning_rate": [1e-2]}}, "`sweep` gives hyper.learning_rate"),
    ]
    for changes, message in cases:
        grid = {"tasks": [TAGGED], "methods": ["r2"], **changes}
        with pytest.raises(InvalidParameterError, match=message):
            expand_grid(grid)


def test_committed_figure2_runs_keep_their_folder_names() -> None:
    grid = load_grid(ROOT / "benchmarks" / "figure2.yaml")
    with open(ROOT / "benchmarks" / "results" / "figure2" / "results.csv") as f:
        committed = {row["run"] for row in csv.DictReader(f)}
    assert {r.name for r in grid.runs} == committed
    assert len(load_grid(ROOT / "benchmarks" / "table1.yaml").runs) == 240
