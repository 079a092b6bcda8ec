"""R2ReplayBuffer on hand-built tensordicts: stored R² rewards against relabel_rewards, episode by episode."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from tensordict import TensorDict  # noqa: E402

from r2wrap import BonusSchedule, InvalidParameterError, MissingSuccessSignalError, relabel_rewards  # noqa: E402
from r2wrap.errors import R2Error  # noqa: E402
from r2wrap.torchrl import STEPS_KEY, R2ReplayBuffer  # noqa: E402

# Episode kinds: how an episode ends. "trunc_flag" is a time-limit cut whose last step says success.
KINDS = ("success", "fail", "trunc", "trunc_flag")


@dataclass
class Stream:
    """One env's steps, each tagged with a unique id (its observation), laid out episode after episode."""

    ids: list[int] = field(default_factory=list)
    reward: list[float] = field(default_factory=list)
    terminated: list[bool] = field(default_factory=list)
    truncated: list[bool] = field(default_factory=list)
    flag: list[bool] = field(default_factory=list)
    traj: list[int] = field(default_factory=list)
    episodes: list[tuple[int, int, str]] = field(default_factory=list)  # (first index, length, kind)


def make_streams(plan: list[list[tuple[int, str]]], noise: int = 0) -> list[Stream]:
    """``plan[e]`` lists env e's episodes as (length, kind); rewards 0..noise-1 before the end, R=100 on success."""
    rng = np.random.default_rng(0)
    streams, next_id = [], 0
    for e, episodes in enumerate(plan):
        s = Stream()
        for k, (n, kind) in enumerate(episodes):
            s.episodes.append((len(s.ids), n, kind))
            for t in range(n):
                last = t == n - 1
                s.ids.append(next_id)
                next_id += 1
                s.reward.append(100.0 if last and kind == "success" else float(rng.integers(0, noise + 1)))
                s.terminated.append(last and kind in ("success", "fail"))
                s.truncated.append(last and kind.startswith("trunc"))
                # a success flag on a step that ends nothing must not count either
                s.flag.append((last and kind in ("success", "trunc_flag")) or (not last and rng.random() < 0.2))
                s.traj.append(e + len(plan) * k)
        streams.append(s)
    return streams


def batch(streams: list[Stream], start: int, stop: int, *, traj: bool = False, flat: bool = False) -> TensorDict:
    """Steps [start, stop) of every stream as an [n_envs, T] collector-like batch (row-major flat if asked)."""

    def col(name: str, dtype: torch.dtype) -> torch.Tensor:
        return torch.tensor([getattr(s, name)[start:stop] for s in streams], dtype=dtype).unsqueeze(-1)

    term, trunc = col("terminated", torch.bool), col("truncated", torch.bool)
    td = TensorDict(
        {
            "observation": col("ids", torch.float32),
            "next": {
                "reward": col("reward", torch.float32),
                "done": term | trunc,
                "terminated": term,
                "truncated": trunc,
                "is_success": col("flag", torch.bool),
            },
        },
        batch_size=[len(streams), stop - start],
    )
    if traj:
        td.set(("collector", "traj_ids"), col("traj", torch.int64).squeeze(-1))
    return td.reshape(-1) if flat else td


def reference(streams: list[Stream], written: int, horizon: int, bonus: float) -> dict[int, float]:
    """The slow, obvious loop: relabel_rewards on every episode that has ended within the written steps."""
    out: dict[int, float] = {}
    for s in streams:
        for first, n, kind in s.episodes:
            rewards = np.asarray(s.reward[first : first + n])
            ended = first + n <= written
            labelled = relabel_rewards(rewards, ended and kind == "success", horizon, bonus)
            for i, r in zip(s.ids[first : first + n], labelled, strict=True):
                out[i] = float(r)
    return out


def stored(rb: R2ReplayBuffer) -> dict[int, float]:
    """Stored rows as {step id: R² reward now}."""
    ids = rb.storage[: len(rb)].get("observation").reshape(-1).long().tolist()
    return dict(zip(ids, rb.labelled_rewards().tolist(), strict=True))


def outcomes(streams: list[Stream], written: int) -> list[bool]:
    """Finished episodes' outcomes in the order they end (time, then env): what ζ must have counted."""
    ends = [
        (first + n - 1, e, kind == "success")
        for e, s in enumerate(streams)
        for first, n, kind in s.episodes
        if first + n <= written
    ]
    return [ok for _, _, ok in sorted(ends)]


def fixed(**kwargs: object) -> R2ReplayBuffer:
    opts = dict(capacity=1000, horizon=3, gamma=0.95, bonus=10.0, schedule_kwargs=dict(adaptive=False, decay=False))
    opts.update(kwargs)
    return R2ReplayBuffer(**opts)  # type: ignore[arg-type]


