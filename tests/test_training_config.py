"""TrainConfig: defaults, validation, YAML and the command line's merge order."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from r2wrap.errors import InvalidParameterError
from r2wrap.training.config import EVAL_SEED_OFFSET, TrainConfig, load_yaml, parse_assignment

pytest.importorskip("yaml")


def _args(argv: list[str]) -> argparse.Namespace:
    from r2wrap.cli import train

    parser = argparse.ArgumentParser()
    train.add_parser(parser.add_subparsers())
    return parser.parse_args(["train", *argv])


def test_defaults_follow_the_notes() -> None:
    cfg = TrainConfig("metaworld/reach-v3")
    assert (cfg.method, cfg.steps, cfg.seed, cfg.eval_episodes) == ("r2", 20_000, 0, 50)
    assert cfg.resolved_eval_seed == EVAL_SEED_OFFSET != cfg.seed
    assert TrainConfig("x:Y", seed=4, eval_seed=7).resolved_eval_seed == 7


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("steps", 0, "`steps` should be an integer >= 1. Received 0"),
        ("steps", 1.5, "`steps` should be an integer >= 1. Received 1.5"),
        ("steps", True, "`steps` should be an integer >= 1. Received True"),
        ("seed", -1, "`seed` should be an integer >= 0"),
        ("eval_every", 0, "`eval_every` should be an integer >= 1"),
        ("eval_episodes", "50", "`eval_episodes` should be an integer >= 1. Received '50'"),
        ("checkpoint_every", -5, "`checkpoint_every` should be an integer >= 0"),
        ("demos", "", "`demos` should be a dataset id or None"),
        ("hyper", [1], "`hyper` should be a mapping"),
        ("progress", "yes", "`progress` should be true or false"),
        ("threads", -1, "`threads` should be an integer >= 0"),
    ],
)
def test_bad_values_name_the_option_and_what_is_valid(field: str, value: object, message: str) -> None:
    with pytest.raises(InvalidParameterError, match=message.replace("[", r"\[").replace("(", r"\(")):
        TrainConfig("metaworld/reach-v3", **{field: value})  # type: ignore[arg-type]


def test_unknown_keys_and_missing_task() -> None:
    with pytest.raises(
        InvalidParameterError, match=r"unknown option\(s\) \['stpes'\] \(did you mean 'steps'\?\); valid: task, method"
    ):
        TrainConfig.from_dict({"task": "t", "stpes": 3})
    with pytest.raises(InvalidParameterError, match="names no `task`"):
        TrainConfig.from_dict({"steps": 3})
    with pytest.raises(InvalidParameterError, match="should be a mapping"):
        TrainConfig.from_dict([1, 2])  # type: ignore[arg-type]


def test_round_trip_and_replace() -> None:
    cfg = TrainConfig("metaworld/reach-v3", hyper={"learning_rate": 3e-4}, env_options={"num_goals": 5})
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg
    assert cfg.replace(steps=7).steps == 7 and cfg.steps == 20_000


def test_yaml_errors_are_one_line(tmp_path: Path) -> None:
    assert load_yaml(_write(tmp_path, "empty.yaml", "")) == {}
    with pytest.raises(InvalidParameterError, match="cannot read config file"):
        load_yaml(tmp_path / "missing.yaml")
    with pytest.raises(InvalidParameterError, match="is not valid YAML"):
        load_yaml(_write(tmp_path, "bad.yaml", "steps: [1, 2\n"))
    with pytest.raises(InvalidParameterError, match="should hold a mapping"):
        load_yaml(_write(tmp_path, "list.yaml", "- 1\n"))


def _write(folder: Path, name: str, text: str) -> Path:
    (folder / name).write_text(text)
    return folder / name


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("learning_rate=1e-3", ("learning_rate", 1e-3)),
        ("batch_size=256", ("batch_size", 256)),
        ("net_arch=[32, 32]", ("net_arch", [32, 32])),
        ("bonus=null", ("bonus", None)),
        ("adaptive=false", ("adaptive", False)),
        ("mode=replace", ("mode", "replace")),
    ],
)
def test_parse_assignment(text: str, expected: tuple[str, object]) -> None:
    assert parse_assignment(text) == expected


@pytest.mark.parametrize("text", ["learning_rate", "=3", "x=[1, 2"])
def test_parse_assignment_refuses(text: str) -> None:
    with pytest.raises(InvalidParameterError, match="--set"):
        parse_assignment(text)


def test_merge_order_defaults_yaml_flags_set(tmp_path: Path) -> None:
    from r2wrap.cli.train import build_config

    yaml_path = _write(
        tmp_path,
        "c.yaml",
        "task: metaworld/reach-v3\nmethod: demo\ndemos: r2wrap/metaworld-reach-v3/expert-v0\nsteps: 100\nseed: 2\n"
        "hyper: {batch_size: 32, gamma: 0.9}\n",
    )
    cfg = build_config(
        _args(
            [
                "--config",
                str(yaml_path),
                "--steps",
                "200",
                "--set",
                "gamma=0.99",
                "--set",
                "eval_every=50",
                "--set",
                "hyper.tau=0.01",
                "--env-option",
                "num_goals=3",
                "--no-progress",
            ]
        )
    )
    assert (cfg.task, cfg.method, cfg.steps, cfg.seed, cfg.eval_every) == ("metaworld/reach-v3", "demo", 200, 2, 50)
    assert cfg.hyper == {"batch_size": 32, "gamma": 0.99, "tau": 0.01}
    # the default recipe's env option under the ones given
    assert cfg.env_options == {"relative_features": True, "num_goals": 3} and cfg.progress is False
    # a positional task overrides the file's
    assert build_config(_args(["metaworld/button-press-v3", "--config", str(yaml_path)])).task == (
        "metaworld/button-press-v3"
    )


def test_a_run_config_yaml_is_a_valid_config(tmp_path: Path) -> None:
    from r2wrap.cli.train import build_config
    from r2wrap.training.run import RunFolder

    run = RunFolder(tmp_path / "run")
    run.prepare()
    run.write_config({"options": TrainConfig("metaworld/reach-v3", steps=300, run_dir="elsewhere").to_dict()})
    cfg = build_config(_args(["--config", str(run.config_yaml)]))
    assert cfg.steps == 300 and cfg.run_dir is None  # a new run, not the old folder


def test_no_task_is_refused() -> None:
    from r2wrap.cli.train import build_config

    with pytest.raises(InvalidParameterError, match="name a TASK"):
        build_config(_args([]))


def test_demo_episodes_limits_the_demonstrations() -> None:
    from r2wrap.training.trainer import _load_demos

    with pytest.raises(InvalidParameterError, match="`demo_episodes` should be an integer >= 1. Received 0"):
        TrainConfig("metaworld/reach-v3", demo_episodes=0)
    demos = _load_demos("r2wrap/metaworld-reach-v3/expert-v0", 3)
    assert len(demos.lengths) == 3 and demos.is_demo.all()
