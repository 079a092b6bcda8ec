"""Deterministic success rate on a separate eval env, every N steps (an SB3 callback)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from r2wrap._deps import require
from r2wrap._validate import check_int
from r2wrap.errors import InvalidParameterError
from r2wrap.success import read_success
from r2wrap.training.rng import preserved_global_rng

require("stable_baselines3")

from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402

__all__ = ["SuccessEvalCallback", "evaluate_success", "wilson_interval"]

Predict = Callable[[Any], Any]


def wilson_interval(successes: int, episodes: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % by default), by statsmodels' ``proportion_confint``.

    Note:
        ``z`` is the normal quantile, 1.96 for the 95 % interval as it is usually written (and as
        every ``curve.csv`` was written with); statsmodels takes the two-sided ``alpha`` instead,
        ``1 − erf(z / √2)`` (0.04999579 for 1.96), from which it gets 1.96 back to the last bit. No
        episodes give the whole range [0, 1].

    Example:
        >>> [round(x, 3) for x in wilson_interval(45, 50)]
        [0.786, 0.957]
        >>> wilson_interval(0, 0)
        (0.0, 1.0)
    """
    if episodes <= 0:
        return 0.0, 1.0
    proportion = require("statsmodels.stats.proportion")
    low, high = proportion.proportion_confint(
        successes, episodes, alpha=1 - math.erf(z / math.sqrt(2)), method="wilson"
    )
    return max(0.0, float(low)), min(1.0, float(high))


def evaluate_success(
    predict: Predict, env: gym.Env[Any, Any], episodes: int, *, max_episode_steps: int = 100_000
) -> dict[str, Any]:
    """Run ``episodes`` episodes with ``predict(obs) -> action``; an episode succeeds if any step does.

    Example:
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> env = TaggedEnv(success_at=[2, None], max_episode_steps=4, terminate_on_success=True)
        >>> r = evaluate_success(lambda obs: np.zeros(1), env, 4)
        >>> r["success_rate"], r["successes"], r["mean_length"]
        (0.5, 2, 3.0)

    Raises:
        InvalidParameterError: an episode runs past ``max_episode_steps`` (the env has no time limit).
    """
    successes, returns, lengths = 0, [], []
    for _ in range(episodes):
        obs, _info = env.reset()
        ret, t, success, done = 0.0, 0, False, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(predict(obs))
            ret, t = ret + float(reward), t + 1
            success = success or bool(read_success(info))
            done = bool(terminated or truncated)
            if t >= max_episode_steps and not done:
                raise InvalidParameterError(
                    f"an evaluation episode ran {t} steps without ending: give the env a time limit "
                    "(`max_episode_steps`)"
                )
        successes += int(success)
        returns.append(ret)
        lengths.append(t)
    low, high = wilson_interval(successes, episodes)
    return {
        "success_rate": successes / episodes,
        "successes": successes,
        "episodes": episodes,
        "ci_low": low,
        "ci_high": high,
        "mean_return": float(np.mean(returns)),
        "mean_length": float(np.mean(lengths)),
    }


class SuccessEvalCallback(BaseCallback):
    """Evaluate the deterministic policy's success rate at step 0, every ``every`` steps and at the end.

    Note:
        ``make_env()`` builds the eval env afresh for every evaluation (same seed, so the same goals
        every time, and nothing to checkpoint); the global generators are restored afterwards, so an
        evaluation changes nothing in the training run. Each evaluation appends a row to ``history``
        (``step``, ``success_rate``, ``successes``, ``episodes``, ``ci_low``/``ci_high`` — the 95 %
        Wilson interval —, ``mean_return``, ``mean_length``, ``eval_seconds``, plus ``extra()``) and
        logs ``eval/success_rate`` and ``eval/mean_length`` to the SB3 logger (TensorBoard). A
        resumed run passes the history it restored: the next evaluation follows the last one.
        Not SB3's ``EvalCallback``: that one steps one eval env kept for the whole run (its state
        and the global generators carry over from one evaluation to the next), counts ``eval_freq``
        in ``on_step`` calls (steps / ``n_envs``) rather than env steps, reports a mean return
        without an interval, and has no history to resume from.

    Args:
        make_env: builds the eval env.
        every: steps between evaluations.
        episodes: episodes per evaluation.
        history: the rows so far (appended to in place).
        extra: more columns for each row (the R² bonus and ζ).
        on_eval: called with each new row.
        at_start: evaluate before the first step when ``history`` is empty.
    """

    def __init__(
        self,
        make_env: Callable[[], gym.Env[Any, Any]],
        every: int,
        episodes: int,
        history: list[dict[str, Any]] | None = None,
        *,
        extra: Callable[[], dict[str, Any]] | None = None,
        on_eval: Callable[[dict[str, Any]], None] | None = None,
        at_start: bool = True,
    ) -> None:
        super().__init__()
        self.make_env, self.every, self.episodes = make_env, check_int("every", every), check_int("episodes", episodes)
        self.history: list[dict[str, Any]] = [] if history is None else history
        self.extra, self.on_eval, self.at_start = extra, on_eval, at_start

    @property
    def next_step(self) -> int:
        """The step of the next periodic evaluation."""
        last = self.history[-1]["step"] if self.history else 0
        return (int(last) // self.every + 1) * self.every

    def evaluate(self) -> dict[str, Any]:
        """Evaluate now and record the row."""
        start = time.perf_counter()
        with preserved_global_rng():
            env = self.make_env()
            try:
                result = evaluate_success(
                    lambda obs: self.model.predict(obs, deterministic=True)[0], env, self.episodes
                )
            finally:
                env.close()
        row = {"step": int(self.num_timesteps), **result, "eval_seconds": round(time.perf_counter() - start, 3)}
        if self.extra is not None:
            row.update(self.extra())
        self.history.append(row)
        self.logger.record("eval/success_rate", row["success_rate"])
        self.logger.record("eval/mean_length", row["mean_length"])
        self.logger.dump(self.num_timesteps)
        if self.on_eval is not None:
            self.on_eval(row)
        return row

    def _on_training_start(self) -> None:
        if self.at_start and not self.history:
            self.evaluate()

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next_step:
            self.evaluate()
        return True

    def _on_training_end(self) -> None:
        if not self.history or self.history[-1]["step"] != self.num_timesteps:
            self.evaluate()