def check(rb: R2ReplayBuffer, streams: list[Stream], written: int) -> None:
    want = reference(streams, written, rb.horizon, rb.schedule.value)
    got = stored(rb)
    assert got == {i: want[i] for i in got}


def test_single_env_success_gets_bonus_on_last_l_non_final_steps() -> None:
    streams = make_streams([[(6, "success")]])
    rb = fixed()
    rb.extend(batch(streams, 0, 6)[0])  # a 1-d [T] batch: one env
    assert rb.labelled_rewards().tolist() == [0, 0, 10, 10, 10, 100]
    assert rb.storage[:6].get(STEPS_KEY).reshape(-1).tolist() == [-1, -1, 3, 2, 1, 0]


def test_two_envs_interleaved_in_one_batch() -> None:
    streams = make_streams([[(3, "success"), (4, "fail"), (2, "success")], [(5, "success"), (4, "trunc")]])
    rb = fixed()
    rb.extend(batch(streams, 0, 9))
    check(rb, streams, 9)
    assert rb.schedule.state_dict()["recent"] == outcomes(streams, 9)


def test_episode_split_over_two_extend_calls() -> None:
    streams = make_streams([[(7, "success")], [(3, "fail"), (4, "success")]])
    rb = fixed()
    rb.extend(batch(streams, 0, 4))
    check(rb, streams, 4)  # env 0 is still running: no bonus yet
    assert rb.labelled_rewards()[:4].tolist() == [0, 0, 0, 0]
    rb.extend(batch(streams, 4, 7))
    check(rb, streams, 7)
    assert rb.relabelled_episodes == 2


def test_truncated_episode_is_never_a_success_even_with_its_flag_set() -> None:
    streams = make_streams([[(5, "trunc_flag")], [(5, "trunc")]])
    rb = fixed()
    rb.extend(batch(streams, 0, 5))
    assert rb.labelled_rewards().tolist() == [0.0] * 10
    assert rb.schedule.state_dict()["recent"] == [False, False]  # counted in ζ as failures


def test_termination_wins_over_truncation_on_one_step() -> None:
    # terminated and truncated on the same step with the flag set: a success (r2wrap.episodes.episode_end)
    td = batch(make_streams([[(3, "success")]]), 0, 3)[0]
    td.set(("next", "truncated"), td["next", "terminated"].clone())
    rb = fixed()
    rb.extend(td)
    assert rb.labelled_rewards().tolist() == [10, 10, 100]


def test_failed_episode_keeps_its_rewards() -> None:
    streams = make_streams([[(4, "fail")]], noise=3)
    rb = fixed()
    rb.extend(batch(streams, 0, 4))
    assert rb.labelled_rewards().tolist() == streams[0].reward
    assert rb.relabelled_episodes == 0 and rb.finished_episodes == 1


def test_success_on_the_very_first_step() -> None:
    streams = make_streams([[(1, "success"), (1, "success"), (3, "fail")]])
    rb = fixed()
    rb.extend(batch(streams, 0, 5))
    assert rb.labelled_rewards().tolist() == [100, 100, 0, 0, 0]
    assert rb.storage[:5].get(STEPS_KEY).reshape(-1).tolist() == [0, 0, -1, -1, -1]


def test_ring_overwrites_an_episode_before_it_ends() -> None:
    # capacity 4, one 7-step success written in pieces: its first 3 steps are gone when it ends.
    streams = make_streams([[(7, "success"), (2, "fail")]])
    rb = fixed(capacity=4)
    rb.extend(batch(streams, 0, 3))
    rb.extend(batch(streams, 3, 6))
    rb.extend(batch(streams, 6, 7))
    assert sorted(stored(rb)) == [3, 4, 5, 6]
    check(rb, streams, 7)
    # The next episode overwrites rows that were marked: they must read as the new episode's, raw.
    rb.extend(batch(streams, 7, 9))
    assert stored(rb) == {5: 10.0, 6: 100.0, 7: 0.0, 8: 0.0}


def test_batch_larger_than_the_storage() -> None:
    streams = make_streams([[(5, "success"), (6, "success")]])
    rb = fixed(capacity=4)
    rb.extend(batch(streams, 0, 11))
    assert sorted(stored(rb)) == [7, 8, 9, 10]
    check(rb, streams, 11)


def test_row_marked_by_an_earlier_episode_is_not_remarked_after_reuse() -> None:
    # Episode A succeeds and its rows are reused by a running episode B: B's rows stay -1.
    streams = make_streams([[(3, "success"), (5, "fail")]])
    rb = fixed(capacity=4)
    rb.extend(batch(streams, 0, 3))
    rb.extend(batch(streams, 3, 6))
    assert rb.storage[:4].get(STEPS_KEY).reshape(-1).tolist() == [-1, -1, 0, -1]  # rows 0,1 <- steps 4,5
    check(rb, streams, 6)


