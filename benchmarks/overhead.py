"""Overhead of R² against the plain baseline, as ratios measured in one run.

Run: ``.venv/bin/python benchmarks/overhead.py`` (or ``make bench``); about 7 minutes on 2 idle
cores, much longer when other processes share them. Each round prints a progress line to stderr (the measure, the
round, the time so far). Writes ``benchmarks/results/overhead.json`` and prints a Markdown table.

Each comparison alternates the two variants over several rounds and reports the median ratio, so
drift of the machine's speed hits both sides alike. Targets: wrapper step ≤ 1.03× a
Meta-World step, ``R2ReplayBuffer.sample`` ≤ 1.15× SB3's ``ReplayBuffer.sample`` at batch 256,
SAC with R² ≥ 0.97× plain SAC steps/s.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

import r2wrap
from r2wrap.testing.envs import TaggedEnv

warnings.filterwarnings("ignore")
RESULTS = Path(__file__).parent / "results" / "overhead.json"


START = time.perf_counter()


def progress(text: str) -> None:
    """One line on stderr, with the time since the start (the table goes to stdout)."""
    print(f"[{time.perf_counter() - START:6.0f} s] {text}", file=sys.stderr, flush=True)


def alternate(
    a: Callable[[], float], b: Callable[[], float], rounds: int, label: str = ""
) -> tuple[float, float, float]:
    """Median seconds of a and b over alternating rounds, and the median of per-round ratios b/a."""
    ta, tb, ratios = [], [], []
    for i in range(rounds):
        x, y = a(), b()
        ta.append(x)
        tb.append(y)
        ratios.append(y / x)
        progress(f"{label}: round {i + 1}/{rounds}, ratio {y / x:.3f}")
    return statistics.median(ta), statistics.median(tb), statistics.median(ratios)


def metaworld_env() -> gym.Env:
    import metaworld  # noqa: F401  (registers Meta-World/MT1)

    return gym.make("Meta-World/MT1", env_name="reach-v3", seed=0, max_episode_steps=150)


def time_steps(env: gym.Env, n: int) -> float:
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(n, *env.action_space.shape)).astype(np.float32)
    env.reset(seed=0)
    start = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return time.perf_counter() - start


def bench_wrapper(rounds: int, n: int) -> dict[str, float]:
    raw = metaworld_env()
    wrapped = r2wrap.RewardRelabelWrapper(metaworld_env(), horizon=5, gamma=0.95)
    ta, tb, ratio = alternate(lambda: time_steps(raw, n), lambda: time_steps(wrapped, n), rounds, "wrapper step")
    return {"raw_step_us": ta / n * 1e6, "wrapped_step_us": tb / n * 1e6, "ratio": ratio}


def filled_buffers(size: int, n_envs: int = 1):
    from stable_baselines3.common.buffers import ReplayBuffer

    from r2wrap.sb3 import R2ReplayBuffer

    obs_space = gym.spaces.Box(-np.inf, np.inf, (39,), np.float32)
    act_space = gym.spaces.Box(-1, 1, (4,), np.float32)
    plain = ReplayBuffer(size, obs_space, act_space, device="cpu", n_envs=n_envs)
    r2 = R2ReplayBuffer(size, obs_space, act_space, device="cpu", n_envs=n_envs, horizon=5, gamma=0.95)
    rng = np.random.default_rng(0)
    t = 0
    for _ in range(size // n_envs):
        t += 1
        done = rng.random() < 0.01 or t >= 150
        success = done and rng.random() < 0.5
        obs = rng.standard_normal((n_envs, 39)).astype(np.float32)
        act = rng.uniform(-1, 1, (n_envs, 4)).astype(np.float32)
        rew = np.full(n_envs, 100.0 * success)
        d = np.full(n_envs, done)
        infos = [{"is_success": success, "TimeLimit.truncated": done and not success}] * n_envs
        plain.add(obs, obs, act, rew, d, infos)
        r2.add(obs, obs, act, rew, d, infos)
        if done:
            t = 0
    return plain, r2


def bench_sample(rounds: int, n: int, batch: int = 256, size: int = 100_000) -> dict[str, float]:
    progress(f"sample: filling two buffers of {size} transitions")
    plain, r2 = filled_buffers(size)

    def sampler(buf) -> Callable[[], float]:
        def run() -> float:
            start = time.perf_counter()
            for _ in range(n):
                buf.sample(batch)
            return time.perf_counter() - start

        return run

    ta, tb, ratio = alternate(sampler(plain), sampler(r2), rounds, "sample(256)")
    return {"plain_sample_us": ta / n * 1e6, "r2_sample_us": tb / n * 1e6, "ratio": ratio, "batch": batch}


def collect_time(callback: bool, n: int) -> float:
    from stable_baselines3 import SAC

    from r2wrap.sb3 import R2Callback

    env = r2wrap.RewardRelabelWrapper(
        TaggedEnv(success_at=[20, None, 35], max_episode_steps=50), horizon=5, gamma=0.99
    )  # SB3 SAC's default gamma
    model = SAC("MlpPolicy", env, learning_starts=10**9, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")
    start = time.perf_counter()
    model.learn(n, callback=R2Callback(horizon=5) if callback else None)
    return time.perf_counter() - start


def bench_callback(rounds: int, n: int) -> dict[str, float]:
    ta, tb, ratio = alternate(
        lambda: collect_time(False, n), lambda: collect_time(True, n), rounds, "SB3 collect, R2Callback"
    )
    return {"collect_step_us": ta / n * 1e6, "callback_us_per_step": (tb - ta) / n * 1e6, "collect_ratio": ratio}


def sac_time(variant: str, steps: int) -> float:
    import torch
    from stable_baselines3 import SAC

    from r2wrap.sb3 import R2Callback, R2ReplayBuffer

    torch.set_num_threads(1)
    env = r2wrap.RewardRelabelWrapper(metaworld_env(), horizon=5, gamma=0.95)
    kwargs: dict = {
        "policy_kwargs": {"net_arch": [64, 64]},
        "batch_size": 64,
        "gamma": 0.95,
        "learning_starts": 200,
        "seed": 0,
        "device": "cpu",
    }
    if variant == "buffer":
        kwargs |= {"replay_buffer_class": R2ReplayBuffer, "replay_buffer_kwargs": {"horizon": 5, "gamma": 0.95}}
    model = SAC("MlpPolicy", env, **kwargs)
    start = time.perf_counter()
    model.learn(steps, callback=R2Callback(horizon=5) if variant == "callback" else None)
    return time.perf_counter() - start


def bench_sac(rounds: int, steps: int) -> dict[str, float]:
    plain_cb = alternate(
        lambda: sac_time("plain", steps), lambda: sac_time("callback", steps), rounds, "SAC, R2Callback"
    )
    plain_buf = alternate(
        lambda: sac_time("plain", steps), lambda: sac_time("buffer", steps), rounds, "SAC, R2ReplayBuffer"
    )
    return {
        "plain_steps_per_s": steps / plain_cb[0],
        "callback_steps_per_s": steps / plain_cb[1],
        "callback_speed_ratio": 1 / plain_cb[2],
        "buffer_steps_per_s": steps / plain_buf[1],
        "buffer_speed_ratio": 1 / plain_buf[2],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a short smoke run (numbers not meaningful)")
    args = parser.parse_args()
    q = args.quick
    results = {
        "wrapper": bench_wrapper(rounds=3 if q else 11, n=300 if q else 3000),
        "sample": bench_sample(rounds=3 if q else 7, n=200 if q else 3000, size=5_000 if q else 100_000),
        "callback": bench_callback(rounds=3 if q else 5, n=300 if q else 5000),
        "sac": bench_sac(rounds=1 if q else 5, steps=300 if q else 3000),
    }
    progress("done")
    if not q:
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    w, s, c, sac = results["wrapper"], results["sample"], results["callback"], results["sac"]
    print("| measure | baseline | with R² | ratio | target |")
    print("|---|---|---|---|---|")
    print(
        f"| Meta-World reach-v3 step | {w['raw_step_us']:.1f} µs | {w['wrapped_step_us']:.1f} µs "
        f"| {w['ratio']:.3f}× | ≤ 1.03× |"
    )
    print(
        f"| sample(256), 100k transitions | {s['plain_sample_us']:.1f} µs | {s['r2_sample_us']:.1f} µs "
        f"| {s['ratio']:.3f}× | ≤ 1.15× |"
    )
    print(
        f"| SB3 collect step (no training), callback | {c['collect_step_us']:.1f} µs "
        f"| +{c['callback_us_per_step']:.1f} µs | {c['collect_ratio']:.3f}× | — |"
    )
    print(
        f"| SAC [64,64] steps/s, R2Callback | {sac['plain_steps_per_s']:.0f} | {sac['callback_steps_per_s']:.0f} "
        f"| {sac['callback_speed_ratio']:.3f}× | ≥ 0.97× |"
    )
    print(
        f"| SAC [64,64] steps/s, R2ReplayBuffer | {sac['plain_steps_per_s']:.0f} | {sac['buffer_steps_per_s']:.0f} "
        f"| {sac['buffer_speed_ratio']:.3f}× | ≥ 0.97× |"
    )


if __name__ == "__main__":
    main()
