"""A tagged test env: every observation says which env, episode and step it is."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from r2wrap._validate import check_int
from r2wrap.errors import InvalidParameterError

__all__ = ["BACKENDS", "SuccessPattern", "TaggedEnv", "make_tagged_vec_env", "tagged_envs"]

#: The vector-env classes :func:`make_tagged_vec_env` can build.
BACKENDS: tuple[str, ...] = ("sb3", "gymnasium")

SuccessPattern = int | None | Sequence[int | None] | Callable[[int], int | None]


class TaggedEnv(gym.Env[Any, np.ndarray]):
    """A tiny env with a scripted success step, for tests of relabelling semantics.

    Note:
        The observation is ``[env_id, episode, step]`` (float32), so a transition found anywhere
        (a replay buffer, a dataset) tells where it came from. ``success_at`` gives the step (1-based)
        on which episode ``k`` reports success: an int for every episode, a sequence cycled over
        episodes, a function of the episode index, or None for never. Episodes are cut (truncated) at
        ``max_episode_steps``. The env's reward is 1 on success, else 0; success is in
        ``info[success_key]`` (no success signal at all with ``success_key=None``). Like Meta-World, it
        does not end the episode on success unless ``terminate_on_success=True``. Actions are ignored.
        With ``observation_key`` the observation is a ``Dict`` space holding the tag under that key
        (for dict replay buffers).

    Example:
        >>> env = TaggedEnv(success_at=[2, None], max_episode_steps=3, env_id=7)
        >>> env.reset(seed=0)[0]
        array([7., 0., 0.], dtype=float32)
        >>> [env.step(np.zeros(1))[1:4] for _ in range(2)]
        [(0.0, False, False), (1.0, False, False)]
        >>> env.reset()[0], [env.step(np.zeros(1))[3] for _ in range(3)]
        (array([7., 1., 0.], dtype=float32), [False, False, True])
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        success_at: SuccessPattern = 3,
        max_episode_steps: int = 10,
        env_id: int = 0,
        success_key: str | None = "success",
        obs_dim: int = 3,
        terminate_on_success: bool = False,
        observation_key: str | None = None,
    ) -> None:
        check_int("obs_dim", obs_dim, 3)
        self.success_at, self.max_episode_steps = success_at, check_int("max_episode_steps", max_episode_steps)
        self.env_id, self.success_key = int(env_id), success_key
        self.terminate_on_success = bool(terminate_on_success)
        self.observation_key = observation_key
        box = gym.spaces.Box(-np.inf, np.inf, shape=(obs_dim,), dtype=np.float32)
        self.tag_space = box
        self.observation_space: gym.spaces.Space[Any] = (
            box if observation_key is None else gym.spaces.Dict({observation_key: box})
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.episode, self.t = -1, 0

    def success_step(self, episode: int) -> int | None:
        """The step (1-based) at which ``episode`` succeeds, or None."""
        pat = self.success_at
        if callable(pat):
            return pat(episode)
        if pat is None or isinstance(pat, int | np.integer):
            return None if pat is None else int(pat)
        return pat[episode % len(pat)]

    def _obs(self) -> Any:
        obs = np.zeros(self.tag_space.shape, dtype=np.float32)
        obs[:3] = (self.env_id, self.episode, self.t)
        return obs if self.observation_key is None else {self.observation_key: obs}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        self.episode, self.t = self.episode + 1, 0
        return self._obs(), ({} if self.success_key is None else {self.success_key: False})

    def step(self, action: np.ndarray) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        self.t += 1
        success = self.success_step(self.episode) == self.t
        terminated = success and self.terminate_on_success
        truncated = self.t >= self.max_episode_steps and not terminated
        info: dict[str, Any] = {} if self.success_key is None else {self.success_key: success}
        return self._obs(), float(success), terminated, truncated, info


def _tagged_factory(
    env_id: int, pattern: SuccessPattern, r2: bool, wrapper_kwargs: dict[str, Any], env_kwargs: dict[str, Any]
) -> Callable[[], gym.Env[Any, Any]]:
    def make() -> gym.Env[Any, Any]:
        env: gym.Env[Any, Any] = TaggedEnv(success_at=pattern, env_id=env_id, **env_kwargs)
        if r2:
            from r2wrap.wrapper import RewardRelabelWrapper

            env = RewardRelabelWrapper(env, **wrapper_kwargs)
        return env

    return make


def make_tagged_vec_env(
    n_envs: int,
    success_at: SuccessPattern = 3,
    *,
    patterns: Sequence[SuccessPattern] | None = None,
    backend: str = "sb3",
    r2: bool = True,
    success_reward: float = 100.0,
    schedule: Any = None,
    gamma: float | None = None,
    autoreset_mode: str | None = None,
    **env_kwargs: Any,
) -> Any:
    """``n_envs`` tagged envs in one vector env; sub-env ``i`` has ``env_id=i``.

    Note:
        With ``r2=True`` (default) each sub-env is wrapped in
        :class:`~r2wrap.wrapper.RewardRelabelWrapper` (reward R on the success step, end on success,
        ``schedule`` passed through so the wrappers read the learner's ζ), which is the R² form
        :func:`r2wrap.testing.assert_relabelled` expects. ``patterns`` gives each sub-env its own
        success pattern (one entry per env), else all share ``success_at``. ``backend="sb3"`` builds
        SB3's ``DummyVecEnv``; ``"gymnasium"`` builds ``gymnasium.vector.SyncVectorEnv``
        (``autoreset_mode`` passed on, e.g. ``"SameStep"``). Other keyword arguments go to
        :class:`TaggedEnv` (``max_episode_steps``, ``obs_dim``, ``observation_key``, ...).

    Example:
        >>> venv = make_tagged_vec_env(2, success_at=[2, None], max_episode_steps=3, backend="gymnasium")
        >>> obs, _ = venv.reset(seed=0)
        >>> obs[:, :3]
        array([[0., 0., 0.],
               [1., 0., 0.]], dtype=float32)
        >>> obs, rewards, terminated, truncated, infos = venv.step(venv.action_space.sample())
        >>> obs, rewards, terminated, truncated, infos = venv.step(venv.action_space.sample())
        >>> rewards, terminated
        (array([100., 100.]), array([ True,  True]))

    Args:
        n_envs: number of sub-envs (≥ 1).
        success_at: the success pattern of every sub-env (see :class:`TaggedEnv`).
        patterns: one success pattern per sub-env, instead of ``success_at``.
        backend: "sb3" or "gymnasium".
        r2: wrap each sub-env in :class:`~r2wrap.wrapper.RewardRelabelWrapper`.
        success_reward: R, for the wrapper.
        schedule: the learner's :class:`~r2wrap.schedule.BonusSchedule`, for the wrappers' reports.
        gamma: the learner's discount, for the wrappers' reports (None: the undiscounted bound, which
            warns; ignored with ``schedule``).
        autoreset_mode: gymnasium's autoreset mode (gymnasium backend only).
        **env_kwargs: passed to :class:`TaggedEnv`.

    Raises:
        InvalidParameterError: ``n_envs`` < 1, ``patterns`` of the wrong length, an unknown backend.
        DependencyNotInstalled: ``backend="sb3"`` without stable-baselines3.
    """
    check_int("n_envs", n_envs)
    if backend not in BACKENDS:
        raise InvalidParameterError(f"`backend` should be one of {BACKENDS}. Received {backend!r}")
    if patterns is not None and len(patterns) != n_envs:
        raise InvalidParameterError(
            f"`patterns` should hold one success pattern per env ({n_envs}). Received {len(patterns)}"
        )
    pats = list(patterns) if patterns is not None else [success_at] * int(n_envs)
    wrapper_kwargs: dict[str, Any] = {"success_reward": success_reward, "terminate_on_success": True}
    if schedule is not None:
        wrapper_kwargs["schedule"] = schedule
    elif gamma is not None:
        wrapper_kwargs["gamma"] = gamma
    fns = [_tagged_factory(i, pats[i], r2, wrapper_kwargs, env_kwargs) for i in range(int(n_envs))]
    if backend == "sb3":
        from r2wrap._deps import require

        return require("stable_baselines3.common.vec_env").DummyVecEnv(fns)
    extra: dict[str, Any] = {} if autoreset_mode is None else {"autoreset_mode": autoreset_mode}
    return gym.vector.SyncVectorEnv(fns, **extra)


def tagged_envs(env: Any) -> dict[int, TaggedEnv]:
    """The :class:`TaggedEnv` instances inside ``env``, by ``env_id``.

    ``env`` may be a (wrapped) TaggedEnv, a sequence or mapping of them, a gymnasium vector env or an SB3
    ``VecEnv`` (``VecEnvWrapper`` layers such as ``VecNormalize`` are looked through).

    Example:
        >>> sorted(tagged_envs(make_tagged_vec_env(3, backend="gymnasium")))
        [0, 1, 2]

    Raises:
        InvalidParameterError: something that holds no TaggedEnv, or two sub-envs with the same ``env_id``.
    """
    while hasattr(env, "venv"):  # SB3 VecEnvWrapper
        env = env.venv
    if hasattr(env, "envs"):  # DummyVecEnv, SyncVectorEnv
        items = list(env.envs)
    elif isinstance(env, gym.Env):
        items = [env]
    elif isinstance(env, Mapping):  # what this function returns
        items = list(env.values())
    elif isinstance(env, Sequence):
        items = list(env)
    else:
        raise InvalidParameterError(
            f"`env` should be a TaggedEnv, a sequence of them or a vector env of them. Received {env!r}"
        )
    out: dict[int, TaggedEnv] = {}
    for item in items:
        base = item.unwrapped if isinstance(item, gym.Env) else item
        if not isinstance(base, TaggedEnv):
            raise InvalidParameterError(f"`env` should hold only TaggedEnv instances. Received {item!r}")
        if base.env_id in out:
            raise InvalidParameterError(
                f"`env` holds two TaggedEnv with env_id={base.env_id}; give each sub-env its own env_id"
            )
        out[base.env_id] = base
    return out
