"""SAC with R² in CleanRL's layout: one file, the networks and the update written out.

CleanRL's ``sac_continuous_action.py`` with two changes: r2wrap's R² replay buffer stands where SB3's
``ReplayBuffer`` stood (the shipped demonstrations kept apart, half of every batch; each successful
episode's last L steps get the bonus b·(1 − ζ)), and the settings are those of ``r2wrap train
--method r2`` (SB3's SAC, recipe ``best``) instead of CleanRL's MuJoCo ones: [64, 64] ReLU nets with a
LayerNorm critic, goal-relative features on Meta-World, Adam lr 1e-3 with weight decay 1e-4, batch
64, γ 0.95, one actor update per step, log σ clipped to [−20, 2], α auto-tuned from 0.2 with SB3's
loss, the critic loss halved as SB3's; evaluation as r2wrap train's (50 deterministic episodes on an
env seeded seed + 1000000, at step 0, every 2500 steps and at the end).

The buffer reads the SB3 convention: ``done = terminated or truncated`` and, per env, an info dict
that holds the success flag and ``TimeLimit.truncated`` (``sb3_step`` turns the vector env's
output into that). Observations go to it as the vector env hands them.

python examples/cleanrl_sac_r2.py --env-id button-press-v3 --total-timesteps 25000
"""

from __future__ import annotations

import argparse
import csv
import itertools
import random
import time
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from r2wrap.baselines.registry import recipe_env_options
from r2wrap.datasets import dataset_id, fit_to_env, load, to_transitions
from r2wrap.sb3 import R2DemoMixReplayBuffer, R2ReplayBuffer
from r2wrap.training.envs import env_maker


@dataclass
class Args:
    exp_name: str = Path(__file__).stem
    """the name of this experiment"""
    seed: int = 0
    """seed of the experiment"""
    torch_deterministic: bool = True
    """if toggled, `torch.backends.cudnn.deterministic=True`"""
    cuda: bool = False
    """if toggled, cuda will be used when available"""
    threads: int = 1
    """torch threads"""

    # Algorithm specific arguments
    env_id: str = "button-press-v3"
    """the task (a Meta-World task of r2wrap.tasks.TASKS, in R² form), or a Gymnasium id"""
    total_timesteps: int = 25_000
    """total timesteps of the experiment"""
    num_envs: int = 1
    """the number of parallel game environments"""
    buffer_size: int = 100_000
    """the online replay memory buffer size (the demonstrations are kept apart)"""
    gamma: float = 0.95
    """the discount factor gamma (the bound of the bonus depends on it)"""
    tau: float = 0.005
    """target smoothing coefficient"""
    batch_size: int = 64
    """the batch size of sample from the replay memory"""
    learning_starts: int = 1_000
    """timestep to start learning (random actions before)"""
    policy_lr: float = 1e-3
    """the learning rate of the policy network optimizer"""
    q_lr: float = 1e-3
    """the learning rate of the Q network optimizer (and of α)"""
    weight_decay: float = 1e-4
    """Adam weight decay of the policy and the Q networks"""
    policy_frequency: int = 1
    """the frequency of training policy (delayed)"""
    target_network_frequency: int = 1
    """the frequency of updates for the target networks"""
    alpha: float = 0.2
    """entropy regularization coefficient (its initial value with --autotune)"""
    autotune: bool = True
    """automatic tuning of the entropy coefficient (target entropy −dim(A))"""
    hidden_size: int = 64
    """width of the two hidden layers of the actor and of each Q network"""
    critic_layer_norm: bool = True
    """a LayerNorm after every hidden layer of each Q network"""

    # R² specific arguments
    demos: str = ""
    """the demonstrations' dataset id (empty: the task's shipped expert dataset; "none": no demonstrations)"""
    demo_fraction: float = 0.5
    """the share of every batch drawn from the demonstrations"""
    horizon: int = 5
    """L: how many steps before each success get the bonus (b is the largest eq. (1) allows)"""
    relative_features: bool = True
    """goal-relative features on Meta-World (goal − hand, goal − object, object − hand, their lengths)"""

    # Evaluation
    eval_every: int = 2_500
    """timesteps between evaluations (also one at step 0 and one at the end)"""
    eval_episodes: int = 50
    """deterministic evaluation episodes, on an env rebuilt with the same seed each time"""
    eval_seed: int = -1
    """seed of the evaluation env (-1: seed + 1000000, as r2wrap train)"""
    curve_csv: str = ""
    """write one row per evaluation to this CSV (empty: print only)"""


