"""R² with Stable-Baselines3's TD3: the same callback and demonstrations serve any off-policy learner.

python examples/td3_r2.py --task reach-v3 --steps 20000
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, fields

import numpy as np
from stable_baselines3 import TD3
from stable_baselines3.common.noise import NormalActionNoise

from r2wrap.datasets import dataset_id, load
from r2wrap.sb3 import R2Callback, add_demonstrations
from r2wrap.tasks import make_env


@dataclass
class Args:
    task: str = "button-press-v3"
    """a Meta-World v3 task of r2wrap.tasks.TASKS, in R² form"""
    dataset: str = ""
    """the Minari dataset of demonstrations (empty: the task's shipped expert dataset)"""
    steps: int = 20_000
    """env steps to train for"""
    horizon: int = 5
    """L: how many steps before each success get the bonus"""
    gamma: float = 0.95
    """the discount (the bound of the bonus depends on it)"""
    action_noise: float = 0.1
    """std of TD3's Gaussian exploration noise"""
    seed: int = 0
    """seed of the env's goals and of TD3"""
    eval_episodes: int = 50
    """deterministic evaluation episodes at the end"""


def parse(cls: type[Args]) -> Args:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for f in fields(cls):
        p.add_argument("--" + f.name.replace("_", "-"), type=type(f.default), default=f.default)
    return cls(**vars(p.parse_args()))


def evaluate(model: TD3, env, episodes: int) -> float:
    wins = 0
    for _ in range(episodes):
        obs, _ = env.reset()
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(model.predict(obs, deterministic=True)[0])
            done = terminated or truncated
        wins += bool(info["is_success"])
    return wins / episodes


if __name__ == "__main__":
    args = parse(Args)
    env = make_env(args.task, seed=args.seed, gamma=args.gamma)
    dim = env.action_space.shape[0]
    model = TD3(
        "MlpPolicy", env, learning_rate=1e-3, buffer_size=100_000, learning_starts=min(1000, args.steps // 2),
        batch_size=64, gamma=args.gamma, policy_kwargs=dict(net_arch=[64, 64]), seed=args.seed,
        action_noise=NormalActionNoise(np.zeros(dim), args.action_noise * np.ones(dim)),
    )  # fmt: skip
    # Nothing below is specific to TD3: the callback only touches model.replay_buffer.
    n = add_demonstrations(
        model.replay_buffer, load(args.dataset or dataset_id(args.task)), horizon=args.horizon, gamma=args.gamma
    )
    print(f"{n} demonstration transitions written")
    callback = R2Callback(horizon=args.horizon)
    model.learn(args.steps, callback=callback)
    rate = evaluate(model, make_env(args.task, seed=args.seed + 1000, gamma=args.gamma), args.eval_episodes)
    print(f"success rate over {args.eval_episodes} episodes: {rate:.2f} (bonus now {callback.schedule.value:.2f})")