def test_trajectory_ids_flattened_collector_layout() -> None:
    streams = make_streams([[(3, "success"), (6, "success")], [(4, "fail"), (2, "success"), (3, "success")]])
    rb = fixed()
    for a, b in ((0, 2), (2, 5), (5, 9)):
        rb.extend(batch(streams, a, b, traj=True, flat=True))
        check(rb, streams, b)
    assert sorted(rb.schedule.state_dict()["recent"]) == sorted(outcomes(streams, 9))


def test_step_count_back_to_zero_abandons_the_running_episode() -> None:
    # env 0 runs 3 steps, then restarts (step_count 0) without a done; the new episode succeeds.
    td = batch(make_streams([[(5, "success")]]), 0, 5)[0]
    td.set("step_count", torch.tensor([0, 1, 2, 0, 1]).unsqueeze(-1))
    rb = fixed(horizon=5)
    rb.extend(td)
    assert rb.labelled_rewards().tolist() == [0, 0, 0, 10, 100]
    assert (rb.abandoned_episodes, rb.finished_episodes) == (1, 1)  # ζ does not count the abandoned one
    assert rb.schedule.state_dict()["recent"] == [True]
    rb2 = fixed(horizon=5)
    rb2.extend(td[:3])
    rb2.abandon_running_episodes()  # the same without a step count, by hand
    rb2.extend(td[3:].exclude("step_count"))
    assert rb2.labelled_rewards().tolist() == [0, 0, 0, 10, 100]


def test_bonus_follows_the_schedule_after_zeta_changes() -> None:
    sched = BonusSchedule(10.0, window=4, decay=False)
    rb = R2ReplayBuffer(capacity=100, horizon=2, gamma=0.95, schedule=sched)
    streams = make_streams([[(3, "success"), (3, "fail"), (3, "success"), (3, "fail")]])
    rb.extend(batch(streams, 0, 3))
    v1 = sched.value
    assert rb.labelled_rewards().tolist() == [pytest.approx(v1), pytest.approx(v1), 100.0]
    rb.extend(batch(streams, 3, 12))
    v2 = sched.value
    assert sched.success_rate == 0.5 and v2 == pytest.approx(5.0) != v1
    # the current value reaches the transitions stored before ζ moved (the sample-time bonus)
    assert rb.labelled_rewards().tolist()[:3] == [pytest.approx(v2), pytest.approx(v2), 100.0]
    check(rb, streams, 12)
    sampled = rb.sample(64)
    on = sampled.get(STEPS_KEY).reshape(-1) == 1
    assert torch.allclose(sampled["next", "reward"].reshape(-1)[on], torch.tensor(v2))


def test_sampled_batch_carries_the_r2_reward_before_user_transforms() -> None:
    streams = make_streams([[(4, "success"), (3, "fail")]])
    seen: list[torch.Tensor] = []

    def spy(td: TensorDict) -> TensorDict:
        seen.append(td["next", "reward"].clone())
        return td

    rb = fixed(transform=spy, batch_size=32)
    rb.extend(batch(streams, 0, 7))
    out = rb.sample()
    rows = out["index"].reshape(-1)
    assert torch.equal(out["next", "reward"].reshape(-1), rb.labelled_rewards()[rows])
    assert torch.equal(seen[-1].reshape(-1), rb.labelled_rewards()[rows])  # the spy saw the R² reward
    assert torch.equal(out["r2", "raw_reward"].reshape(-1), rb.storage[rows]["next", "reward"].reshape(-1))


PLAN = st.lists(
    st.lists(st.tuples(st.integers(1, 6), st.sampled_from(KINDS)), min_size=1, max_size=5), min_size=1, max_size=3
)


@settings(max_examples=25, deadline=None)
@given(plan=PLAN, cuts=st.lists(st.integers(1, 8), min_size=1, max_size=4), capacity=st.integers(2, 40),
       horizon=st.integers(1, 4), layout=st.sampled_from(["2d", "traj2d", "trajflat"]))  # fmt: skip
def test_vectorized_path_matches_the_reference_loop(
    plan: list[list[tuple[int, str]]], cuts: list[int], capacity: int, horizon: int, layout: str
) -> None:
    streams = make_streams(plan, noise=2)
    total = min(len(s.ids) for s in streams)  # every env steps in lockstep
    rb = fixed(capacity=capacity, horizon=horizon)
    start = 0
    for cut in [*cuts, total]:
        stop = min(total, start + cut)
        if stop <= start:
            continue
        rb.extend(batch(streams, start, stop, traj=layout != "2d", flat=layout == "trajflat"))
        start = stop
    check(rb, streams, start)
    recent = rb.schedule.state_dict()["recent"]
    want = outcomes(streams, start)
    assert (recent == want) if layout != "trajflat" else (sorted(recent) == sorted(want))


