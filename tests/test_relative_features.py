"""Meta-World's goal-relative features (``relative_features=True``) and the demos fitted to them."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("metaworld")

from r2wrap.datasets import fit_to_env
from r2wrap.errors import InvalidParameterError, SpaceMismatchError
from r2wrap.tasks import make_env
from r2wrap.tasks.metaworld.env import MetaWorldTask
from r2wrap.transitions import Transitions


def _reference(raw: np.ndarray) -> np.ndarray:
    """One observation at a time, written out: hand 0:3, object 4:7, goal 36:39."""
    out = []
    for o in np.asarray(raw, np.float64):
        hand, obj, goal = o[0:3], o[4:7], o[36:39]
        d = [goal - hand, goal - obj, obj - hand]
        out.append(np.concatenate([o, *d, [np.sqrt((v * v).sum()) for v in d]]))
    return np.array(out, np.float32)


@pytest.mark.parametrize("task", ["reach-v3", "drawer-close-v3"])
def test_the_features_are_the_raw_observation_extended_by_the_three_differences_and_lengths(task: str) -> None:
    plain, ext = make_env(task, seed=3), make_env(task, seed=3, relative_features=True)
    assert ext.observation_space.shape == (51,) and plain.observation_space.shape == (39,)
    raw, _ = plain.reset()
    got, _ = ext.reset()
    rows_raw, rows_ext = [raw], [got]
    for _ in range(20):
        a = plain.action_space.sample()
        rows_raw.append(plain.step(a)[0])
        rows_ext.append(ext.step(a)[0])
    raw_arr, ext_arr = np.array(rows_raw), np.array(rows_ext)
    np.testing.assert_array_equal(ext_arr[:, :39], raw_arr)  # the same episode, the raw part untouched
    np.testing.assert_allclose(ext_arr, _reference(raw_arr), rtol=0, atol=1e-6)
    assert all(ext.observation_space.contains(o) for o in ext_arr)
    # the batch form equals the step form
    np.testing.assert_array_equal(ext.unwrapped.extend_observations(raw_arr), ext_arr)


def test_on_reach_the_goal_minus_hand_feature_gives_metaworlds_success_distance() -> None:
    # Meta-World's reach distance is from the fingers' centre (tcp_center), 4.5 cm below the
    # observed hand position: |(goal - hand) + (0, 0, 0.045)| is the distance success reads.
    env = make_env("reach-v3", seed=0, relative_features=True)
    obs, _ = env.reset()
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
        sawyer = env.unwrapped.sawyer
        np.testing.assert_allclose(obs[48], np.linalg.norm(obs[36:39] - obs[0:3]), atol=1e-6)
        reach = np.linalg.norm(sawyer.tcp_center - sawyer._target_pos)
        np.testing.assert_allclose(np.linalg.norm(obs[39:42] + np.array([0.0, 0.0, 0.045])), reach, atol=2e-3)


def test_bad_values_are_refused_with_a_named_error() -> None:
    with pytest.raises(InvalidParameterError, match="relative_features"):
        MetaWorldTask("reach-v3", relative_features="yes")  # type: ignore[arg-type]
    env = MetaWorldTask("reach-v3", relative_features=True)
    with pytest.raises(InvalidParameterError, match="39 numbers"):
        env.extend_observations(np.zeros((4, 51), np.float32))


def _demos(obs_dim: int, n: int = 6) -> Transitions:
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(n, obs_dim)).astype(np.float32)
    nxt = rng.normal(size=(n, obs_dim)).astype(np.float32)
    z = np.zeros(n, bool)
    return Transitions(obs, np.zeros((n, 4), np.float32), np.zeros(n), nxt, z, z, np.arange(n)[::-1].copy(), z, ~z)


def test_fit_to_env_extends_raw_demos_and_leaves_the_rest_to_the_buffers_check() -> None:
    from stable_baselines3.common.buffers import ReplayBuffer

    from r2wrap.sb3 import add_demonstrations

    ext = make_env("reach-v3", seed=0, relative_features=True)
    raw = _demos(39)
    fitted = fit_to_env(raw, ext)
    assert fitted.observations.shape == (6, 51)
    np.testing.assert_allclose(fitted.observations, _reference(raw.observations), atol=1e-6)
    np.testing.assert_allclose(fitted.next_observations, _reference(raw.next_observations), atol=1e-6)
    np.testing.assert_array_equal(fitted.actions, raw.actions)
    assert fit_to_env(fitted, ext) is fitted  # already in the env's form
    assert fit_to_env(raw, make_env("reach-v3", seed=0)) is raw  # the plain env: untouched
    for env in (ext, make_env("reach-v3", seed=0)):  # the env's extension refuses what is not raw
        with pytest.raises(InvalidParameterError, match="39 numbers"):
            fit_to_env(_demos(7), env)
    import gymnasium as gym

    pendulum = gym.make("Pendulum-v1")  # no extension: the demos stay, and the buffer names the mismatch
    wrong = fit_to_env(_demos(7), pendulum)
    assert wrong.observations.shape == (6, 7)
    buffer = ReplayBuffer(50, pendulum.observation_space, gym.spaces.Box(-1, 1, (4,)))
    with pytest.raises(SpaceMismatchError, match=r"observations \(7,\) vs the buffer's \(3,\)"):
        add_demonstrations(buffer, wrong, relabel=False)


def test_r2wrap_train_extends_the_shipped_demos_and_records_the_option(tmp_path) -> None:
    pytest.importorskip("stable_baselines3")
    import yaml
    from stable_baselines3 import SAC

    from r2wrap.cli.main import main

    run = tmp_path / "run"
    argv = ["train", "metaworld/reach-v3", "--method", "stir2", "--demos", "r2wrap/metaworld-reach-v3/expert-v0",
            "--set", "demo_episodes=2", "--set", "learning_starts=50", "--steps", "100",
            "--env-option", "relative_features=true", "--run-dir", str(run), "--no-progress",
            "--eval-every", "100", "--eval-episodes", "1"]  # fmt: skip
    assert main(argv) == 0
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["options"]["env_options"] == {"relative_features": True}
    model = SAC.load(run / "model.zip", device="cpu")
    assert model.observation_space.shape == (51,)
