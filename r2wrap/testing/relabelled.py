"""``assert_relabelled``: check every stored reward against the truth of its tagged episode.

The truth comes from a slow, obvious reference (a plain Python loop over the steps of each
episode, written from the method's definition), never from r2wrap's own vectorized functions, so
that a bug there cannot hide itself.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from r2wrap._validate import check_int, check_number
from r2wrap.errors import InvalidParameterError
from r2wrap.testing.envs import tagged_envs
from r2wrap.testing.reference import EpisodeTruth, episode_truth, reference_rewards

__all__ = ["Checked", "RelabelAssertionError", "assert_relabelled"]

BonusSpec = float | Mapping[tuple[int, int], float] | Callable[[int, int], float]
_SHOWN = 10  # mismatches spelled out in the failure message
_NUMBER = (int, float, np.integer, np.floating)


class RelabelAssertionError(AssertionError):
    """Some stored transitions do not carry the reward R² should have given them."""


@dataclass(frozen=True)
class Checked:
    """What :func:`assert_relabelled` looked at (to make sure a test checked something).

    Attributes:
        transitions: stored transitions checked.
        episodes: distinct episodes they belong to.
        ended: of those, episodes that had ended (relabelled when successful).
        successful: ended episodes that succeeded.
        running: episodes still running (their rewards must be raw).
        bonus_transitions: transitions that should carry the bonus.
        abandoned: episodes abandoned by a reset before they ended (raw rewards; in an SB3 buffer
            their last stored row must be a cut, ``dones=1, timeouts=1``).
    """

    transitions: int
    episodes: int
    ended: int
    successful: int
    running: int
    bonus_transitions: int
    abandoned: int = 0


@dataclass
class _Rows:
    """Stored transitions flattened: the tag of each, its reward and where it sits."""

    tags: NDArray[np.int64]  # (N, 3): env_id, episode, step (0-based, from the pre-step observation)
    rewards: NDArray[np.float64]
    where: list[str]
    steps_to_end: NDArray[np.int64] | None = None
    success: NDArray[np.bool_] | None = None
    stored_steps_to_end_unknown: int | None = None  # the value a buffer uses for "not known yet"
    cuts: NDArray[np.bool_] | None = None  # an SB3 buffer's dones & timeouts: the row is a time-limit cut
    ends: NDArray[np.bool_] | None = None  # an SB3 buffer's dones: the row ends its episode (or is cut)
    after: NDArray[np.int64] | None = None  # the index of the same env column's next row (-1: none stored)
    timeouts_handled: bool = True  # False: the buffer reads a time limit as terminal (dones=1 alone)


def _tags(obs: Any, name: str) -> NDArray[np.int64]:
    arr = np.asarray(obs, dtype=np.float64)
    arr = arr.reshape(-1, arr.shape[-1]) if arr.ndim >= 1 else arr.reshape(0, 0)
    if arr.shape[-1] < 3 or not np.array_equal(arr[:, :3], np.round(arr[:, :3])) or (arr[:, :3] < 0).any():
        raise InvalidParameterError(
            f"`{name}` should hold TaggedEnv observations ([env_id, episode, step, ...], whole "
            f"non-negative numbers). Received shape {np.shape(obs)}"
        )
    return arr[:, :3].astype(np.int64)


def _pick_obs(obs: Any, obs_key: str | None) -> Any:
    if isinstance(obs, Mapping):
        key = obs_key or ("observation" if "observation" in obs else next(iter(obs), None))
        if key not in obs:
            raise InvalidParameterError(f"`obs_key` {key!r} is not among the observation keys {sorted(obs)}")
        return obs[key]
    return obs


def _from_arrays(source: Any, obs_key: str | None) -> _Rows:
    def get(*names: str) -> Any:
        for n in names:
            value = source.get(n) if isinstance(source, Mapping) else getattr(source, n, None)
            if value is not None:
                return value
        return None

    obs, rewards = get("observations", "obs"), get("rewards", "reward")
    if obs is None or rewards is None:
        raise InvalidParameterError(
            "`source` should have `observations` and `rewards` (a Transitions, a mapping of arrays, a list "
            f"of Episode or an SB3 replay buffer). Received {type(source).__name__}"
        )
    tags = _tags(_pick_obs(obs, obs_key), "observations")
    r = np.asarray(rewards, dtype=np.float64).reshape(-1)
    if r.size != len(tags):
        raise InvalidParameterError(
            f"`rewards` should have one entry per observation ({len(tags)}). Received shape {np.shape(rewards)}"
        )
    ste, succ = get("steps_to_end"), get("success")
    return _Rows(
        tags,
        r,
        [f"transition {i}" for i in range(len(r))],
        None if ste is None else np.asarray(ste, dtype=np.int64).reshape(-1),
        None if succ is None else np.asarray(succ, dtype=bool).reshape(-1),
    )


def _from_episodes(episodes: Sequence[Any], obs_key: str | None) -> _Rows:
    tags, rewards, where, success = [], [], [], []
    for k, ep in enumerate(episodes):
        obs = ep.fields.get("observations", ep.fields.get("obs"))
        if obs is None:
            raise InvalidParameterError(
                f"episode {k} has no `obs` or `observations` field (push them with push(..., obs=obs)). "
                f"Received fields {sorted(ep.fields)}"
            )
        t = _tags(_pick_obs(obs, obs_key), f"episodes[{k}].fields['obs']")
        if len(t) != ep.length:
            raise InvalidParameterError(f"episode {k} has {ep.length} rewards but {len(t)} observations")
        tags.append(t)
        rewards.append(np.asarray(ep.rewards, dtype=np.float64))
        where += [f"episodes[{k}] step {i}" for i in range(ep.length)]
        success.append(np.full(ep.length, bool(ep.success)))
    if not tags:
        return _Rows(np.zeros((0, 3), np.int64), np.zeros(0), [])
    return _Rows(np.concatenate(tags), np.concatenate(rewards), where, None, np.concatenate(success))


def _from_sb3_buffer(buffer: Any, obs_key: str | None) -> _Rows:
    size = buffer.buffer_size if buffer.full else buffer.pos
    n_envs = buffer.n_envs
    obs = _pick_obs(buffer.observations, obs_key)
    obs = np.asarray(obs)[:size]
    tags = _tags(obs, "buffer.observations")
    rewards = np.asarray(buffer.rewards[:size], dtype=np.float64).reshape(-1)
    where = [f"buffer[{i // n_envs}, env {i % n_envs}]" for i in range(size * n_envs)]
    ste = getattr(buffer, "steps_to_end", None)
    rows = _Rows(tags, rewards, where)
    dones = np.asarray(buffer.dones[:size], dtype=bool).reshape(-1)
    rows.ends = dones
    nxt = np.arange(1, size + 1)
    nxt[-1:] = 0 if buffer.full else -1  # a full ring's last row is followed by its first
    after = (nxt[:, None] * n_envs + np.arange(n_envs)[None, :]).reshape(-1)
    rows.after = np.where(np.repeat(nxt, n_envs) >= 0, after, -1)
    rows.timeouts_handled = bool(getattr(buffer, "handle_timeout_termination", True))
    # with handle_timeout_termination=False a cut is dones=1 alone in a plain SB3 buffer, either form in r2wrap's
    rows.cuts = dones & (np.asarray(buffer.timeouts[:size], dtype=bool).reshape(-1) | (not rows.timeouts_handled))
    if ste is not None:
        rows.steps_to_end = np.asarray(ste[:size], dtype=np.int64).reshape(-1)
        rows.stored_steps_to_end_unknown = -1
    return rows


def _from_torchrl_buffer(buffer: Any, obs_key: str | None) -> _Rows:
    # A TorchRL replay buffer (duck-typed: no torchrl import here). r2wrap.torchrl.R2ReplayBuffer adds
    # its bonus at sample time, so its `labelled_rewards()` is what a sample would read; a plain
    # TensorDictReplayBuffer holds the rewards as written.
    n = len(buffer)
    if n == 0:
        return _Rows(np.zeros((0, 3), np.int64), np.zeros(0), [])
    stored = buffer.storage[:n]
    stored = stored.reshape(-1)  # a buffer fed [n_envs, T] batches unflattened stores rows of shape [T]
    key = obs_key or "observation"
    if key not in stored.keys():
        raise InvalidParameterError(
            f"`obs_key` {key!r} is not a key of the stored transitions. Received keys {sorted(map(str, stored.keys()))}"
        )
    obs = stored.get(key).cpu().numpy()
    if hasattr(buffer, "labelled_rewards"):
        rewards = buffer.labelled_rewards().cpu().numpy()
    else:
        rewards = stored.get(("next", "reward")).reshape(-1).cpu().numpy()
    tags = _tags(obs, f"storage[{key!r}]")
    return _Rows(tags, np.asarray(rewards, dtype=np.float64).reshape(-1), [f"storage[{i}]" for i in range(len(tags))])


def _truth_envs(env: Any) -> dict[int, Any]:
    """The TaggedEnvs behind ``env``; a vector env whose sub-envs run elsewhere (SubprocVecEnv) sends copies."""
    inner = env
    while hasattr(inner, "venv"):  # SB3 VecEnvWrapper
        inner = inner.venv
    if not hasattr(inner, "envs") and callable(getattr(inner, "get_attr", None)):
        return tagged_envs(list(inner.get_attr("unwrapped")))  # a TaggedEnv pickles: its script comes back
    return tagged_envs(env)


def _is_torchrl_buffer(source: Any) -> bool:
    return all(hasattr(source, a) for a in ("storage", "extend", "sample")) and not hasattr(source, "buffer_size")


def _rows(source: Any, obs_key: str | None) -> _Rows:
    if hasattr(source, "buffer_size") and hasattr(source, "pos") and hasattr(source, "full"):
        return _from_sb3_buffer(source, obs_key)
    if _is_torchrl_buffer(source):
        return _from_torchrl_buffer(source, obs_key)
    if isinstance(source, Sequence) and not isinstance(source, str | bytes):
        items = list(source)
        if all(hasattr(e, "fields") and hasattr(e, "rewards") for e in items):
            return _from_episodes(items, obs_key)
    return _from_arrays(source, obs_key)


def _bonus_of(bonus: BonusSpec) -> Callable[[int, int], float]:
    if callable(bonus):
        return bonus
    if isinstance(bonus, Mapping):
        table = dict(bonus)

        def lookup(env_id: int, episode: int) -> float:
            if (env_id, episode) not in table:
                raise InvalidParameterError(f"`bonus` has no entry for (env_id, episode) = ({env_id}, {episode})")
            return float(table[(env_id, episode)])

        return lookup
    if isinstance(bonus, bool) or not isinstance(bonus, _NUMBER) or not np.isfinite(bonus) or bonus < 0:
        raise InvalidParameterError(
            f"`bonus` should be a finite number >= 0, a mapping or a function. Received {bonus!r}"
        )
    return lambda env_id, episode: float(bonus)


def _ended_episodes(
    tags: NDArray[np.int64], truths: Mapping[tuple[int, int], EpisodeTruth]
) -> tuple[set[tuple[int, int]], dict[tuple[int, int], int]]:
    """The episodes that ended, and those abandoned (by their last stored step)."""
    ended: set[tuple[int, int]] = set()
    last_episode: dict[int, int] = {}
    last_step: dict[tuple[int, int], int] = {}
    for env_id, episode, step in tags.tolist():
        last_episode[env_id] = max(last_episode.get(env_id, -1), episode)
        last_step[(env_id, episode)] = max(last_step.get((env_id, episode), -1), step)
        if step == truths[(env_id, episode)].length - 1:
            ended.add((env_id, episode))
    # A later episode of the same sub-env in storage, and this one's final step never stored: a reset
    # abandoned it (storage keeps the newest steps, so a final step cannot be gone while earlier ones stay).
    abandoned = {key: last_step[key] for key in truths if key not in ended and key[1] < last_episode[key[0]]}
    return ended, abandoned


def _describe(truth: EpisodeTruth, step: int, ended: bool, abandoned: bool = False) -> str:
    state = ("successful" if truth.success else "failed/truncated") if ended else "still running"
    if abandoned:
        state = "abandoned (reset before its end)"
    article = "an" if state[0] in "aeiou" else "a"
    return (
        f"(env {truth.env_id}, episode {truth.episode}, step {step} of {article} {state} episode of "
        f"{truth.length} steps)"
    )


def assert_relabelled(
    source: Any,
    *,
    env: Any,
    horizon: int,
    bonus: BonusSpec,
    success_reward: float = 100.0,
    mode: str = "add",
    obs_key: str | None = None,
    rtol: float = 1e-5,
    atol: float = 1e-5,
    terminate_on_success: bool = True,
) -> Checked:
    """Check that every stored transition carries the reward R² should have given it.

    Note:
        Each transition's observation is a :class:`~r2wrap.testing.envs.TaggedEnv` tag
        ``[env_id, episode, step]``; ``env`` (the tagged env, a vector env of them — a
        ``SubprocVecEnv`` too, whose sub-envs are fetched with ``get_attr`` — or a sequence)
        tells each episode's truth: it succeeds at its scripted success step (and ends there, the R²
        form), otherwise it is cut at ``max_episode_steps``. The expected reward is then written by
        a plain loop (:func:`reference_rewards`): an ended successful episode has R on its final
        step and the bonus on the ``horizon`` steps before it; failed, truncated and still-running
        episodes (final step not stored yet and no later episode of the same sub-env stored) keep
        the env's raw rewards. An episode whose final step was never stored while a later episode
        of the same sub-env is stored was abandoned by a reset (a second ``learn()``, a resume): its
        rewards must be raw, and in an SB3 buffer its last stored row must be a cut (``dones=1,
        timeouts=1``; ``dones=1`` alone in a buffer with ``handle_timeout_termination=False``), as
        must the final row of a truncated episode; a row with ``dones=1`` whose env column goes
        on with the same episode's next step (an episode split in two) is a failure too. With
        ``terminate_on_success=False`` (the wrapper's) every episode runs to the time limit and is
        no success, even when it succeeds on the last step: a truncation is never a success
        (:class:`r2wrap.episodes.EpisodeEnd`). Only what is stored is checked, so steps overwritten in a wrapped
        ring buffer are skipped, and a bonus written into a slot that now holds another episode's
        transition is caught. ``source`` may be a :class:`~r2wrap.transitions.Transitions`, a
        mapping with ``observations`` and ``rewards`` (and optionally ``steps_to_end``,
        ``success``), a list of :class:`~r2wrap.episodes.Episode` (with an ``obs`` field), or an SB3
        ``ReplayBuffer`` / ``DictReplayBuffer`` (the ``pos`` / ``full`` part that holds data), or a
        TorchRL replay buffer (:class:`r2wrap.torchrl.R2ReplayBuffer`: its rewards with the bonus now;
        a plain ``TensorDictReplayBuffer``: ``("next", "reward")`` as stored);
        ``steps_to_end`` and ``success`` are checked too where the source has them.

    Example:
        >>> from r2wrap import relabel_rewards
        >>> from r2wrap.testing import TaggedEnv
        >>> env = TaggedEnv(success_at=[3, None], max_episode_steps=4)
        >>> obs = np.array([[0, 0, 0], [0, 0, 1], [0, 0, 2], [0, 1, 0], [0, 1, 1], [0, 1, 2], [0, 1, 3]])
        >>> rewards = relabel_rewards([0, 0, 100, 0, 0, 0, 0], [True, False], 1, 10.0, lengths=[3, 4])
        >>> assert_relabelled({"observations": obs, "rewards": rewards}, env=env, horizon=1, bonus=10.0)
        Checked(transitions=7, episodes=2, ended=2, successful=1, running=0, bonus_transitions=1, abandoned=0)
        >>> assert_relabelled({"observations": obs, "rewards": np.zeros(7)}, env=env, horizon=1, bonus=10.0)
        Traceback (most recent call last):
        ...
        r2wrap.testing.relabelled.RelabelAssertionError: 2 of 7 stored transitions have the wrong reward ...

    Args:
        source: the stored transitions (see the note).
        env: the TaggedEnv(s) that produced them.
        horizon: L, the number of steps before a success that get the bonus (not the episode length).
        bonus: the bonus each successful episode should carry: a number, a mapping
            ``(env_id, episode) -> b`` or a function ``(env_id, episode) -> b`` (for an adaptive schedule).
        success_reward: R, the env's reward on the success step.
        mode: "add" (r + b) or "replace" (b).
        obs_key: the key of the tag in dict observations (default "observation", else the first key).
        rtol, atol: tolerances of the comparison (buffers store float32).
        terminate_on_success: whether the env ends episodes on success (the R² form, the default).

    Returns:
        :class:`Checked`, the counts of what was checked.

    Raises:
        RelabelAssertionError: a reward (or ``steps_to_end`` / ``success`` entry) differs from the truth;
            the message lists the first mismatches with their place, tag and both values.
        InvalidParameterError: L < 1, b < 0, R ≤ 0, an unknown mode, a source that holds no tagged
            observations, an unknown ``env_id``.
    """
    check_int("horizon", horizon, symbol="L")
    if mode not in ("add", "replace"):
        raise InvalidParameterError(f"`mode` should be one of ('add', 'replace'). Received {mode!r}")
    check_number("success_reward", success_reward, strict=True, symbol="R")
    envs = _truth_envs(env)
    bonus_fn = _bonus_of(bonus)
    rows = _rows(source, obs_key)
    truths: dict[tuple[int, int], EpisodeTruth] = {}
    for env_id, episode, step in rows.tags.tolist():
        if env_id not in envs:
            raise InvalidParameterError(f"a stored transition comes from env_id {env_id}, not among {sorted(envs)}")
        truth = truths.setdefault(
            (env_id, episode), episode_truth(envs[env_id], episode, terminate_on_success=terminate_on_success)
        )
        if step >= truth.length:
            raise InvalidParameterError(f"a stored transition has step {step}, past the end of {truth}")
    ended, abandoned = _ended_episodes(rows.tags, truths)
    expected_cache: dict[tuple[int, int], list[float]] = {}
    problems: list[str] = []
    wrong_rewards = n_bonus = 0
    for i, (env_id, episode, step) in enumerate(rows.tags.tolist()):
        key = (env_id, episode)
        truth = truths[key]
        is_ended = key in ended
        if key not in expected_cache:
            b = bonus_fn(env_id, episode) if (is_ended and truth.success) else 0.0
            expected_cache[key] = reference_rewards(
                EpisodeTruth(env_id, episode, truth.length, truth.success and is_ended, truth.success_step),
                horizon=int(horizon),
                bonus=b,
                success_reward=success_reward,
                mode=mode,
            )
        expected = expected_cache[key][step]
        to_end = truth.length - 1 - step
        n_bonus += int(is_ended and truth.success and 1 <= to_end <= horizon)
        is_abandoned = key in abandoned
        said = _describe(truth, step, is_ended, is_abandoned)
        if not np.isclose(rows.rewards[i], expected, rtol=rtol, atol=atol):
            wrong_rewards += 1
            got = rows.rewards[i]
            problems.append(f"{rows.where[i]} {said}: reward {got:.6g}, expected {expected:.6g}")
        problems += _metadata_problems(rows, i, truth, step, is_ended, int(horizon), is_abandoned)
        problems += _end_problems(rows, i, truth, step, said, is_ended, abandoned.get(key), envs)
    if problems:
        shown = "\n  ".join(problems[:_SHOWN])
        more = f"\n  ... and {len(problems) - _SHOWN} more" if len(problems) > _SHOWN else ""
        raise RelabelAssertionError(
            f"{wrong_rewards} of {len(rows.rewards)} stored transitions have the wrong reward "
            f"({len(problems)} problems in all; L={horizon}, mode={mode!r}, R={success_reward}):\n  {shown}{more}"
        )
    return Checked(
        transitions=len(rows.rewards),
        episodes=len(truths),
        ended=len(ended),
        successful=sum(truths[k].success for k in ended),
        running=len(truths) - len(ended) - len(abandoned),
        bonus_transitions=n_bonus,
        abandoned=len(abandoned),
    )


def _limit(envs: Mapping[int, Any], env_id: int) -> int:
    return int(envs[env_id].max_episode_steps)


def _end_problems(
    rows: _Rows,
    i: int,
    truth: EpisodeTruth,
    step: int,
    said: str,
    ended: bool,
    abandoned_at: int | None,
    envs: Mapping[int, Any],
) -> list[str]:
    """An SB3 buffer's episode ends: the cuts that must be there, and no end that splits an episode."""
    if rows.ends is None or rows.cuts is None or rows.after is None:
        return []
    truncated = ended and not truth.success and step == truth.length - 1 and truth.length == _limit(envs, truth.env_id)
    must_cut = (abandoned_at is not None and step == abandoned_at) or (truncated and rows.timeouts_handled)
    if must_cut and not rows.cuts[i]:
        return [f"{rows.where[i]} {said}: not stored as a cut (dones=1, timeouts=1)"]
    # An end whose env column goes on with the same episode's next step splits one episode in two
    # (a demo episode cut where its column ends is followed by something else, and is fine).
    j = int(rows.after[i])
    if rows.ends[i] and j >= 0 and rows.tags[j].tolist() == [truth.env_id, truth.episode, step + 1]:
        return [
            f"{rows.where[i]} {said}: stored as an episode end (dones=1) though {rows.where[j]} goes on with "
            "its next step: the episode was split in two"
        ]
    return []


def _metadata_problems(
    rows: _Rows, i: int, truth: EpisodeTruth, step: int, ended: bool, horizon: int, abandoned: bool = False
) -> list[str]:
    out = []
    success = truth.success and not abandoned  # an abandoned episode never ended in success
    to_end = truth.length - 1 - step
    if rows.steps_to_end is not None:
        if rows.stored_steps_to_end_unknown is None:  # whole episodes: always the distance
            want = to_end
        else:  # an R² buffer: known on the final L+1 steps of an ended successful episode only
            known = ended and truth.success and to_end <= horizon
            want = to_end if known else rows.stored_steps_to_end_unknown
        if int(rows.steps_to_end[i]) != want:
            out.append(
                f"{rows.where[i]} {_describe(truth, step, ended)}: steps_to_end {int(rows.steps_to_end[i])}, "
                f"expected {want}"
            )
    if rows.success is not None and bool(rows.success[i]) != success:
        got = bool(rows.success[i])
        out.append(f"{rows.where[i]} {_describe(truth, step, ended, abandoned)}: success {got}, expected {success}")
    return out
