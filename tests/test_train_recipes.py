"""The recipes of ``r2wrap train``: ``best`` by default (what learned in docs/results/table1.md), ``paper`` one
flag away, and run folders from before recipes existed read back with the settings they ran."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from r2wrap.baselines import METHODS
from r2wrap.baselines.registry import RECIPES, defaults, recipe_env_options
from r2wrap.errors import InvalidParameterError
from r2wrap.training.config import TrainConfig

DEMOS = "r2wrap/metaworld-button-press-v3/expert-v0"


def _help() -> str:
    from r2wrap.cli.main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices["train"].format_help()


def test_the_default_recipe_is_the_best_measured_one() -> None:
    assert RECIPES == ("best", "paper")
    # r2: the LayerNorm critic that took r2-rel .53 -> r2-rel-ln 1.00 on button-press
    assert defaults("r2")["critic_layer_norm"] is True
    assert defaults("r2", recipe="paper")["critic_layer_norm"] is False
    assert defaults("rlpd")["critic_layer_norm"] is defaults("rlpd", recipe="paper")["critic_layer_norm"] is True
    for method in set(METHODS) - {"r2", "rlpd"}:
        assert defaults(method) == defaults(method, recipe="paper"), method
    for method in ("sac", "demo", "fd", "bc", "sail", "r2", "stir2", "bconly", "rlpd", "ibrl"):
        demos = None if method == "sac" else DEMOS
        cfg = TrainConfig("metaworld/button-press-v3", method=method, demos=demos)
        assert cfg.recipe == "best" and cfg.env_options == {"relative_features": True}, method


def test_the_paper_recipe_is_one_option_away_and_states_its_settings() -> None:
    cfg = TrainConfig("metaworld/button-press-v3", method="r2", demos=DEMOS, recipe="paper")
    assert cfg.env_options == {} and cfg.hyper == {"critic_layer_norm": False}
    # the user's own values win over the recipe's
    mine = TrainConfig(
        "metaworld/button-press-v3", env_options={"relative_features": False}, hyper={"critic_layer_norm": False}
    )
    assert mine.env_options == {"relative_features": False} and mine.hyper == {"critic_layer_norm": False}
    # a config read back (config.yaml) is the same config
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg


def test_goal_relative_features_only_where_the_task_has_them() -> None:
    assert recipe_env_options("reach-v3") == {"relative_features": True}
    for task in ("pybullet/push-button-v0", "robotics/FetchPush-v4", "Pendulum-v1", "my_pkg.envs:MyEnv"):
        assert recipe_env_options(task) == {}, task
        assert "relative_features" not in TrainConfig(task, method="sac").env_options


def test_an_unknown_recipe_gets_the_closest_name() -> None:
    with pytest.raises(
        InvalidParameterError, match="`recipe` should be one of best, paper. Received 'papr'; did you mean 'paper'"
    ):
        TrainConfig("metaworld/reach-v3", recipe="papr")


def test_train_help_says_which_recipe_is_the_default() -> None:
    text = _help()
    assert "--recipe" in text and "best (the default" in text and "--recipe paper" in text


def test_run_folder_from_before_recipes_resumes_with_the_paper_settings(tmp_path: Path) -> None:
    """A folder whose config.yaml has no `recipe` ran the authors' settings (raw observations, no LayerNorm)."""
    import yaml

    from r2wrap.training.run import RunFolder

    run = RunFolder(tmp_path / "old")
    run.prepare()
    options = TrainConfig("metaworld/button-press-v3", method="r2", demos=DEMOS, recipe="paper").to_dict()
    options.pop("recipe")
    options["hyper"], options["env_options"] = {}, {}
    run.write_config({"options": options})
    assert "recipe" not in yaml.safe_load(run.config_yaml.read_text())["options"]
    back = TrainConfig.from_dict({**run.read_config()["options"], "run_dir": str(run.path)})
    assert back.recipe == "paper" and back.env_options == {} and back.hyper == {"critic_layer_norm": False}


def test_an_old_run_config_given_as_config_trains_with_the_paper_settings(tmp_path: Path) -> None:
    from r2wrap.cli.main import build_parser
    from r2wrap.cli.train import build_config

    old = tmp_path / "config.yaml"
    old.write_text(f"options:\n  task: metaworld/button-press-v3\n  method: r2\n  demos: {DEMOS}\n  steps: 300\n")
    cfg = build_config(build_parser().parse_args(["train", "--config", str(old)]))
    assert cfg.recipe == "paper" and cfg.env_options == {} and cfg.steps == 300
    assert build_config(build_parser().parse_args(["train", "--config", str(old), "--recipe", "best"])).recipe == "best"
