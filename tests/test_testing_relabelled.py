"""assert_relabelled on every kind of source, and that it catches each kind of wrong label."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from r2wrap import EpisodeRelabeler, relabel_rewards
from r2wrap.errors import InvalidParameterError
from r2wrap.testing import (
    RelabelAssertionError,
    TaggedEnv,
    assert_relabelled,
    episode_truth,
    make_tagged_vec_env,
    reference_bonuses,
    reference_rewards,
    tagged_envs,
)
from r2wrap.transitions import Transitions

ENV = TaggedEnv(success_at=[3, None, 5], max_episode_steps=4)  # episodes: S(3), F(4), F(4: 5 > limit)


def tagged(env: TaggedEnv, lengths: list[int]) -> np.ndarray:
    return np.array([[env.env_id, k, t] for k, n in enumerate(lengths) for t in range(n)], dtype=np.float32)


def arrays(horizon: int = 2, bonus: float = 10.0) -> dict[str, np.ndarray]:
    lengths, success = [3, 4, 4], [True, False, False]
    raw = np.zeros(sum(lengths))
    raw[2] = 100.0
    return {
        "observations": tagged(ENV, lengths),
        "rewards": relabel_rewards(raw, success, horizon, bonus, lengths=lengths),
    }


def test_reference_rewards_by_hand() -> None:
    assert reference_rewards(episode_truth(ENV, 0), horizon=1, bonus=3.0) == [0.0, 3.0, 100.0]
    assert reference_rewards(episode_truth(ENV, 0), horizon=9, bonus=3.0, mode="replace") == [3.0, 3.0, 100.0]
    assert reference_rewards(episode_truth(ENV, 2), horizon=9, bonus=3.0) == [0.0] * 4


def test_arrays_pass_and_count() -> None:
    checked = assert_relabelled(arrays(), env=ENV, horizon=2, bonus=10.0)
    assert (checked.transitions, checked.episodes, checked.successful, checked.bonus_transitions) == (11, 3, 1, 2)


@pytest.mark.parametrize(
    ("index", "value", "why"),
    [
        (2, 99.0, "final reward changed"),
        (1, 0.0, "bonus missing"),
        (0, 0.0, "bonus missing at L steps before the end"),
        (5, 10.0, "bonus on a failed episode"),
        (10, 10.0, "bonus on a truncated episode's final step"),
    ],
)
def test_each_wrong_label_is_caught(index: int, value: float, why: str) -> None:
    data = arrays()
    data["rewards"][index] = value
    with pytest.raises(RelabelAssertionError, match=rf"1 of 11 .*\n  transition {index} ") as info:
        assert_relabelled(data, env=ENV, horizon=2, bonus=10.0)
    assert f"expected {reference_value(index):g}" in str(info.value), why


def reference_value(index: int) -> float:
    return float(arrays()["rewards"][index])


def test_running_episode_must_stay_raw() -> None:
    env = TaggedEnv(success_at=4, max_episode_steps=10)
    obs = tagged(env, [3])  # steps 0..2 of an episode that will succeed at step 4
    assert assert_relabelled({"observations": obs, "rewards": np.zeros(3)}, env=env, horizon=2, bonus=5.0).running == 1
    with pytest.raises(RelabelAssertionError, match="still running"):
        assert_relabelled({"observations": obs, "rewards": np.array([0, 5, 5.0])}, env=env, horizon=2, bonus=5.0)


def test_a_later_episode_without_the_final_step_means_abandoned() -> None:
    # Storage keeps the newest steps, so an episode whose final step is missing while a later episode
    # is stored was abandoned by a reset: raw rewards, no bonus.
    env = TaggedEnv(success_at=3, max_episode_steps=10)
    obs = np.array([[0, 0, 1], [0, 1, 0]], dtype=np.float32)
    checked = assert_relabelled({"observations": obs, "rewards": [0.0, 0.0]}, env=env, horizon=2, bonus=5.0)
    assert (checked.ended, checked.abandoned, checked.running) == (0, 1, 1)
    with pytest.raises(RelabelAssertionError, match=r"step 1 of an abandoned .*reward 5, expected 0"):
        assert_relabelled({"observations": obs, "rewards": [5.0, 0.0]}, env=env, horizon=2, bonus=5.0)


def test_bonus_one_step_too_early_is_caught() -> None:
    data = arrays(horizon=1)
    data["rewards"][0] = 10.0  # L + 1 steps before the end
    with pytest.raises(RelabelAssertionError, match="transition 0 .*reward 10, expected 0"):
        assert_relabelled(data, env=ENV, horizon=1, bonus=10.0)


def test_mode_replace() -> None:
    env = TaggedEnv(success_at=2, max_episode_steps=3)
    obs = tagged(env, [2])
    assert_relabelled({"observations": obs, "rewards": [7.0, 100.0]}, env=env, horizon=3, bonus=7.0, mode="replace")


def test_transitions_metadata_is_checked() -> None:
    data = arrays()
    n = len(data["rewards"])
    ste = np.array([2, 1, 0, 3, 2, 1, 0, 3, 2, 1, 0])
    succ = np.array([True] * 3 + [False] * 8)
    z = np.zeros((n, 3), np.float32)
    t = Transitions(data["observations"], z, data["rewards"], z, z[:, 0] > 0, z[:, 0] > 0, ste, succ, succ)
    assert_relabelled(t, env=ENV, horizon=2, bonus=10.0)
    bad = Transitions(data["observations"], z, data["rewards"], z, z[:, 0] > 0, z[:, 0] > 0, ste[::-1], succ, succ)
    with pytest.raises(RelabelAssertionError, match="steps_to_end"):
        assert_relabelled(bad, env=ENV, horizon=2, bonus=10.0)
    with pytest.raises(RelabelAssertionError, match="success True, expected False"):
        assert_relabelled({**data, "success": ~succ}, env=ENV, horizon=2, bonus=10.0)


def test_episode_relabeler_episodes() -> None:
    rl = EpisodeRelabeler(2, horizon=2, bonus=10.0, adaptive=False, decay=False)
    envs = [TaggedEnv(success_at=[3, None], max_episode_steps=4, env_id=i) for i in range(2)]
    obs = np.stack([e.reset(seed=0)[0] for e in envs])
    for _ in range(12):
        steps = [e.step(np.zeros(1)) for e in envs]
        succ = [s[4]["success"] for s in steps]
        rl.push_batch(
            rewards=[100.0 * x for x in succ],
            terminated=succ,
            truncated=[s[3] for s in steps],
            success=succ,
            obs=obs,
        )
        obs = np.stack([e.reset()[0] if s[3] or x else s[0] for e, s, x in zip(envs, steps, succ, strict=True)])
    episodes = rl.pop()
    checked = assert_relabelled(episodes, env=envs, horizon=2, bonus=10.0)
    assert checked.successful == 4 and checked.running == 0
    episodes[0].rewards[0] = 0.0
    with pytest.raises(RelabelAssertionError, match=r"episodes\[0\] step 0"):
        assert_relabelled(episodes, env=envs, horizon=2, bonus=10.0)


def test_bonus_as_mapping_and_function() -> None:
    data = arrays(bonus=4.0)
    assert_relabelled(data, env=ENV, horizon=2, bonus={(0, 0): 4.0, (0, 1): 0.0, (0, 2): 0.0})
    assert_relabelled(data, env=ENV, horizon=2, bonus=lambda env_id, episode: 4.0)
    with pytest.raises(InvalidParameterError, match=r"no entry for \(env_id, episode\) = \(0, 0\)"):
        assert_relabelled(data, env=ENV, horizon=2, bonus={})


def test_reference_bonuses_by_hand() -> None:
    envs = [
        TaggedEnv(success_at=2, max_episode_steps=5, env_id=0),
        TaggedEnv(success_at=None, max_episode_steps=2, env_id=1),
    ]
    per_episode, now = reference_bonuses(envs, 4, bonus=10.0, window=2)
    # step 2: both end (S, F) with zeta 0 -> 10 each; step 4: both end with zeta .5 -> 5
    assert per_episode == {(0, 0): 10.0, (1, 0): 0.0, (0, 1): 5.0, (1, 1): 0.0}
    assert now == 5.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"horizon": 0}, r"`horizon` \(L\) should be an integer >= 1. Received 0"),
        ({"bonus": -1.0}, "`bonus` should be a finite number >= 0, a mapping or a function. Received -1.0"),
        ({"mode": "mul"}, "`mode` should be one of .*Received 'mul'"),
        ({"env": 3}, "`env` should be a TaggedEnv.*Received 3"),
        ({"env": TaggedEnv(env_id=5)}, "env_id 0, not among \\[5\\]"),
    ],
)
def test_bad_arguments(kwargs: dict[str, Any], match: str) -> None:
    args: dict[str, Any] = {"env": ENV, "horizon": 2, "bonus": 10.0, **kwargs}
    with pytest.raises(InvalidParameterError, match=match):
        assert_relabelled(arrays(), **args)


def test_untagged_source() -> None:
    with pytest.raises(InvalidParameterError, match="should hold TaggedEnv observations"):
        assert_relabelled({"observations": np.full((2, 3), 0.5), "rewards": [0, 0]}, env=ENV, horizon=1, bonus=1.0)
    with pytest.raises(InvalidParameterError, match="should have `observations` and `rewards`"):
        assert_relabelled(object(), env=ENV, horizon=1, bonus=1.0)
    with pytest.raises(InvalidParameterError, match="past the end"):
        assert_relabelled({"observations": [[0, 0, 7]], "rewards": [0]}, env=ENV, horizon=1, bonus=1.0)


# -- tagged vector envs ---------------------------------------------------------------------------


@pytest.mark.parametrize("backend", ["sb3", "gymnasium"])
def test_tagged_vec_env_ids_and_patterns(backend: str) -> None:
    venv = make_tagged_vec_env(3, patterns=[1, 2, None], max_episode_steps=3, backend=backend)
    envs = tagged_envs(venv)
    assert sorted(envs) == [0, 1, 2] and [envs[i].success_at for i in range(3)] == [1, 2, None]
    obs = venv.reset() if backend == "sb3" else venv.reset(seed=0)[0]
    assert obs[:, 0].tolist() == [0.0, 1.0, 2.0]
    venv.close()


def test_tagged_vec_env_bad_arguments() -> None:
    with pytest.raises(InvalidParameterError, match="`n_envs` should be an integer >= 1. Received 0"):
        make_tagged_vec_env(0)
    with pytest.raises(InvalidParameterError, match="`backend` should be one of .*Received 'jax'"):
        make_tagged_vec_env(1, backend="jax")
    with pytest.raises(
        InvalidParameterError, match=r"`patterns` should hold one success pattern per env \(2\). Received 1"
    ):
        make_tagged_vec_env(2, patterns=[3])
    with pytest.raises(InvalidParameterError, match="two TaggedEnv with env_id=0"):
        tagged_envs([TaggedEnv(), TaggedEnv()])
    with pytest.raises(InvalidParameterError, match="only TaggedEnv"):
        tagged_envs([gym.make("CartPole-v1")])


def test_dict_observations() -> None:
    env = TaggedEnv(success_at=2, observation_key="observation")
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"observation"} and env.observation_space.contains(obs)
    data = {"observations": {"observation": tagged(env, [2])}, "rewards": [5.0, 100.0]}
    assert_relabelled(data, env=env, horizon=1, bonus=5.0)
    with pytest.raises(InvalidParameterError, match="`obs_key` 'x'"):
        assert_relabelled(data, env=env, horizon=1, bonus=5.0, obs_key="x")


# -- the pytest plugin's fixtures --------------------------------------------------------------


def test_plugin_fixtures(r2_tagged_env: Any, r2_tagged_vec_env: Any, r2_minari_path: Any) -> None:
    import os

    env = r2_tagged_env(success_at=2)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert env.step(env.action_space.sample())[1:3] == (100.0, True)
    assert r2_tagged_env(r2=False).unwrapped is not None
    venv = r2_tagged_vec_env(n_envs=3, backend="gymnasium")
    assert venv.num_envs == 3
    assert os.environ["MINARI_DATASETS_PATH"] == str(r2_minari_path) and r2_minari_path.is_dir()


def test_testing_tools_work_without_sb3() -> None:
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['stable_baselines3'] = None; sys.modules['torch'] = None\n"
        "from r2wrap.errors import DependencyNotInstalled\n"
        "from r2wrap.testing import check_env, make_tagged_vec_env, assert_relabelled\n"
        "import r2wrap.testing.plugin\n"
        "venv = make_tagged_vec_env(2, backend='gymnasium')\n"
        "try:\n    make_tagged_vec_env(2)\nexcept DependencyNotInstalled as e:\n    print('hint:', e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "hint:" in out and "pip install" in out


@pytest.mark.parametrize("autoreset_mode", ["SameStep", "NextStep"])
def test_episode_relabeler_on_a_gymnasium_vector_env(autoreset_mode: str) -> None:
    """A learner of one's own on ``SyncVectorEnv``: push each real transition, check every episode."""
    # r2=False: the loop's own EpisodeRelabeler does the relabelling, so the bare tagged env in R² form:
    # reward 1 on success, which ends the episode.
    venv = make_tagged_vec_env(
        3,
        patterns=[[2, None], 3, None],
        max_episode_steps=4,
        backend="gymnasium",
        autoreset_mode=autoreset_mode,
        r2=False,
        terminate_on_success=True,
    )
    rl = EpisodeRelabeler(3, horizon=2, bonus=0.5, adaptive=False, decay=False, success_reward=1.0)
    obs, _ = venv.reset(seed=0)
    skip = np.zeros(3, dtype=bool)  # NextStep: the step after an end only resets that sub-env
    for _ in range(20):
        next_obs, rewards, terminated, truncated, infos = venv.step(venv.action_space.sample())
        if autoreset_mode == "SameStep" and "final_info" in infos:  # the ended sub-envs' infos are there
            success = np.where(terminated | truncated, infos["final_info"].get("success", False), infos["success"])
        else:
            success = infos["success"]
        for i in np.flatnonzero(~skip):
            rl.push(
                int(i),
                reward=float(rewards[i]),
                terminated=bool(terminated[i]),
                truncated=bool(truncated[i]),
                success=bool(success[i]),
                obs=obs[i],
            )
        skip = (terminated | truncated) if autoreset_mode == "NextStep" else np.zeros(3, dtype=bool)
        obs = next_obs
    checked = assert_relabelled(rl.pop(), env=venv, horizon=2, bonus=0.5, success_reward=1.0)
    assert checked.successful >= 5 and checked.episodes > checked.successful
    venv.close()
