"""`r2wrap.testing.assert_relabelled` on TorchRL buffers filled by a real collector."""

from __future__ import annotations

import functools

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.collectors import Collector  # noqa: E402
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer  # noqa: E402
from torchrl.envs import SerialEnv  # noqa: E402

from r2wrap import RewardRelabelWrapper  # noqa: E402
from r2wrap.testing import TaggedEnv, assert_relabelled  # noqa: E402
from r2wrap.testing.relabelled import RelabelAssertionError  # noqa: E402
from r2wrap.torchrl import R2ReplayBuffer, wrap_env  # noqa: E402

PATTERNS = ([3, None, 5], [None, 2, 6])


def tagged(env_id: int, success_at: list[int | None]) -> object:
    inner = TaggedEnv(success_at=success_at, max_episode_steps=6, env_id=env_id, terminate_on_success=True)
    return wrap_env(RewardRelabelWrapper(inner, gamma=0.95))


def truth() -> list[TaggedEnv]:
    return [TaggedEnv(success_at=p, max_episode_steps=6, env_id=i) for i, p in enumerate(PATTERNS)]


def fill(rb: object, frames: int = 84) -> None:
    makers = [functools.partial(tagged, i, p) for i, p in enumerate(PATTERNS)]
    collector = Collector(SerialEnv(2, makers), None, frames_per_batch=14, total_frames=frames)
    for batch in collector:
        rb.extend(batch)  # type: ignore[attr-defined]
    collector.shutdown()


def test_r2_buffer_filled_by_a_collector_passes_the_reference() -> None:
    rb = R2ReplayBuffer(capacity=30, horizon=2, gamma=0.95, bonus=10.0, schedule_kwargs=dict(adaptive=False))
    fill(rb)  # 84 frames into a ring of 30: overwritten steps are skipped
    checked = assert_relabelled(rb, env=truth(), horizon=2, bonus=10.0)
    assert checked.transitions == 30 and checked.successful > 0 and checked.bonus_transitions > 0


def test_a_plain_buffer_without_r2_fails_the_reference() -> None:
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(200))
    fill(rb, frames=28)
    with pytest.raises(RelabelAssertionError, match="wrong reward"):
        assert_relabelled(rb, env=truth(), horizon=2, bonus=10.0)
    assert assert_relabelled(rb, env=truth(), horizon=2, bonus=0.0).successful > 0  # raw rewards: b = 0


def test_a_missing_observation_key_is_named() -> None:
    rb = R2ReplayBuffer(capacity=30, horizon=2, gamma=0.95, bonus=10.0)
    fill(rb, frames=14)
    with pytest.raises(Exception, match="`obs_key` 'pixels' is not a key of the stored transitions"):
        assert_relabelled(rb, env=truth(), horizon=2, bonus=10.0, obs_key="pixels")


def test_the_reference_catches_a_wrong_bonus_in_the_r2_buffer() -> None:
    rb = R2ReplayBuffer(capacity=30, horizon=2, gamma=0.95, bonus=10.0, schedule_kwargs=dict(adaptive=False))
    fill(rb)
    with pytest.raises(RelabelAssertionError, match=r"storage\[\d+\]"):
        assert_relabelled(rb, env=truth(), horizon=2, bonus=5.0)