def parse_args() -> Args:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for f in fields(Args):
        flag = "--" + f.name.replace("_", "-")
        if isinstance(f.default, bool):
            p.add_argument(flag, action=argparse.BooleanOptionalAction, default=f.default)
        else:
            p.add_argument(flag, type=type(f.default), default=f.default)
    return Args(**vars(p.parse_args()))


def mlp(sizes: list[int], layer_norm: bool) -> nn.Sequential:
    layers: list[nn.Module] = []
    for fan_in, fan_out in itertools.pairwise(sizes[:-1]):
        layers += [nn.Linear(fan_in, fan_out), *([nn.LayerNorm(fan_out)] if layer_norm else []), nn.ReLU()]
    return nn.Sequential(*layers, nn.Linear(sizes[-2], sizes[-1]))


class SoftQNetwork(nn.Module):
    def __init__(self, env: gym.vector.VectorEnv, hidden: int, layer_norm: bool) -> None:
        super().__init__()
        n_in = int(np.prod(env.single_observation_space.shape) + np.prod(env.single_action_space.shape))
        self.net = mlp([n_in, hidden, hidden, 1], layer_norm)

    def forward(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([x, a], 1))


LOG_STD_MAX = 2
LOG_STD_MIN = -20  # SB3's clip; CleanRL squashes log σ into [−5, 2] with a tanh instead


