"""``train`` on Dict observations (Gymnasium-Robotics' FetchReach): sac, demo and r2, with and without HER.

The Fetch datasets are not shipped: a 3-episode one is built into a temporary ``MINARI_DATASETS_PATH``.
"""

from __future__ import annotations

import csv
import dataclasses
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("gymnasium_robotics")
pytest.importorskip("stable_baselines3")

import torch as th
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.sac.policies import MultiInputPolicy

from r2wrap.baselines import METHODS, build
from r2wrap.datasets import build_dataset, dataset_id, load, to_transitions
from r2wrap.errors import InvalidParameterError, SpaceMismatchError
from r2wrap.sb3 import R2Callback, R2DictReplayBuffer
from r2wrap.tasks import make_env
from r2wrap.testing.envs import TaggedEnv
from r2wrap.training import TrainConfig, train
from r2wrap.training.trainer import resume_config

TASK = "robotics/FetchReach-v4"
DATASET = dataset_id(TASK)
# learning_starts 60 > the 50-step episodes: HER samples only from finished episodes
TINY = {"net_arch": [8], "batch_size": 16, "learning_starts": 60, "buffer_size": 2000}
BOUND = 17.10247  # max_bonus(100, 5, 0.95)


@pytest.fixture(scope="module")
def datasets_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("minari")
    build_dataset(TASK, episodes=3, out=root, progress=False)
    return root


@pytest.fixture(autouse=True)
def _datasets(datasets_root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(datasets_root))
    before = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(before)


def _env() -> Any:
    return make_env(TASK, seed=0, gamma=0.95)


def _demos() -> Any:
    return to_transitions(load(DATASET), bonus=0)


def _config(run_dir: Path, method: str, steps: int, **hyper: Any) -> TrainConfig:
    demos = None if method == "sac" else DATASET
    return TrainConfig(
        TASK,
        method=method,
        demos=demos,
        steps=steps,
        eval_every=100,
        eval_episodes=2,
        checkpoint_every=0,
        run_dir=str(run_dir),
        hyper={**TINY, **hyper},
        progress=False,
    )


def _steps(run_dir: Path) -> list[str]:
    with open(run_dir / "curve.csv") as f:
        return [row["step"] for row in csv.DictReader(f)]


def _policy_params(run_dir: Path) -> dict[str, th.Tensor]:
    return load_from_zip_file(run_dir / "model.zip", load_data=False)[1]["policy"]


# -- what build makes of a Dict observation space ---------------------------------------------------------
def test_build_picks_the_multi_input_policy_and_the_dict_buffers() -> None:
    demos = _demos()
    n = len(demos)
    model, callbacks = build("sac", _env(), demos=None, seed=0, hyper=TINY)
    assert isinstance(model.policy, MultiInputPolicy) and type(model.replay_buffer) is DictReplayBuffer
    assert callbacks == []
    model, _ = build("sac", _env(), demos=None, seed=0, hyper={**TINY, "her": True})
    buf = model.replay_buffer
    assert isinstance(buf, HerReplayBuffer) and (buf.n_sampled_goal, buf.goal_selection_strategy.name) == (4, "FUTURE")
    # demo: raw rewards in a DictReplayBuffer (or HER's)
    for her, cls in ((False, DictReplayBuffer), (True, HerReplayBuffer)):
        model, _ = build("demo", _env(), demos=demos, seed=0, hyper={**TINY, "her": her})
        assert type(model.replay_buffer) is cls and model.replay_buffer.pos == n
        assert set(np.unique(model.replay_buffer.rewards[:n, 0])) == {0.0, 100.0}
    # r2: the R² Dict buffer, or HER + R2Callback; the demos R²-labelled (L = 5 steps of b before R)
    model, callbacks = build("r2", _env(), demos=demos, seed=0, hyper={**TINY, "demo_fraction": 0.0})
    assert type(model.replay_buffer) is R2DictReplayBuffer and callbacks == []
    model, callbacks = build("r2", _env(), demos=demos, seed=0, hyper={**TINY, "demo_fraction": 0.0, "her": True})
    assert isinstance(model.replay_buffer, HerReplayBuffer)
    assert len(callbacks) == 1 and isinstance(callbacks[0], R2Callback) and callbacks[0].horizon == 5
    rewards = model.replay_buffer.rewards[:n, 0]
    ends = np.flatnonzero(model.replay_buffer.dones[:n, 0])
    assert len(ends) == 3 and np.all(rewards[ends] == 100.0)
    want = np.zeros(n, np.float32)
    start = 0
    for end in ends:
        want[end], want[max(start, end - 5) : end] = 100.0, BOUND
        start = end + 1
    np.testing.assert_allclose(rewards, want, rtol=1e-5)
    lengths = ends - np.concatenate([[-1], ends[:-1]])
    np.testing.assert_array_equal(model.replay_buffer.ep_length[:n, 0], np.repeat(lengths, lengths))  # HER episodes


