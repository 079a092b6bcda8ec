"""R² in a hand-written PyTorch SAC loop (no SB3): ``r2wrap.EpisodeRelabeler`` does the bookkeeping.

    python examples/custom_loop_r2.py --task button-press-v3 --steps 20000

Transitions are held back until their episode ends, then written relabelled: the pattern for any
learner of your own. The demonstrations come from a shipped Minari dataset, already R²-labelled.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, fields

import numpy as np
import torch as th
import torch.nn.functional as F
from torch import nn

import r2wrap
from r2wrap.datasets import dataset_id, load, to_transitions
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
    lr: float = 1e-3
    """Adam step size of actor, critics and temperature"""
    batch: int = 64
    """minibatch size"""
    seed: int = 0
    """seed of the env's goals and of torch"""
    eval_episodes: int = 50
    """deterministic evaluation episodes at the end"""


def parse(cls: type[Args]) -> Args:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for f in fields(cls):
        p.add_argument("--" + f.name.replace("_", "-"), type=type(f.default), default=f.default)
    return cls(**vars(p.parse_args()))


def mlp(i: int, o: int) -> nn.Module:
    return nn.Sequential(nn.Linear(i, 64), nn.ReLU(), nn.Linear(64, 64), nn.ReLU(), nn.Linear(64, o))


class Actor(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int) -> None:
        super().__init__()
        self.net = mlp(obs_dim, 2 * act_dim)

    def forward(self, obs: th.Tensor, deterministic: bool = False) -> tuple[th.Tensor, th.Tensor]:
        mu, log_std = self.net(obs).chunk(2, dim=-1)
        std = log_std.clamp(-20, 2).exp()
        u = mu if deterministic else mu + std * th.randn_like(mu)
        log_prob = th.distributions.Normal(mu, std).log_prob(u) - 2 * (np.log(2) - u - F.softplus(-2 * u))
        return th.tanh(u), log_prob.sum(-1, keepdim=True)  # tanh squashing with its log-det


class Buffer:
    def __init__(self, size: int, obs_dim: int, act_dim: int) -> None:
        dims = {"obs": obs_dim, "act": act_dim, "rew": 1, "next": obs_dim, "term": 1}
        self.data = {k: np.zeros((size, d), np.float32) for k, d in dims.items()}
        self.size, self.pos, self.full = size, 0, False

    def add(self, **batch: np.ndarray) -> None:
        for i in range(len(batch["rew"])):
            for k, v in batch.items():
                self.data[k][self.pos] = v[i]
            self.pos = (self.pos + 1) % self.size
            self.full = self.full or self.pos == 0

    def sample(self, n: int) -> dict[str, th.Tensor]:
        idx = np.random.randint(0, self.size if self.full else self.pos, n)
        return {k: th.as_tensor(v[idx]) for k, v in self.data.items()}


if __name__ == "__main__":
    args = parse(Args)
    th.manual_seed(args.seed), np.random.seed(args.seed)
    env = make_env(args.task, seed=args.seed, gamma=args.gamma)
    eval_env = make_env(args.task, seed=args.seed + 1000, gamma=args.gamma)
    od, ad = env.observation_space.shape[0], env.action_space.shape[0]
    actor, q1, q2 = Actor(od, ad), mlp(od + ad, 1), mlp(od + ad, 1)
    q1_t, q2_t = mlp(od + ad, 1), mlp(od + ad, 1)
    q1_t.load_state_dict(q1.state_dict()), q2_t.load_state_dict(q2.state_dict())
    log_alpha = th.tensor(np.log(0.2), requires_grad=True)
    opt_pi = th.optim.Adam(actor.parameters(), args.lr)
    opt_q = th.optim.Adam([*q1.parameters(), *q2.parameters()], args.lr)
    opt_a = th.optim.Adam([log_alpha], args.lr)

    buf = Buffer(100_000, od, ad)
    demos = to_transitions(load(args.dataset or dataset_id(args.task)), horizon=args.horizon, gamma=args.gamma)
    buf.add(obs=demos.observations, act=demos.actions, rew=demos.rewards[:, None],
            next=demos.next_observations, term=demos.terminations[:, None])  # fmt: skip
    relabeler = r2wrap.EpisodeRelabeler(n_envs=1, horizon=args.horizon, gamma=args.gamma)

    obs, _ = env.reset()
    for step in range(args.steps):
        with th.no_grad():
            action = env.action_space.sample() if step < 1000 else actor(th.as_tensor(obs[None]))[0][0].numpy()
        next_obs, reward, terminated, truncated, info = env.step(action)
        relabeler.push(0, reward=reward, terminated=terminated, truncated=truncated, success=info["is_success"],
                       obs=obs, act=action, next=next_obs, term=float(terminated))  # fmt: skip
        for ep in relabeler.pop():  # the episode just ended: write it, rewards relabelled
            f = ep.fields
            buf.add(obs=f["obs"], act=f["act"], rew=ep.rewards[:, None], next=f["next"], term=f["term"][:, None])
        obs = env.reset()[0] if terminated or truncated else next_obs
        if step < min(1000, args.steps // 2):
            continue
        b, alpha = buf.sample(args.batch), log_alpha.exp().detach()
        with th.no_grad():
            a2, lp2 = actor(b["next"])
            x2 = th.cat([b["next"], a2], 1)
            y = b["rew"] + args.gamma * (1 - b["term"]) * (th.min(q1_t(x2), q2_t(x2)) - alpha * lp2)
        x = th.cat([b["obs"], b["act"]], 1)
        opt_q.zero_grad(), (F.mse_loss(q1(x), y) + F.mse_loss(q2(x), y)).backward(), opt_q.step()
        a, lp = actor(b["obs"])
        xa = th.cat([b["obs"], a], 1)
        opt_pi.zero_grad(), (alpha * lp - th.min(q1(xa), q2(xa))).mean().backward(), opt_pi.step()
        opt_a.zero_grad(), (-log_alpha * (lp.detach() - ad)).mean().backward(), opt_a.step()
        with th.no_grad():
            for net, tgt in ((q1, q1_t), (q2, q2_t)):
                for p, pt in zip(net.parameters(), tgt.parameters(), strict=True):
                    pt.mul_(0.995).add_(0.005 * p)

    wins = 0
    for _ in range(args.eval_episodes):
        o, done = eval_env.reset()[0], False
        while not done:
            with th.no_grad():
                o, _, te, tr, info = eval_env.step(actor(th.as_tensor(o[None]), deterministic=True)[0][0].numpy())
            done = te or tr
        wins += bool(info["is_success"])
    print(f"success rate over {args.eval_episodes} episodes: {wins / args.eval_episodes:.2f} "
          f"(bonus now {relabeler.schedule.value:.2f})")  # fmt: skip
