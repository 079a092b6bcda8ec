"""``r2wrap.sb3._batches.cat_samples``: online rows first, then demo rows, field by field."""

from __future__ import annotations

import pytest
import torch as th
from stable_baselines3.common.type_aliases import DictReplayBufferSamples, ReplayBufferSamples

from r2wrap.errors import R2Error
from r2wrap.sb3._batches import cat_samples


def _tagged(n: int, start: int) -> th.Tensor:
    return th.arange(start, start + n, dtype=th.float32).reshape(n, 1)


def test_dict_observations_join_key_by_key_and_keep_row_order() -> None:
    def sample(n: int, start: int) -> DictReplayBufferSamples:
        obs = {"observation": _tagged(n, start), "goal": _tagged(n, start) + 100}
        return DictReplayBufferSamples(obs, _tagged(n, start), obs, _tagged(n, start), _tagged(n, start))

    joined = cat_samples(sample(2, 0), sample(3, 10))
    assert joined.observations["observation"].reshape(-1).tolist() == [0, 1, 10, 11, 12]
    assert joined.observations["goal"].reshape(-1).tolist() == [100, 101, 110, 111, 112]
    assert joined.rewards.reshape(-1).tolist() == [0, 1, 10, 11, 12]


def test_a_field_only_one_sample_has_is_refused() -> None:
    a = ReplayBufferSamples(*(_tagged(2, 0) for _ in range(5)), discounts=None)
    b = ReplayBufferSamples(*(_tagged(1, 5) for _ in range(5)), discounts=_tagged(1, 5))
    with pytest.raises(R2Error, match="differ in their fields"):
        cat_samples(a, b)
