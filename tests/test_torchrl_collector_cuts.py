"""A new TorchRL collector resets its envs mid-episode: the running episode is abandoned, never joined."""

from __future__ import annotations

import warnings
from typing import Any

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.collectors import Collector  # noqa: E402
from torchrl.envs import InitTracker  # noqa: E402

from r2wrap import RewardRelabelWrapper  # noqa: E402
from r2wrap.testing.envs import TaggedEnv  # noqa: E402
from r2wrap.torchrl import R2ReplayBuffer, wrap_env  # noqa: E402

# One env: each episode succeeds on its 3rd step (R = 100, terminated). The first collector stops after
# 2 steps of episode 0; the second resets the env and collects episode 1 whole.
# L = 3: joined to episode 1, episode 0's last step would be within L of the success and get b = 5.
WANT = [0, 0, 5, 5, 100]  # episode 0's two steps keep their rewards; episode 1 gets b = 5 before its success


def gym_env() -> Any:
    return RewardRelabelWrapper(TaggedEnv(success_at=3), terminate_on_success=True, gamma=0.95)


def buffer() -> R2ReplayBuffer:
    return R2ReplayBuffer(
        capacity=20, gamma=0.95, horizon=3, bonus=5.0, schedule_kwargs=dict(adaptive=False, decay=False)
    )


def collect(env: Any, rb: R2ReplayBuffer, frames: int) -> None:
    collector = Collector(env, None, frames_per_batch=frames, total_frames=frames)
    for batch in collector:
        rb.extend(batch)
    collector.shutdown()


@pytest.fixture(autouse=True)
def _quiet() -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def test_abandon_running_episodes_before_a_new_collector_keeps_the_episodes_apart() -> None:
    env = wrap_env(gym_env(), step_counter=False)  # no step count: the batch cannot say it restarted
    rb = buffer()
    collect(env, rb, 2)
    assert rb.abandon_running_episodes() == 1  # the new collector's reset abandons episode 0
    collect(env, rb, 3)
    assert rb.labelled_rewards().tolist() == WANT
    assert (rb.abandoned_episodes, rb.finished_episodes, rb.relabelled_episodes) == (1, 1, 1)
    assert rb.schedule.state_dict()["recent"] == [True]  # ζ does not record the abandoned one
    assert rb.abandon_running_episodes() == 0  # nothing running after a success


def test_a_step_count_tells_the_buffer_of_the_new_collectors_reset() -> None:
    env = wrap_env(gym_env())  # StepCounter: step_count is 0 on the reset step
    rb = buffer()
    collect(env, rb, 2)
    collect(env, rb, 3)
    assert rb.labelled_rewards().tolist() == WANT
    assert (rb.abandoned_episodes, rb.finished_episodes) == (1, 1)


def test_an_init_tracker_tells_the_buffer_of_the_new_collectors_reset() -> None:
    env = wrap_env(gym_env(), step_counter=False)
    env.append_transform(InitTracker())  # is_init: True on the reset step
    rb = buffer()
    collect(env, rb, 2)
    collect(env, rb, 3)
    assert rb.labelled_rewards().tolist() == WANT
    assert (rb.abandoned_episodes, rb.finished_episodes) == (1, 1)


def test_abandoned_count_survives_a_save_and_load() -> None:
    env = wrap_env(gym_env(), step_counter=False)
    rb = buffer()
    collect(env, rb, 2)
    state = rb.state_dict()
    resumed = buffer()
    resumed.load_state_dict(state)
    assert resumed.abandon_running_episodes() == 1  # the resumed run resets its envs
    collect(env, resumed, 3)
    assert resumed.labelled_rewards().tolist() == WANT
    assert resumed.abandoned_episodes == 1