# -- bad input ---------------------------------------------------------------------------------
def test_missing_success_key_lists_the_keys_present() -> None:
    td = batch(make_streams([[(3, "success")]]), 0, 3).exclude(("next", "is_success"))
    rb = fixed()
    with pytest.raises(MissingSuccessSignalError, match=r"looked for .*is_success.*it holds .*reward"):
        rb.extend(td)
    assert len(rb) == 0
    with pytest.raises(MissingSuccessSignalError, match="'won'"):
        fixed(success_key=("next", "won")).extend(td)


def test_user_success_key_is_read() -> None:
    td = batch(make_streams([[(3, "success")]]), 0, 3)
    td.rename_key_(("next", "is_success"), ("next", "won"))
    rb = fixed(success_key=("next", "won"))
    rb.extend(td)
    assert rb.labelled_rewards().tolist() == [10, 10, 100]


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda td: td.set(("next", "reward"), td["next", "reward"].clone().fill_(float("nan"))), "should be finite"),
        (lambda td: td.exclude(("next", "reward")), r"should hold \('next', 'reward'\)"),
        (lambda td: td.exclude(("next", "done"), ("next", "terminated"), ("next", "truncated")), "should hold"),
        (lambda td: td.set(("next", "done"), torch.zeros(*td.batch_size, 2, dtype=torch.bool)), "batch shape"),
        (lambda td: td.unsqueeze(0), "3 dims"),
    ],
)
def test_bad_batch_raises_and_writes_nothing(edit, match: str) -> None:  # type: ignore[no-untyped-def]
    td = edit(batch(make_streams([[(3, "success")], [(3, "fail")]]), 0, 3))
    rb = fixed()
    with pytest.raises(InvalidParameterError, match=match):
        rb.extend(td)
    assert len(rb) == 0 and rb.finished_episodes == 0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(gamma=None), "`gamma` is required"),
        (dict(gamma=1.5), "`gamma` should be a number in"),
        (dict(capacity=None), "one of `capacity`"),
        (dict(capacity=0), "`capacity` should be an integer >= 1"),
        (dict(demo_fraction=1.5), "`demo_fraction` should be a number in"),
        (dict(success_key=3), "`success_key` should be a key"),
        (dict(horizon=0), "`horizon`"),
        (dict(mode="mul"), "`mode`"),
    ],
)
def test_bad_arguments_name_themselves(kwargs: dict[str, object], match: str) -> None:
    opts: dict[str, object] = dict(capacity=10, gamma=0.95)
    opts.update(kwargs)
    with pytest.raises(InvalidParameterError, match=match):
        R2ReplayBuffer(**opts)  # type: ignore[arg-type]


def test_not_a_tensordict_and_empty_buffer() -> None:
    rb = fixed()
    with pytest.raises(InvalidParameterError, match="should be a TensorDict"):
        rb.extend({"next": 1})  # type: ignore[arg-type]
    with pytest.raises(R2Error, match="holds no transitions yet"):
        rb.sample(4)


def test_split_trajs_padding_is_dropped() -> None:
    from torchrl.collectors.utils import split_trajectories

    streams = make_streams([[(3, "success"), (4, "fail")], [(2, "fail"), (5, "success")]])
    td = split_trajectories(batch(streams, 0, 7, traj=True))  # [n_trajs, max_len], zero-padded, with a mask
    assert not td["collector", "mask"].all()
    rb = fixed()
    rb.extend(td)
    assert len(rb) == 14
    check(rb, streams, 7)


# -- save and resume ---------------------------------------------------------------------------
def test_state_dict_and_dumps_resume_a_split_episode(tmp_path) -> None:  # type: ignore[no-untyped-def]
    streams = make_streams([[(5, "success"), (4, "success")], [(6, "success"), (3, "fail")]])
    whole = fixed(capacity=16)
    for a, b in ((0, 3), (3, 9)):
        whole.extend(batch(streams, a, b))
    first = fixed(capacity=16)
    first.extend(batch(streams, 0, 3))  # both envs mid-episode
    first.dumps(tmp_path / "rb")
    by_state, by_disk = fixed(capacity=16), fixed(capacity=16)
    by_state.load_state_dict(first.state_dict())
    by_disk.loads(tmp_path / "rb")
    for resumed in (by_state, by_disk):
        resumed.extend(batch(streams, 3, 9))
        assert stored(resumed) == stored(whole)
        assert resumed.schedule.state_dict() == whole.schedule.state_dict()
    with pytest.raises(InvalidParameterError, match="capacity is 16; this one's is 7"):
        fixed(capacity=7).load_state_dict(first.state_dict())
    with pytest.raises(InvalidParameterError, match="was not written by R2ReplayBuffer.dumps"):
        fixed().loads(tmp_path / "nothing")
