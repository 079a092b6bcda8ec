"""add_demonstrations into TorchRL buffers: R² labels, a demo storage never overwritten, the demo share per batch."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from tensordict import TensorDict  # noqa: E402
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer  # noqa: E402

from r2wrap import InvalidParameterError, R2Error, SpaceMismatchError, relabel_rewards  # noqa: E402
from r2wrap.errors import NoDemonstrationsError  # noqa: E402
from r2wrap.torchrl import R2ReplayBuffer, add_demonstrations, wrap_env  # noqa: E402
from r2wrap.transitions import Transitions  # noqa: E402


def make_demos(lengths: list[int], kinds: list[str] | None = None) -> Transitions:
    """Episodes whose observation is [episode, step, 0]; kinds "success", "fail" (truncated) or "trunc_flag"."""
    kinds = kinds or ["success"] * len(lengths)
    obs, rew, term, trunc, ste, suc = [], [], [], [], [], []
    for k, (n, kind) in enumerate(zip(lengths, kinds, strict=True)):
        for t in range(n):
            last = t == n - 1
            obs.append([k, t, 0])
            rew.append(100.0 if last and kind == "success" else 0.0)
            term.append(last and kind == "success")
            trunc.append(last and kind != "success")
            ste.append(n - 1 - t)
            suc.append(kind != "fail")  # "trunc_flag": the data says success on a truncation
    o = np.array(obs, np.float32)
    n_all, step = len(rew), np.array([0, 1, 0], np.float32)
    return Transitions(o, np.full((n_all, 2), 0.5, np.float32), np.array(rew), o + step, np.array(term),
                       np.array(trunc), np.array(ste), np.array(suc), np.ones(n_all, bool))  # fmt: skip


def online(n: int, start: int = 1000) -> TensorDict:
    """n running (never-ending) online steps with observation [start + i, 0, 0]."""
    z = torch.zeros(n, 1, dtype=torch.bool)
    obs = torch.stack([torch.arange(start, start + n, dtype=torch.float32), torch.zeros(n), torch.zeros(n)], -1)
    return TensorDict({"observation": obs, "action": torch.zeros(n, 2), "next": {"observation": obs,
                       "reward": torch.zeros(n, 1), "done": z, "terminated": z, "truncated": z,
                       "is_success": z}}, [n])  # fmt: skip


def buffer(**kwargs: object) -> R2ReplayBuffer:
    opts: dict[str, object] = dict(capacity=8, horizon=2, gamma=0.95, bonus=10.0,
                                   schedule_kwargs=dict(adaptive=False, decay=False))  # fmt: skip
    opts.update(kwargs)
    return R2ReplayBuffer(**opts)  # type: ignore[arg-type]


def expected(t: Transitions, horizon: int, bonus: float, kinds: list[str]) -> list[float]:
    return relabel_rewards(t.rewards, [k == "success" for k in kinds], horizon, bonus, lengths=t.lengths).tolist()


def test_demo_labels_follow_relabel_rewards_and_truncation_is_never_a_success() -> None:
    kinds = ["success", "fail", "trunc_flag", "success"]
    t = make_demos([4, 3, 3, 1], kinds)
    rb = buffer()
    assert add_demonstrations(rb, t) == 11 == rb.num_demos
    assert rb.labelled_rewards(demos=True).tolist() == expected(t, 2, 10.0, kinds)
    d = rb.demos
    assert d is not None
    assert d["next", "terminated"].reshape(-1).tolist() == t.terminations.tolist()
    assert d["next", "truncated"].reshape(-1).tolist() == t.truncations.tolist()
    assert d["next", "reward"].reshape(-1).tolist() == t.rewards.tolist()  # raw in storage
    assert d["next", "is_success"].reshape(-1).sum().item() == 2


def test_relabel_false_writes_raw_rewards() -> None:
    t = make_demos([4])
    rb = buffer()
    add_demonstrations(rb, t, relabel=False)
    assert rb.labelled_rewards(demos=True).tolist() == [0, 0, 0, 100]


def test_demos_are_never_overwritten() -> None:
    t = make_demos([3, 4])
    rb = buffer(capacity=8)
    add_demonstrations(rb, t)
    before = rb.demos.clone()  # type: ignore[union-attr]
    for k in range(5):
        rb.extend(online(6, start=1000 + 6 * k))  # 30 online rows through a storage of 8
    assert len(rb) == 8 and rb.num_demos == 7
    assert (rb.demos == before).all()  # type: ignore[operator]
    assert rb.labelled_rewards(demos=True).tolist() == expected(t, 2, 10.0, ["success"] * 2)
    stored_obs = rb.storage[:8]["observation"][:, 0]
    assert (stored_obs >= 1000).all()  # the online storage never held a demo


@pytest.mark.parametrize("fraction", [0.0, 0.25, 0.5, 0.9, 1.0])
@pytest.mark.parametrize("n", [1, 7, 64, 65])
def test_exact_demo_share_in_every_batch(fraction: float, n: int) -> None:
    rb = buffer(capacity=50, demo_fraction=fraction)
    add_demonstrations(rb, make_demos([5, 6]))
    rb.extend(online(20))
    for _ in range(3):
        batch = rb.sample(n)
        assert batch.shape == (n,)
        assert int(batch["r2", "is_demo"].sum()) == round(n * fraction)
        # online rows first, then the demo rows, which carry index -1 (not rows of the online storage)
        flags = batch["r2", "is_demo"].reshape(-1)
        assert flags.tolist() == [False] * (n - round(n * fraction)) + [True] * round(n * fraction)
        assert ((batch["index"] == -1) == flags).all()


def test_demo_share_without_demos_or_without_online_rows_is_a_named_error() -> None:
    rb = buffer(demo_fraction=0.25)
    add_demonstrations(rb, make_demos([5]))
    with pytest.raises(R2Error, match="holds no online transitions yet and `demo_fraction`=0.25 asks for 12"):
        rb.sample(16)
    only_demos = buffer(demo_fraction=1.0)
    add_demonstrations(only_demos, make_demos([5]))
    assert only_demos.sample(16)["r2", "is_demo"].all()
    no_demos = buffer(demo_fraction=0.25)
    no_demos.extend(online(5))
    with pytest.raises(NoDemonstrationsError, match="asks for 4 demonstration rows per batch"):
        no_demos.sample(16)
    plain = buffer()  # demo_fraction=None: no demos is fine, all online; no online is fine, all demos
    plain.extend(online(5))
    assert not plain.sample(16)["r2", "is_demo"].any()


def test_demo_fraction_none_samples_demos_and_online_rows_alike() -> None:
    rb = buffer(capacity=100, demo_fraction=None, generator=torch.Generator().manual_seed(0))
    add_demonstrations(rb, make_demos([10, 10]))  # 20 demo rows
    rb.extend(online(80))
    share = np.mean([rb.sample(64)["r2", "is_demo"].float().mean().item() for _ in range(100)])
    assert 0.17 < share < 0.23  # 20 of 100 rows


def test_demo_bonus_follows_the_schedule() -> None:
    rb = R2ReplayBuffer(capacity=50, horizon=2, gamma=0.95, bonus=10.0, schedule_kwargs=dict(window=2, decay=False))
    add_demonstrations(rb, make_demos([3]))
    full = rb.schedule.value
    z = torch.zeros(1, 1, dtype=torch.bool)
    one = torch.ones(1, 1, dtype=torch.bool)
    step = TensorDict({"observation": torch.zeros(1, 3), "action": torch.zeros(1, 2), "next": {"reward":
                       torch.full((1, 1), 100.0), "done": one, "terminated": one, "truncated": z, "is_success": one,
                       "observation": torch.zeros(1, 3)}}, [1])  # fmt: skip
    rb.extend(step)  # one online success: ζ rises, the bonus falls, on the demos too
    assert rb.schedule.value < full
    assert rb.labelled_rewards(demos=True).tolist() == [pytest.approx(rb.schedule.value)] * 2 + [100.0]


def test_plain_torchrl_buffer_gets_fixed_labels() -> None:
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(20))
    t = make_demos([4, 2], ["success", "fail"])
    assert add_demonstrations(rb, t, horizon=2, gamma=0.95, bonus=10.0) == 6
    assert rb.storage[:6]["next", "reward"].reshape(-1).tolist() == [0, 10, 10, 100, 0, 0]


def test_matches_sb3_add_demonstrations_on_the_shipped_dataset() -> None:
    pytest.importorskip("minari")
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym
    from stable_baselines3.common.buffers import ReplayBuffer

    from r2wrap.datasets import load, to_transitions
    from r2wrap.sb3 import add_demonstrations as sb3_add

    ds = load("r2wrap/metaworld-reach-v3/expert-v0")
    t = to_transitions(ds, horizon=5, gamma=0.95)
    sb3 = ReplayBuffer(len(t), gym.spaces.Box(-np.inf, np.inf, (39,)), gym.spaces.Box(-1, 1, (4,)))
    sb3_add(sb3, t, horizon=5, gamma=0.95)
    want = sb3.rewards[: len(t), 0]
    rb = R2ReplayBuffer(capacity=10, horizon=5, gamma=0.95)
    add_demonstrations(rb, ds)  # the Minari dataset itself
    np.testing.assert_allclose(rb.labelled_rewards(demos=True).numpy(), want, rtol=1e-6)
    plain = TensorDictReplayBuffer(storage=LazyTensorStorage(len(t)))
    add_demonstrations(plain, t, horizon=5, gamma=0.95)  # Transitions: its raw rewards, labelled once
    np.testing.assert_allclose(plain.storage[: len(t)]["next", "reward"].reshape(-1).numpy(), want, rtol=1e-6)
    terminal = (sb3.dones[: len(t), 0] > 0) & (sb3.timeouts[: len(t), 0] == 0)
    assert rb.demos["next", "terminated"].reshape(-1).numpy().tolist() == terminal.tolist()  # type: ignore[index]


# -- bad input ---------------------------------------------------------------------------------
def test_shapes_that_do_not_match_the_env_or_the_buffer() -> None:
    from r2wrap import RewardRelabelWrapper
    from r2wrap.testing.envs import TaggedEnv

    env = wrap_env(RewardRelabelWrapper(TaggedEnv(obs_dim=4), gamma=0.95))
    rb = buffer()
    with pytest.raises(SpaceMismatchError, match=r"the env: observations \(3,\) vs \(4,\), actions \(2,\) vs \(1,\)"):
        add_demonstrations(rb, make_demos([3]), env=env)
    assert rb.num_demos == 0
    rb.extend(online(3))
    t = make_demos([3])
    bad = dataclasses.replace(t, observations=t.observations[:, :2], next_observations=t.next_observations[:, :2])
    with pytest.raises(SpaceMismatchError, match=r"the buffer: observations \(2,\) vs \(3,\)"):
        add_demonstrations(rb, bad)
    assert rb.num_demos == 0


def test_non_finite_demo_reward_writes_nothing() -> None:
    t = make_demos([3])
    rewards = t.rewards.copy()
    rewards[1] = np.inf
    bad = dataclasses.replace(t, rewards=rewards)
    rb = buffer()
    with pytest.raises(InvalidParameterError, match="transition 1 holds inf"):
        add_demonstrations(rb, bad)
    assert rb.num_demos == 0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(gamma=0.9), r"`gamma` is the R2ReplayBuffer's \(0.95\)"),
        (dict(horizon=3), r"`horizon` is the R2ReplayBuffer's \(2\)"),
        (dict(bonus=1.0), "`bonus` is the R2ReplayBuffer's schedule's"),
        (dict(observation_key=5), "`observation_key` should be a key"),
    ],
)
def test_bad_arguments_for_an_r2_buffer(kwargs: dict[str, object], match: str) -> None:
    rb = buffer()
    with pytest.raises(InvalidParameterError, match=match):
        add_demonstrations(rb, make_demos([3]), **kwargs)  # type: ignore[arg-type]
    assert rb.num_demos == 0


def test_bad_arguments_for_a_plain_buffer() -> None:
    with pytest.raises(InvalidParameterError, match="`gamma` is required for a plain buffer"):
        add_demonstrations(TensorDictReplayBuffer(storage=LazyTensorStorage(20)), make_demos([3]))
    with pytest.raises(InvalidParameterError, match="do not fit the buffer's storage"):
        add_demonstrations(TensorDictReplayBuffer(storage=LazyTensorStorage(2)), make_demos([3]), gamma=0.95)
    with pytest.raises(InvalidParameterError, match="`rb` should be a TorchRL TensorDictReplayBuffer"):
        add_demonstrations([], make_demos([3]), gamma=0.95)  # type: ignore[arg-type]