# -- end to end through train, and a resume -------------------------------------------------------------
def test_sac_runs_end_to_end(tmp_path: Path) -> None:
    result = train(_config(tmp_path / "run", "sac", 120))
    assert _steps(tmp_path / "run") == ["0", "100", "120"]
    assert result.summary["num_timesteps"] == 120 and "her: false" in (tmp_path / "run" / "config.yaml").read_text()


@pytest.mark.parametrize("her", [False, True])
def test_r2_runs_and_a_resume_continues_exactly(tmp_path: Path, her: bool) -> None:
    """100 steps, then a resume to 200, give the very weights of 200 steps in one go."""
    whole, split = tmp_path / "whole", tmp_path / "split"
    train(_config(whole, "r2", 200, demo_fraction=0.0, her=her))
    train(_config(split, "r2", 100, demo_fraction=0.0, her=her))
    messages: list[str] = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = train(resume_config(split, steps=200), resume=True, echo=messages.append)
    assert result.resumed_from is not None and not any("could not be put back" in m for m in messages)
    assert _steps(split) == _steps(whole) == ["0", "100", "200"]
    a, b = _policy_params(whole), _policy_params(split)
    assert all(th.equal(a[k], b[k]) for k in a)
    with open(split / "curve.csv") as f:
        last = list(csv.DictReader(f))[-1]
    assert float(last["bonus"]) == pytest.approx(BOUND, rel=1e-5)  # the schedule's (R2Callback's with HER)


def test_the_cli_command_that_used_to_fail(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from r2wrap.cli.main import main

    run = tmp_path / "x"
    argv = ["train", TASK, "--method", "sac", "--steps", "80", "--run-dir", str(run), "--no-progress"]
    argv += ["--eval-every", "100", "--eval-episodes", "1", "--set", "learning_starts=60", "--set", "net_arch=[8]"]
    assert main(argv) == 0, capsys.readouterr().err
    assert _steps(run) == ["0", "80"]


# -- what is refused --------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", [m for m in METHODS if m not in ("sac", "demo", "r2")])
def test_other_methods_are_refused_by_name(method: str) -> None:
    with pytest.raises(
        InvalidParameterError, match=f"method '{method}' does not take Dict observations.*sac, demo, r2"
    ):
        build(method, _env(), demos=_demos(), seed=0, hyper=TINY)


def test_her_on_box_and_mismatched_demos_are_refused() -> None:
    model, _ = build("r2", _env(), demos=None, seed=0, hyper=TINY)  # no demos: no demo mix, as on Box tasks
    assert type(model.replay_buffer) is R2DictReplayBuffer
    with pytest.raises(InvalidParameterError, match="`her` .*needs a goal-conditioned env with Dict observations"):
        build("sac", TaggedEnv(), demos=None, seed=0, hyper={**TINY, "her": True})
    with pytest.raises(InvalidParameterError, match="`her` should be true or false. Received 'yes'"):
        build("sac", _env(), demos=None, seed=0, hyper={**TINY, "her": "yes"})
    demos = _demos()
    renamed = demos.observations.copy()
    renamed.dtype.names = ("achieved_goal", "desired_goal", "obs")
    with pytest.raises(SpaceMismatchError, match="have the keys"):
        build("demo", _env(), demos=dataclasses.replace(demos, observations=renamed), seed=0, hyper=TINY)


def test_her_without_demos_needs_a_finished_episode_before_the_first_update() -> None:
    # SB3 itself fails later, mid-training, with "Unable to sample before the end of the first episode"
    with pytest.raises(InvalidParameterError, match=r"`learning_starts`=10 with her=true and no demonstrations.*>= 50"):
        build("sac", _env(), demos=None, seed=0, hyper={**TINY, "learning_starts": 10, "her": True})
    model, _ = build(
        "r2", _env(), demos=_demos(), seed=0, hyper={**TINY, "learning_starts": 10, "her": True, "demo_fraction": 0.0}
    )
    assert model.learning_starts == 10  # the demos are finished episodes already
