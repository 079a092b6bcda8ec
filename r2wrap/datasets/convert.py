"""``to_transitions``: a Minari dataset (or its episodes) as flat, R²-labelled numpy arrays."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from r2wrap._validate import check_flag
from r2wrap.bound import check_bonus, default_bonus, validate_horizon, validate_success_reward
from r2wrap.episodes import EpisodeEnd, episode_ends
from r2wrap.errors import InvalidParameterError
from r2wrap.relabel import Mode, relabel_rewards, steps_to_end, validate_mode
from r2wrap.success import SUCCESS_KEYS
from r2wrap.transitions import Transitions

__all__ = ["as_records", "dataset_end", "dataset_success_reward", "episode_success", "success_flag", "to_transitions"]

DEFAULT_SUCCESS_REWARD = 100.0


def success_flag(episode: Any) -> bool:
    """The success signal on an episode's last step (its infos' first :data:`~r2wrap.SUCCESS_KEYS`), else a termination.

    Note:
        The termination fallback is right for R²-form envs only (they terminate on success, and a time
        limit truncates instead). This is what the data says; whether the episode counts as a success
        is :func:`dataset_end`'s to say (a truncation never is).
    """
    infos = getattr(episode, "infos", None) or {}
    for key in SUCCESS_KEYS:
        if key in infos and len(infos[key]):
            return bool(np.asarray(infos[key])[-1])
    return bool(np.asarray(episode.terminations)[-1])


def dataset_end(episode: Any) -> EpisodeEnd:
    """How a recorded episode ended: :func:`r2wrap.episodes.episode_ends` of its last step's flags.

    Example:
        >>> from types import SimpleNamespace
        >>> cut = SimpleNamespace(terminations=[False, False], truncations=[False, True],
        ...                       infos={"success": [False, False, True]})
        >>> dataset_end(cut).name  # a time-limit cut is never a success, whatever its flag says
        'TRUNCATED'
    """
    term, trunc = np.asarray(episode.terminations, dtype=bool), np.asarray(episode.truncations, dtype=bool)
    if term.size == 0 or term.shape != trunc.shape:
        raise InvalidParameterError(
            f"an episode should have T >= 1 terminations and as many truncations. Received {term.size} and {trunc.size}"
        )
    flag = np.zeros(term.size, dtype=bool)
    flag[-1] = success_flag(episode)
    return episode_ends([term.size], term, trunc, flag)[0]


def episode_success(episode: Any) -> bool:
    """Whether an episode ended in success: terminated with its success signal on (:func:`dataset_end`)."""
    return dataset_end(episode).success


def dataset_success_reward(source: Any) -> float | None:
    """R as a ``MinariDataset``'s metadata gives it (``success_reward``); None for anything else.

    Note:
        The demonstration loaders read it before they flatten the dataset (a
        :class:`~r2wrap.transitions.Transitions` does not carry it), so a bonus defaults to the bound
        for the dataset's own R.
    """
    if not hasattr(source, "iterate_episodes"):
        return None
    meta = getattr(getattr(source, "storage", None), "metadata", {}) or {}
    reward = meta.get("success_reward")
    return None if reward is None else float(reward)


def _episodes(source: Any, verify: bool) -> tuple[list[Any], float | None]:
    if hasattr(source, "iterate_episodes"):
        from r2wrap.datasets.load import check_content, iter_episodes

        episodes = list(iter_episodes(source))
        if verify:  # also for a dataset opened by Minari itself; the digest costs ~2 ms here
            check_content(source, episodes)
        return episodes, dataset_success_reward(source)
    if isinstance(source, Iterable) and not isinstance(source, str | bytes):
        return list(source), None
    raise InvalidParameterError(
        f"`dataset_or_episodes` should be a minari.MinariDataset or an iterable of episodes. Received {source!r}"
    )


def as_records(observations: Any) -> NDArray[Any]:
    """Dict observations (key -> (T, ...) arrays) as one structured array of T rows, a field per key.

    Note:
        This keeps :class:`~r2wrap.transitions.Transitions` one row per transition with Dict
        observations: ``t.observations["observation"]`` is the (N, ...) array of that key, and rows
        index, slice and concatenate as a plain array's do. Fields are in sorted key order. An array
        is returned as it is.

    Example:
        >>> rec = as_records({"observation": np.zeros((2, 3)), "desired_goal": np.ones((2, 1))})
        >>> rec.shape, rec.dtype.names, rec["observation"].shape, rec[1]["desired_goal"]
        ((2,), ('desired_goal', 'observation'), (2, 3), array([1.]))
    """
    if not isinstance(observations, Mapping):
        return np.asarray(observations)
    arrays = {key: np.asarray(observations[key]) for key in sorted(observations)}
    lengths = {len(a) for a in arrays.values()}
    if len(lengths) != 1:
        raise InvalidParameterError(
            f"Dict observations should have one length for every key. Received "
            f"{ {k: a.shape for k, a in arrays.items()} }"
        )
    out = np.empty(lengths.pop(), dtype=[(key, a.dtype, a.shape[1:]) for key, a in arrays.items()])
    for key, a in arrays.items():
        out[key] = a
    return out


def _stack(episodes: list[Any]) -> dict[str, NDArray[Any]]:
    # One concatenate per field; a per-episode loop only gathers the arrays.
    parts: dict[str, list[NDArray[Any]]] = {k: [] for k in ("obs", "next", "act", "rew", "term", "trunc")}
    for i, ep in enumerate(episodes):
        obs = as_records(ep.observations)
        n = len(np.asarray(ep.rewards))
        if n == 0 or len(obs) != n + 1:
            raise InvalidParameterError(
                f"episode {i} should have T >= 1 rewards and T+1 observations. Received {n} and {len(obs)}"
            )
        parts["obs"].append(obs[:-1])
        parts["next"].append(obs[1:])
        parts["act"].append(np.asarray(ep.actions))
        parts["rew"].append(np.asarray(ep.rewards, dtype=np.float64))
        parts["term"].append(np.asarray(ep.terminations, dtype=bool))
        parts["trunc"].append(np.asarray(ep.truncations, dtype=bool))
    return {k: np.concatenate(v) for k, v in parts.items()}


def to_transitions(
    dataset_or_episodes: Any,
    *,
    horizon: int = 5,
    bonus: float | None = None,
    gamma: float | None = None,
    success_reward: float | None = None,
    mode: Mode = "add",
    verify: bool = True,
) -> Transitions:
    """Flatten whole episodes into :class:`~r2wrap.transitions.Transitions` with R² rewards.

    Note:
        In each successful episode the L (``horizon``) non-final transitions before the success get
        the bonus b (:func:`r2wrap.relabel_rewards`); failed or truncated episodes keep their rewards.
        How an episode ended is :func:`r2wrap.episodes.episode_ends` of its last step: terminated with
        its success signal on (``infos["success"]``, else the termination itself) is a success; a
        time-limit cut never is, whatever its flag says; a last step with neither flag is no success
        either. ``success`` holds that outcome, the flags are kept as recorded.
        ``bonus=None`` takes the largest b eq. (1) allows for R, L and ``gamma``
        (:func:`r2wrap.max_bonus`); ``bonus=0`` keeps the raw rewards (SAC-Demo). R is
        ``success_reward``, else the dataset's metadata ``success_reward``, else 100. Every
        transition gets ``is_demo=True``. Dict observations (Fetch) come as a structured array with a
        field per key (:func:`as_records`): ``t.observations["desired_goal"]``. A whole
        ``MinariDataset`` is checked against its metadata's ``content_sha256`` (as
        :func:`r2wrap.datasets.load` does) unless ``verify=False``.

    Example:
        >>> from r2wrap.datasets import load
        >>> t = to_transitions(load("r2wrap/metaworld-reach-v3/expert-v0"), horizon=5, gamma=0.95)
        >>> t.rewards[t.steps_to_end <= 5][:6].round(1)
        array([ 17.1,  17.1,  17.1,  17.1,  17.1, 100. ])
        >>> bool(t.is_demo.all()), len(t.lengths)
        (True, 100)

    Args:
        dataset_or_episodes: a ``minari.MinariDataset`` or an iterable of episodes with
            ``observations`` (T+1), ``actions``, ``rewards``, ``terminations``, ``truncations``
            (T each) and optionally ``infos["success"]`` (Minari's ``EpisodeData``).
        horizon: L, the number of steps before a success that get the bonus (not the episode length); ≥ 1.
        bonus: b (None: the eq. (1) bound; 0: no relabelling).
        gamma: the learner's discount, for the bound (None: undiscounted, with an
            :class:`~r2wrap.errors.UndiscountedBoundWarning` when ``bonus`` is None).
        success_reward: R (None: from the dataset, else 100).
        mode: "add" (r + b) or "replace" (b).
        verify: check a dataset's arrays against its content digest (False: trust the file).

    Raises:
        InvalidParameterError: bad L, b, γ, R, mode or episodes.
        BonusAboveBoundError: b above the bound of eq. (1).
        CorruptDatasetError: the dataset file cannot be read, or its arrays differ from its digest.
    """
    n = validate_horizon(horizon)
    m = validate_mode(mode)
    check_flag("verify", verify)
    episodes, dataset_reward = _episodes(dataset_or_episodes, verify)
    if not episodes:
        raise InvalidParameterError("`dataset_or_episodes` holds no episodes")
    reward = validate_success_reward(
        success_reward if success_reward is not None else (dataset_reward or DEFAULT_SUCCESS_REWARD)
    )
    b = (
        default_bonus(reward, n, gamma, owner="to_transitions")
        if bonus is None
        else check_bonus(bonus, reward, n, gamma)
    )
    arrays = _stack(episodes)
    lengths = np.array([len(np.asarray(ep.rewards)) for ep in episodes], dtype=np.int64)
    flags = np.zeros(int(lengths.sum()), dtype=bool)
    flags[np.cumsum(lengths) - 1] = [success_flag(ep) for ep in episodes]
    ends = episode_ends(lengths, arrays["term"], arrays["trunc"], flags)  # a cut is never a success
    success = np.array([end.success for end in ends], dtype=bool)
    rewards = arrays["rew"] if b == 0 else relabel_rewards(arrays["rew"], success, n, b, mode=m, lengths=lengths)
    total = int(lengths.sum())
    return Transitions(
        observations=arrays["obs"],
        actions=arrays["act"],
        rewards=rewards,
        next_observations=arrays["next"],
        terminations=arrays["term"],
        truncations=arrays["trunc"],
        steps_to_end=steps_to_end(lengths),
        success=np.repeat(success, lengths),
        is_demo=np.ones(total, dtype=bool),
        raw_rewards=None if b == 0 else arrays["rew"],
    )
