"""R² with TorchRL's SAC on a Meta-World task, demonstrations from a shipped Minari dataset.

TorchRL's own pieces (SACLoss, SoftUpdate, a Collector over a batched env) with
r2wrap.torchrl.R2ReplayBuffer: each successful episode's last L steps get the bonus b·(1 − ζ),
added at sample time; the demonstrations sit in a storage of their own, a share of every batch.

python examples/torchrl_sac.py --task button-press-v3 --steps 8000
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, fields

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.collectors import Collector  # TorchRL 0.14's name for SyncDataCollector
from torchrl.envs import ExplorationType, set_exploration_type
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import SACLoss, SoftUpdate

from r2wrap.datasets import dataset_id, load
from r2wrap.tasks import episode_limit
from r2wrap.torchrl import R2ReplayBuffer, add_demonstrations, make_batched_env, make_env


@dataclass
class Args:
    task: str = "button-press-v3"
    """a Meta-World v3 task of r2wrap.tasks.TASKS, in R² form (R = 100 on success, ends on success)"""
    dataset: str = ""
    """the Minari dataset of demonstrations (empty: the task's shipped expert dataset)"""
    steps: int = 8_000
    """env steps to train for (all envs together)"""
    n_envs: int = 1
    """envs stepped together by the collector (a SerialEnv: one process)"""
    frames_per_batch: int = 10
    """env steps per collector batch; as many gradient steps follow each batch (one per env step)"""
    learning_starts: int = 1_000
    """random-action env steps before the first gradient step"""
    horizon: int = 5
    """L: how many steps before each success get the bonus (b is the largest eq. (1) allows)"""
    gamma: float = 0.95
    """the discount (the bound of the bonus depends on it)"""
    demo_fraction: float = 0.5
    """share of demonstration rows in each batch (symmetric sampling, as RLPD)"""
    bc_weight: float = 2.0
    """λ of a behaviour-cloning term Σ_demo rows ‖π(s) − a‖² in the actor loss (0: plain SAC-R²)"""
    batch_size: int = 64
    """rows per gradient step"""
    lr: float = 1e-3
    """Adam learning rate of the actor, the critics and the entropy coefficient"""
    tau: float = 0.005
    """soft-update rate of the target critics"""
    hidden: int = 64
    """width of the two hidden layers of the actor and of each critic"""
    buffer_size: int = 100_000
    """online replay capacity (the demonstrations are kept apart, never overwritten)"""
    seed: int = 0
    """seed of the envs' goals and of torch"""
    threads: int = 1
    """torch threads"""
    eval_episodes: int = 50
    """deterministic evaluation episodes at the end (fresh goals)"""


def parse(cls: type[Args]) -> Args:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for f in fields(cls):
        p.add_argument("--" + f.name.replace("_", "-"), type=type(f.default), default=f.default)
    return cls(**vars(p.parse_args()))


def build_actor_critic(env, hidden: int) -> tuple[ProbabilisticActor, ValueOperator]:
    obs_dim = env.observation_spec["observation"].shape[-1]
    act_dim = env.action_spec.shape[-1]
    net = nn.Sequential(MLP(in_features=obs_dim, out_features=2 * act_dim, num_cells=[hidden, hidden]),
                        NormalParamExtractor())  # fmt: skip
    actor = ProbabilisticActor(
        TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]), in_keys=["loc", "scale"],
        spec=env.action_spec_unbatched, distribution_class=TanhNormal,
        distribution_kwargs={"low": env.action_spec_unbatched.space.low, "high": env.action_spec_unbatched.space.high},
    )  # fmt: skip
    critic = ValueOperator(MLP(in_features=obs_dim + act_dim, out_features=1, num_cells=[hidden, hidden]),
                           in_keys=["observation", "action"])  # fmt: skip
    return actor, critic


def bc_loss(actor: ProbabilisticActor, batch) -> torch.Tensor:
    """Σ over the batch's demonstration rows of ‖π(s) − a_demo‖², π(s) the deterministic (squashed mean) action."""
    demo = batch[batch["r2", "is_demo"].reshape(-1)]
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        pi = actor(demo.select("observation").clone())["action"]
    return ((pi - demo["action"]) ** 2).sum()


def evaluate(actor: ProbabilisticActor, env, episodes: int, max_steps: int) -> float:
    wins = 0
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        for _ in range(episodes):
            td = env.rollout(max_steps, actor, break_when_any_done=True)
            wins += bool(td["next", "is_success"].any())
    return wins / episodes


if __name__ == "__main__":
    args = parse(Args)
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    env = make_batched_env(args.task, args.n_envs, seed=args.seed, gamma=args.gamma)
    actor, critic = build_actor_critic(env, args.hidden)
    loss = SACLoss(actor, critic, num_qvalue_nets=2, loss_function="l2", alpha_init=0.2,
                   action_spec=env.action_spec_unbatched)  # fmt: skip
    loss.make_value_estimator(gamma=args.gamma)
    target = SoftUpdate(loss, tau=args.tau)
    opt = torch.optim.Adam(loss.parameters(), lr=args.lr)  # actor, critics and log α together

    # The R² buffer owns the bonus schedule; the demos go R²-labelled into its own demo storage.
    rb = R2ReplayBuffer(capacity=args.buffer_size, horizon=args.horizon, gamma=args.gamma,
                        batch_size=args.batch_size, demo_fraction=args.demo_fraction)  # fmt: skip
    n = add_demonstrations(rb, load(args.dataset or dataset_id(args.task)), env=env)
    print(f"{n} demonstration transitions written; bonus {rb.schedule.value:.2f}", flush=True)

    # The actor keeps no recurrent state, so it needs none of the transforms (InitTracker) TorchRL
    # would add for one; saying so is also what silences TorchRL's FutureWarning about them.
    collector = Collector(env, actor, frames_per_batch=args.frames_per_batch, total_frames=args.steps,
                          init_random_frames=min(args.learning_starts, args.steps // 2),
                          auto_register_policy_transforms=False)  # fmt: skip
    start, frames = time.time(), 0
    for batch in collector:
        rb.extend(batch)  # relabels each episode the batch ends in success
        frames += batch.numel()
        if frames >= min(args.learning_starts, args.steps // 2):
            for _ in range(batch.numel()):
                sample = rb.sample()
                out = loss(sample)
                total = out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]
                if args.bc_weight:
                    total = total + args.bc_weight * bc_loss(actor, sample)
                opt.zero_grad()
                total.backward()
                opt.step()
                target.step()
        if frames % 1000 < batch.numel():
            zeta, bonus = rb.schedule.success_rate, rb.schedule.value
            print(f"{frames} steps, {time.time() - start:.0f}s: {rb.finished_episodes} episodes, "
                  f"success rate {zeta:.2f}, bonus {bonus:.2f}", flush=True)  # fmt: skip
    collector.shutdown()
    eval_env = make_env(args.task, seed=args.seed + 1000, gamma=args.gamma)
    rate = evaluate(actor, eval_env, args.eval_episodes, episode_limit(args.task))
    print(
        f"success rate over {args.eval_episodes} episodes: {rate:.2f} ({args.steps} steps, {time.time() - start:.0f}s)"
    )
