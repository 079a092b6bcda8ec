"""Online successes in the BC learners' own demo buffer (STIR², SAC-BC with ``success_store=K``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer

from r2wrap.baselines import SACBC, STIR2, build
from r2wrap.baselines._buffers import R2NStepPairReturnReplayBuffer, SuccessRecordingReplayBuffer
from r2wrap.baselines._toy import toy_demos
from r2wrap.errors import InvalidParameterError
from r2wrap.sb3 import EpisodeCutCallback
from r2wrap.testing.envs import TaggedEnv
from r2wrap.wrapper import RewardRelabelWrapper
from tests._online_episodes import Online

FIXED = {"adaptive": False, "decay": False}


@pytest.fixture(autouse=True)
def _one_torch_thread():
    before = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(before)


def _env() -> RewardRelabelWrapper:
    return RewardRelabelWrapper(TaggedEnv(success_at=[3, None], max_episode_steps=5), horizon=2, gamma=0.95)


def _stir2(cap: int, **kw: object) -> STIR2:
    model = STIR2("MlpPolicy", _env(), gamma=0.95, learning_starts=10, demo_batch_size=4, success_store=cap,
                  replay_buffer_kwargs={"horizon": 2, "bonus": 5.0, "schedule_kwargs": FIXED},
                  policy_kwargs={"net_arch": [8]}, seed=0, **kw)  # fmt: skip
    model.add_demonstrations(toy_demos(2, 3), horizon=2)
    return model


def test_stir2_moves_only_its_successes_into_the_demo_buffer_with_r2_labels_and_returns() -> None:
    model = _stir2(20)
    online = Online(model.replay_buffer)
    for kind, length in (("success", 4), ("failure", 3), ("truncated", 3), ("abandoned", 2), ("success", 3)):
        online.run(kind, length)
    model._sample_demos(4)  # before each demo sample, the successes since the last one come in
    store = model.demo_buffer
    assert isinstance(store, R2NStepPairReturnReplayBuffer) and store.size() == 6 + 7
    rows = slice(6, 13)
    assert store.observations[rows, 0, 0].tolist() == [101] * 4 + [105] * 3
    assert store.rewards[rows, 0].tolist() == [0, 5, 5, 100, 5, 5, 100]  # R² on the last L = 2 non-final steps
    assert store.steps_to_end[rows, 0].tolist() == [-1, 2, 1, 0, 2, 1, 0]
    g = 0.95
    want = [100 * g**3 + 5 * g**2 + 5 * g, 100 * g**2 + 5 * g + 5, 100 * g + 5, 100]  # the stored returns-to-go
    np.testing.assert_allclose(store.returns_base[6:10, 0] + 5 * store.returns_bonus[6:10, 0], want, rtol=1e-6)
    assert store.schedule is model.replay_buffer.schedule and model.replay_buffer.schedule.episodes == 4
    np.testing.assert_array_equal(store.observations[:6, 0], toy_demos(2, 3).observations)  # the demos as written


def test_stir2_evicts_the_oldest_online_successes_and_keeps_the_demos() -> None:
    model = _stir2(7)
    online = Online(model.replay_buffer)
    for _ in range(3):
        online.run("success", 3)
        model._sample_demos(4)  # as in training: a demo sample after every step
    store, shelf = model.demo_buffer, model.demo_successes.shelf
    assert (shelf.admitted, shelf.evicted, shelf.size) == (3, 1, 6)
    assert store.size() == 12 and store.observations[6:12, 0, 0].tolist() == [102] * 3 + [103] * 3
    np.testing.assert_array_equal(store.observations[:6, 0], toy_demos(2, 3).observations)


def test_sac_bc_records_with_a_plain_buffer_and_clones_its_successes_raw() -> None:
    model = SACBC("MlpPolicy", _env(), learning_starts=10, demo_batch_size=4, success_store=30,
                  policy_kwargs={"net_arch": [8]}, seed=0)  # fmt: skip
    assert type(model.replay_buffer) is SuccessRecordingReplayBuffer
    model.add_demonstrations(toy_demos(1, 3))
    online = Online(model.replay_buffer)
    online.run("failure", 2)
    online.run("success", 4)
    np.random.seed(0)
    batch = model._sample(8)
    assert model.demo_buffer.size() == 7 and model.demo_buffer.rewards[3:7, 0].tolist() == [0, 0, 0, 100]
    demo = batch.observations[batch.is_demo.reshape(-1)]
    assert len(demo) == 4 and set(demo[:, 2].tolist()) <= {0.0, 7.0}  # BC rows: the demo and the success


def test_success_store_off_leaves_the_learners_buffers_as_they_were() -> None:
    stir2, bc = _stir2(0), SACBC("MlpPolicy", _env(), policy_kwargs={"net_arch": [8]})
    assert stir2.demo_successes is None and stir2.replay_buffer.success_recorder is None
    assert type(bc.replay_buffer) is ReplayBuffer and bc.demo_successes is None


def test_model_save_and_load_keep_the_successes_in_the_demo_buffer(tmp_path: Path) -> None:
    model = _stir2(9)
    model.learn(40, callback=EpisodeCutCallback())  # every other episode succeeds on step 3
    shelf = model.demo_successes.shelf
    assert shelf.admitted >= 3 and shelf.size == 9
    model.save(tmp_path / "m.zip")
    loaded = STIR2.load(tmp_path / "m.zip", env=_env())
    assert loaded.replay_buffer.success_recorder is not None and loaded.replay_buffer.success_recorder.cap == 9
    a, b = model.demo_buffer, loaded.demo_buffer
    for k in ("observations", "actions", "rewards", "dones", "returns_base", "steps_to_end"):
        np.testing.assert_array_equal(getattr(b, k)[: a.size()], getattr(a, k)[: a.size()], err_msg=k)
    before = loaded.demo_successes.shelf.admitted
    loaded.learn(20, reset_num_timesteps=False, callback=EpisodeCutCallback())
    assert loaded.demo_successes.shelf.admitted > before and loaded.demo_successes.shelf.size == 9
    np.testing.assert_array_equal(loaded.demo_buffer.observations[:6, 0], toy_demos(2, 3).observations)


@pytest.mark.parametrize("method", ["r2", "bc", "stir2"])
def test_success_store_is_a_recipe_key_of_the_demo_store_methods(method: str) -> None:
    hyper = {"net_arch": [8], "learning_starts": 10, "batch_size": 8, "success_store": 12}
    model, callbacks = build(method, _env(), demos=toy_demos(2, 3), seed=0, hyper=hyper)
    model.learn(30, callback=[*callbacks, EpisodeCutCallback()])
    if method == "r2":
        assert model.replay_buffer.success_store == 12 and model.replay_buffer.success_size() > 0
    else:
        assert model.demo_successes.shelf.cap == 12 and model.demo_successes.shelf.size > 0


def test_success_store_is_refused_where_it_cannot_work() -> None:
    with pytest.raises(InvalidParameterError, match="success_store"):
        build("sail", _env(), demos=toy_demos(2, 3), seed=0, hyper={"success_store": 10})
    with pytest.raises(InvalidParameterError, match="success_store"):
        build("r2", _env(), demos=toy_demos(2, 3), seed=0, hyper={"success_store": 10, "demo_fraction": 0.0})
    with pytest.raises(InvalidParameterError, match="success_store"):
        build("stir2", _env(), demos=toy_demos(2, 3), seed=0, hyper={"success_store": -3})