class Actor(nn.Module):
    """A tanh-squashed Gaussian on [−1, 1], the scale SB3 stores actions (and the demos) on."""

    def __init__(self, env: gym.vector.VectorEnv, hidden: int) -> None:
        super().__init__()
        n_obs, n_act = int(np.prod(env.single_observation_space.shape)), int(np.prod(env.single_action_space.shape))
        self.fc1, self.fc2 = nn.Linear(n_obs, hidden), nn.Linear(hidden, hidden)
        self.fc_mean, self.fc_logstd = nn.Linear(hidden, n_act), nn.Linear(hidden, n_act)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = F.relu(self.fc2(F.relu(self.fc1(x))))
        return self.fc_mean(x), torch.clamp(self.fc_logstd(x), LOG_STD_MIN, LOG_STD_MAX)

    def get_action(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        mean, log_std = self(x)
        normal = torch.distributions.Normal(mean, log_std.exp())
        x_t = normal.rsample()  # reparameterization trick (mean + std * N(0,1))
        y_t = torch.tanh(x_t)
        log_prob = (normal.log_prob(x_t) - torch.log(1 - y_t.pow(2) + 1e-6)).sum(1, keepdim=True)
        return y_t, log_prob, torch.tanh(mean)


def to_env(action: np.ndarray, space: gym.spaces.Box) -> np.ndarray:
    """[−1, 1] → the env's units."""
    return space.low + (action + 1.0) * (space.high - space.low) / 2.0


def from_env(action: np.ndarray, space: gym.spaces.Box) -> np.ndarray:
    """The env's units → [−1, 1] (SB3's ``scale_action``)."""
    return 2.0 * (action - space.low) / (space.high - space.low) - 1.0


def sb3_step(next_obs: np.ndarray, terminations: np.ndarray, truncations: np.ndarray, infos: dict[str, Any]):
    """A vector env step (autoreset on the same step) as SB3's buffers take it: the true next
    observations, ``done = terminated | truncated``, and one info dict per env with the step's success
    flag and ``TimeLimit.truncated`` (a time-limit cut bootstraps and counts as a failure in ζ)."""
    dones = terminations | truncations
    real_next_obs = next_obs.copy()
    per_env = []
    for i, done in enumerate(dones):
        source = infos["final_info"] if done else infos  # a finished episode's last info; infos: the reset's
        info = {k: bool(source[k][i]) for k in SUCCESS_KEYS if k in source and source[f"_{k}"][i]}
        info["TimeLimit.truncated"] = bool(truncations[i] and not terminations[i])
        if done:
            real_next_obs[i] = infos["final_obs"][i]
        per_env.append(info)
    return real_next_obs, dones, per_env


SUCCESS_KEYS = ("is_success", "success")  # what r2wrap's wrapper and Meta-World write


def evaluate(actor: Actor, make, seed: int, episodes: int, device: torch.device) -> dict[str, float]:
    """r2wrap train's protocol: the env built afresh with one seed (the same goals each time), the
    deterministic (squashed-mean) policy, an episode a success if any of its steps is."""
    env, wins, lengths = make(seed), 0, []
    for _ in range(episodes):
        obs, _ = env.reset()
        done, success, t = False, False, 0
        while not done:
            with torch.no_grad():
                _, _, mean = actor.get_action(torch.as_tensor(obs, dtype=torch.float32, device=device)[None])
            obs, _, terminated, truncated, info = env.step(to_env(mean[0].cpu().numpy(), env.action_space))
            success, done, t = success or bool(info.get("is_success", False)), terminated or truncated, t + 1
        wins, lengths = wins + success, [*lengths, t]
    env.close()
    return {"success_rate": wins / episodes, "successes": wins, "mean_length": float(np.mean(lengths))}


COLUMNS = ("step", "success_rate", "successes", "episodes", "mean_length", "bonus", "zeta", "finished_episodes",
           "eval_seconds", "wall_seconds")  # fmt: skip


if __name__ == "__main__":
    args = parse_args()
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    torch.backends.cudnn.deterministic = args.torch_deterministic
    torch.set_num_threads(args.threads)
    device = torch.device("cuda" if torch.cuda.is_available() and args.cuda else "cpu")

    # env setup: the task in R² form (R = 100 on success, the episode ends there)
    env_options = recipe_env_options(args.env_id) if args.relative_features else {}
    make = env_maker(args.env_id, env_options, {"gamma": args.gamma, "horizon": args.horizon})
    envs = gym.vector.SyncVectorEnv(
        [lambda i=i: make(args.seed + i) for i in range(args.num_envs)],
        autoreset_mode=gym.vector.AutoresetMode.SAME_STEP,
    )
    act_space = envs.single_action_space
    assert isinstance(act_space, gym.spaces.Box), "only continuous action space is supported"

    actor = Actor(envs, args.hidden_size).to(device)
    qf1, qf2 = (SoftQNetwork(envs, args.hidden_size, args.critic_layer_norm).to(device) for _ in range(2))
    qf1_target, qf2_target = (SoftQNetwork(envs, args.hidden_size, args.critic_layer_norm).to(device) for _ in range(2))
    qf1_target.load_state_dict(qf1.state_dict())
    qf2_target.load_state_dict(qf2.state_dict())
    q_params = list(qf1.parameters()) + list(qf2.parameters())
    q_optimizer = torch.optim.Adam(q_params, lr=args.q_lr, weight_decay=args.weight_decay)
    actor_optimizer = torch.optim.Adam(actor.parameters(), lr=args.policy_lr, weight_decay=args.weight_decay)

    # Automatic entropy tuning
    if args.autotune:
        target_entropy = -float(np.prod(act_space.shape))
        log_alpha = torch.tensor([np.log(args.alpha)], dtype=torch.float32, device=device, requires_grad=True)
        alpha = log_alpha.exp().item()
        a_optimizer = torch.optim.Adam([log_alpha], lr=args.q_lr)
    else:
        alpha = args.alpha

    # The R² buffer: the demos (their observations in the env's form) labelled from its schedule, kept
    # apart and drawn as demo_fraction of every batch; gamma given, since the bound depends on it.
    demos = None
    if args.demos != "none":
        demos = to_transitions(load(args.demos or dataset_id(args.env_id)), bonus=0.0)
        demos = fit_to_env(demos, envs.envs[0])
    buffer_class = R2ReplayBuffer if demos is None else R2DemoMixReplayBuffer
    mix = {} if demos is None else {"demo_fraction": args.demo_fraction, "demos": demos}
    rb = buffer_class(args.buffer_size, envs.single_observation_space, act_space, device, n_envs=args.num_envs,
                      horizon=args.horizon, gamma=args.gamma, **mix)  # fmt: skip
    if demos is not None:
        print(f"{len(demos)} demonstration transitions written; bonus {rb.schedule.value:.2f}", flush=True)

    eval_seed = args.seed + 1_000_000 if args.eval_seed < 0 else args.eval_seed
    if args.curve_csv:
        Path(args.curve_csv).parent.mkdir(parents=True, exist_ok=True)
        with open(args.curve_csv, "w", newline="") as f:
            csv.writer(f).writerow(COLUMNS)
    start_time, finished, history = time.time(), 0, []

    def record(step: int) -> None:
        t0 = time.time()
        row = {"step": step, **evaluate(actor, make, eval_seed, args.eval_episodes, device),
               "episodes": args.eval_episodes, "bonus": rb.schedule.value, "zeta": rb.schedule.success_rate,
               "finished_episodes": finished, "eval_seconds": round(time.time() - t0, 2),
               "wall_seconds": round(time.time() - start_time, 1)}  # fmt: skip
        history.append(row)
        print(f"eval at {step} steps: success rate {row['success_rate']:.2f} ({row['successes']}/{row['episodes']}), "
              f"bonus {row['bonus']:.2f}", flush=True)  # fmt: skip
        if args.curve_csv:
            with open(args.curve_csv, "a", newline="") as f:
                csv.writer(f).writerow([row[c] for c in COLUMNS])

    record(0)
    # start the game
    envs.action_space.seed(args.seed)
    obs, _ = envs.reset(seed=args.seed)
    for global_step in range(0, args.total_timesteps, args.num_envs):  # env steps taken before this one
        # ALGO LOGIC: put action logic here
        if global_step < args.learning_starts:
            actions = from_env(envs.action_space.sample(), act_space)
        else:
            with torch.no_grad():
                actions, _, _ = actor.get_action(torch.as_tensor(obs, dtype=torch.float32, device=device))
            actions = actions.cpu().numpy()

        # execute the game
        next_obs, rewards, terminations, truncations, infos = envs.step(to_env(actions, act_space))

        # The true next observations, the episode ends and their success, as SB3's buffers read them;
        # the buffer relabels each episode that ends in success here.
        real_next_obs, dones, sb3_infos = sb3_step(next_obs, terminations, truncations, infos)
        rb.add(obs, real_next_obs, actions, rewards, dones, sb3_infos)
        finished += int(dones.sum())

        # crucial step easy to overlook
        obs = next_obs

        # ALGO LOGIC: training (from SB3's first update on: after learning_starts steps).
        if global_step + args.num_envs > args.learning_starts:
            data = rb.sample(args.batch_size)
            with torch.no_grad():
                next_state_actions, next_state_log_pi, _ = actor.get_action(data.next_observations)
                qf1_next_target = qf1_target(data.next_observations, next_state_actions)
                qf2_next_target = qf2_target(data.next_observations, next_state_actions)
                min_qf_next_target = torch.min(qf1_next_target, qf2_next_target) - alpha * next_state_log_pi
                next_q_value = data.rewards + (1 - data.dones) * args.gamma * min_qf_next_target

            qf1_loss = F.mse_loss(qf1(data.observations, data.actions), next_q_value)
            qf2_loss = F.mse_loss(qf2(data.observations, data.actions), next_q_value)
            qf_loss = 0.5 * (qf1_loss + qf2_loss)  # SB3 halves the sum of the critics' losses

            # optimize the model
            q_optimizer.zero_grad()
            qf_loss.backward()
            q_optimizer.step()

            if global_step % args.policy_frequency == 0:  # TD3 Delayed update support
                for _ in range(args.policy_frequency):
                    pi, log_pi, _ = actor.get_action(data.observations)
                    min_qf_pi = torch.min(qf1(data.observations, pi), qf2(data.observations, pi))
                    actor_loss = ((alpha * log_pi) - min_qf_pi).mean()

                    actor_optimizer.zero_grad()
                    actor_loss.backward()
                    actor_optimizer.step()

                    if args.autotune:
                        # SB3's loss on log α, with the actor loss's own draw (CleanRL: −α on a fresh one)
                        alpha_loss = -(log_alpha * (log_pi.detach() + target_entropy)).mean()
                        a_optimizer.zero_grad()
                        alpha_loss.backward()
                        a_optimizer.step()
                        alpha = log_alpha.exp().item()

            # update the target networks
            if global_step % args.target_network_frequency == 0:
                for net, target in ((qf1, qf1_target), (qf2, qf2_target)):
                    for param, target_param in zip(net.parameters(), target.parameters(), strict=True):
                        target_param.data.copy_(args.tau * param.data + (1 - args.tau) * target_param.data)

        step = global_step + args.num_envs
        if step // 1000 > global_step // 1000:
            zeta, bonus = rb.schedule.success_rate, rb.schedule.value
            print(f"{step} steps, {time.time() - start_time:.0f}s: {finished} episodes, success rate {zeta:.2f}, "
                  f"bonus {bonus:.2f}", flush=True)  # fmt: skip
        if step // args.eval_every > global_step // args.eval_every and step < args.total_timesteps:
            record(step)

    record(step)
    envs.close()
    print(f"success rate over {args.eval_episodes} episodes: {history[-1]['success_rate']:.2f} "
          f"({step} steps, {time.time() - start_time:.0f}s)")  # fmt: skip
