"""Fetch datasets: Dict observations through build, Minari, load, verify and to_transitions."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from r2wrap.datasets import (
    build_dataset,
    check_spaces,
    dataset_id,
    iter_episodes,
    load,
    parse_dataset_id,
    to_transitions,
    verify,
)
from r2wrap.datasets.build import _episode_seeds, record_episode
from r2wrap.datasets.convert import as_records
from r2wrap.datasets.digest import content_digest
from r2wrap.errors import InvalidParameterError, SpaceMismatchError
from r2wrap.tasks import for_task, make_env

pytest.importorskip("gymnasium_robotics")
pytest.importorskip("minari")

REACH = "r2wrap/robotics-FetchReach-v4/expert-v0"


def test_ids_round_trip() -> None:
    assert dataset_id("robotics/FetchReach-v4") == REACH
    assert parse_dataset_id(dataset_id("robotics/FetchPush-v4", noise=0.1)) == ("robotics/FetchPush-v4", 0.1)
    assert dataset_id("metaworld/reach-v3") == "r2wrap/metaworld-reach-v3/expert-v0"  # unchanged
    with pytest.raises(InvalidParameterError, match="unknown task"):
        parse_dataset_id("r2wrap/robotics-FetchCatch-v4/expert-v0")


def test_tiny_build_with_dict_observations_loads_back_equal(r2_minari_path: Path) -> None:
    ds = build_dataset("robotics/FetchReach-v4", episodes=2, seed=0, progress=False)
    meta = ds.storage.metadata
    assert meta["dataset_id"] == REACH and meta["task"] == "robotics/FetchReach-v4"
    assert meta["algorithm_name"] == "r2wrap.tasks.robotics.experts.reach"
    assert any(r.startswith("gymnasium-robotics==") for r in meta["requirements"])
    loaded = load(REACH)  # checks the content digest too
    assert isinstance(loaded.observation_space, gym.spaces.Dict)
    episodes = list(iter_episodes(loaded))
    # The same episodes, recorded again from the build's seeds, equal what Minari gives back.
    env, expert = make_env("robotics/FetchReach-v4"), for_task("robotics/FetchReach-v4")
    for attempt, ep in enumerate(episodes):
        env_seed, noise_seed = _episode_seeds(0, attempt)
        expert.rng = np.random.default_rng(noise_seed)
        again = record_episode(env, expert, env_seed)
        assert set(ep.observations) == {"observation", "achieved_goal", "desired_goal"}
        for key, values in again.observations.items():
            assert ep.observations[key].dtype == np.float64
            np.testing.assert_array_equal(ep.observations[key], values)
        np.testing.assert_array_equal(ep.actions, again.actions)
        np.testing.assert_array_equal(ep.rewards, again.rewards)
        assert ep.rewards[-1] == 100.0 and ep.terminations[-1] and not ep.truncations.any()
    assert content_digest(episodes) == meta["content_sha256"]
    assert [c.name for c in verify(REACH) if c.ok is False] == []
    check_spaces(loaded, env)


def test_dict_dataset_spaces_refused_against_other_envs(r2_minari_path: Path) -> None:
    ds = build_dataset("robotics/FetchReach-v4", episodes=1, seed=0, progress=False)
    with pytest.raises(SpaceMismatchError, match=r"observation shape \{'achieved_goal': \(3,\).*\(3,\) in the env"):
        check_spaces(ds, gym.make("Pendulum-v1"))
    with pytest.raises(SpaceMismatchError, match=r"'observation': \(10,\).*'observation': \(25,\)"):
        check_spaces(ds, make_env("robotics/FetchPush-v4"))


def test_to_transitions_with_dict_observations(r2_minari_path: Path) -> None:
    build_dataset("robotics/FetchReach-v4", episodes=2, seed=0, progress=False)
    ds = load(REACH)
    episodes = list(iter_episodes(ds))
    t = to_transitions(ds, horizon=2, gamma=0.95)
    n = sum(len(ep.rewards) for ep in episodes)
    assert t.observations.shape == (n,) and t.next_observations.shape == (n,)
    assert t.observations.dtype.names == ("achieved_goal", "desired_goal", "observation")
    # Slow reference: rows laid end to end, next_observations one step on, inside each episode.
    start = 0
    for ep in episodes:
        T = len(ep.rewards)
        for key in ("achieved_goal", "desired_goal", "observation"):
            np.testing.assert_array_equal(t.observations[key][start : start + T], ep.observations[key][:-1])
            np.testing.assert_array_equal(t.next_observations[key][start : start + T], ep.observations[key][1:])
        start += T
    assert list(t.lengths) == [len(ep.rewards) for ep in episodes]
    assert t.rewards[t.steps_to_end == 0].tolist() == [100.0, 100.0]


def test_as_records_refuses_ragged_keys() -> None:
    with pytest.raises(InvalidParameterError, match="one length for every key"):
        as_records({"a": np.zeros((3, 2)), "b": np.zeros((2, 1))})
    plain = np.zeros((4, 2))
    assert as_records(plain) is plain


def test_cli_build_show_verify(r2_minari_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from r2wrap.cli.main import main

    assert main(["datasets", "build", "robotics/FetchReach-v4", "--episodes", "2", "--no-progress"]) == 0
    assert f"wrote {REACH}" in capsys.readouterr().out
    assert main(["datasets", "show", REACH]) == 0
    shown = capsys.readouterr().out
    assert "Dict('achieved_goal': Box(-inf, inf, (3,), float64)" in shown and "gymnasium-robotics==" in shown
    assert main(["datasets", "verify", REACH]) == 0
    verified = capsys.readouterr().out
    assert "ok    content sha256" in verified and "ok    spaces" in verified and f"{REACH}: verified" in verified
