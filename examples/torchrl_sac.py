"""R² with TorchRL's SAC on a Meta-World task, demonstrations from a shipped Minari dataset.

TorchRL's own pieces (SACLoss, SoftUpdate, a Collector) with r2wrap.torchrl.R2ReplayBuffer: each
successful episode's last L steps get the bonus b·(1 − ζ), added at sample time; the demonstrations
sit in a storage of their own, half of every batch. The defaults are `r2wrap train --method r2`'s
(SB3's SAC, recipe `best`): goal-relative features, a LayerNorm critic, [64, 64] ReLU nets, Adam
lr 1e-3 with weight decay 1e-4 on the actor and the critics, batch 64, γ 0.95, τ 0.005, 1000
random steps, one gradient step per env step, α auto-tuned from 0.2 towards −dim(A), and the same
evaluation: 50 deterministic episodes on an env seeded seed + 1000000, at step 0, every 2500 steps
and at the end.

What still differs from SB3's SAC: the actor and α losses each draw their own policy actions (SB3
shares one draw), TorchRL's TanhNormal scores log π with the exact tanh Jacobian (SB3 adds 1e-6 inside
the log), and `--frames-per-batch` above 1 (faster) lets the policy lag that many steps behind its
gradient steps (1, the default, is SB3's one step, one update).

python examples/torchrl_sac.py --task button-press-v3 --steps 25000 --curve-csv curve.csv
"""

from __future__ import annotations

import argparse
import csv
import itertools
import time
from dataclasses import dataclass, fields
from pathlib import Path

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.collectors import Collector  # TorchRL 0.14's name for SyncDataCollector
from torchrl.envs import ExplorationType, set_exploration_type
from torchrl.modules import ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import SACLoss, SoftUpdate

from r2wrap.datasets import dataset_id, fit_to_env, load, to_transitions
from r2wrap.tasks import episode_limit
from r2wrap.tasks import make_env as make_gym_env
from r2wrap.torchrl import R2ReplayBuffer, add_demonstrations, make_batched_env, make_env


@dataclass
class Args:
    task: str = "button-press-v3"
    """a Meta-World v3 task of r2wrap.tasks.TASKS, in R² form (R = 100 on success, ends on success)"""
    dataset: str = ""
    """the Minari dataset of demonstrations (empty: the task's shipped expert dataset)"""
    steps: int = 25_000
    """env steps to train for (all envs together)"""
    n_envs: int = 1
    """envs stepped together by the collector (more than 1: a SerialEnv, one process)"""
    frames_per_batch: int = 1
    """env steps per collector batch; as many gradient steps follow each batch (1: SB3's schedule)"""
    learning_starts: int = 1_000
    """random-action env steps before the first gradient step"""
    horizon: int = 5
    """L: how many steps before each success get the bonus (b is the largest eq. (1) allows)"""
    gamma: float = 0.95
    """the discount (the bound of the bonus depends on it)"""
    demo_fraction: float = 0.5
    """share of demonstration rows in each batch (symmetric sampling, as RLPD)"""
    relative_features: bool = True
    """Meta-World's goal-relative features (goal − hand, goal − object, object − hand, their lengths)"""
    critic_layer_norm: bool = True
    """a LayerNorm after every hidden layer of each critic (RLPD's critic)"""
    bc_weight: float = 0.0
    """λ of a behaviour-cloning term Σ_demo rows ‖π(s) − a‖² in the actor loss (0: plain SAC-R²)"""
    batch_size: int = 64
    """rows per gradient step"""
    lr: float = 1e-3
    """Adam learning rate of the actor, the critics and the entropy coefficient"""
    weight_decay: float = 1e-4
    """Adam weight decay of the actor and the critics (not of α), as r2wrap's SB3 learners"""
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
    eval_every: int = 2_500
    """env steps between evaluations (also one at step 0 and one at the end)"""
    eval_episodes: int = 50
    """deterministic evaluation episodes, on an env rebuilt with the same seed each time"""
    eval_seed: int = -1
    """seed of the evaluation env (-1: seed + 1000000, as r2wrap train)"""
    curve_csv: str = ""
    """write one row per evaluation to this CSV (empty: print only)"""


def parse(cls: type[Args]) -> Args:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for f in fields(cls):
        flag = "--" + f.name.replace("_", "-")
        if isinstance(f.default, bool):
            p.add_argument(flag, action=argparse.BooleanOptionalAction, default=f.default)
        else:
            p.add_argument(flag, type=type(f.default), default=f.default)
    return cls(**vars(p.parse_args()))


class ClampedLogStd(nn.Module):
    """(loc, log σ) → (loc, σ) with log σ clipped to [−20, 2], SB3's Gaussian actor head."""

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc, log_std = x.chunk(2, dim=-1)
        return loc, log_std.clamp(-20.0, 2.0).exp()


def mlp(sizes: list[int], layer_norm: bool = False) -> nn.Sequential:
    """Linear (→ LayerNorm) → ReLU per hidden layer, a plain Linear out: SB3's create_mlp, RLPD's with LN."""
    layers: list[nn.Module] = []
    for fan_in, fan_out in itertools.pairwise(sizes[:-1]):
        layers += [nn.Linear(fan_in, fan_out), *([nn.LayerNorm(fan_out)] if layer_norm else []), nn.ReLU()]
    return nn.Sequential(*layers, nn.Linear(sizes[-2], sizes[-1]))


class Critic(nn.Module):
    """Q(s, a): ``mlp`` on the concatenated observation and action (SB3's ContinuousCritic, one of its nets)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: int, layer_norm: bool) -> None:
        super().__init__()
        self.net = mlp([obs_dim + act_dim, hidden, hidden, 1], layer_norm)

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([observation, action], dim=-1))


def build_actor_critics(env, args: Args) -> tuple[ProbabilisticActor, list[ValueOperator]]:
    obs_dim = env.observation_spec["observation"].shape[-1]
    act_dim = env.action_spec.shape[-1]
    space = env.action_spec_unbatched.space
    net = nn.Sequential(mlp([obs_dim, args.hidden, args.hidden, 2 * act_dim]), ClampedLogStd())
    actor = ProbabilisticActor(
        TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]), in_keys=["loc", "scale"],
        spec=env.action_spec_unbatched, distribution_class=TanhNormal,
        distribution_kwargs={"low": space.low, "high": space.high},
    )  # fmt: skip
    # Two critics built apart, each with PyTorch's own initialisation, as SB3's n_critics=2 (one
    # module would be copied by SACLoss with its weights redrawn uniformly between their min and max).
    critics = [
        ValueOperator(Critic(obs_dim, act_dim, args.hidden, args.critic_layer_norm), in_keys=["observation", "action"])
        for _ in range(2)
    ]
    return actor, critics


def bc_loss(actor: ProbabilisticActor, batch) -> torch.Tensor:
    """Σ over the batch's demonstration rows of ‖π(s) − a_demo‖², π(s) the deterministic (squashed mean) action."""
    demo = batch[batch["r2", "is_demo"].reshape(-1)]
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        pi = actor(demo.select("observation").clone())["action"]
    return ((pi - demo["action"]) ** 2).sum()


def step(optimizer: torch.optim.Optimizer, loss: torch.Tensor) -> None:
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()


def update(loss: SACLoss, optimizers: dict[str, torch.optim.Optimizer], batch, args: Args, actor) -> None:
    """One SAC update in SB3's order: critic, actor on the updated critic, α (all with α before its step)."""
    loss_q, _ = loss.qvalue_v2_loss(batch)
    step(optimizers["critic"], 0.5 * loss_q)  # TorchRL: Σ_j mean (Q_j − y)²; SB3 halves it
    loss_pi, meta = loss.actor_loss(batch)
    if args.bc_weight:
        loss_pi = loss_pi + args.bc_weight * bc_loss(actor, batch)
    step(optimizers["actor"], loss_pi)
    step(optimizers["alpha"], loss.alpha_loss(meta["log_prob"]).mean())


def evaluate(actor: ProbabilisticActor, args: Args, eval_seed: int) -> dict[str, float]:
    """r2wrap train's protocol: the env rebuilt with one seed (the same goals every time), the
    deterministic policy, an episode a success if any step is."""
    env = make_env(args.task, seed=eval_seed, gamma=args.gamma, horizon=args.horizon,
                   relative_features=args.relative_features)  # fmt: skip
    wins, lengths = 0, []
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        for _ in range(args.eval_episodes):
            td = env.rollout(episode_limit(args.task), actor, break_when_any_done=True)
            wins += bool(td["next", "is_success"].any())
            lengths.append(td.shape[-1])
    env.close()
    return {"success_rate": wins / args.eval_episodes, "successes": wins, "mean_length": sum(lengths) / len(lengths)}


class Curve:
    """Evaluation rows, printed and (with --curve-csv) written to a CSV as they come."""

    COLUMNS = ("step", "success_rate", "successes", "episodes", "mean_length", "bonus", "zeta",
               "finished_episodes", "eval_seconds", "wall_seconds")  # fmt: skip

    def __init__(self, path: str) -> None:
        self.rows: list[dict[str, float]] = []
        self.path = Path(path) if path else None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with self.path.open("w", newline="") as f:
                csv.writer(f).writerow(self.COLUMNS)

    def add(self, row: dict[str, float]) -> None:
        self.rows.append(row)
        print(f"eval at {row['step']} steps: success rate {row['success_rate']:.2f} "
              f"({row['successes']}/{row['episodes']}), bonus {row['bonus']:.2f}", flush=True)  # fmt: skip
        if self.path is not None:
            with self.path.open("a", newline="") as f:
                csv.writer(f).writerow([row[c] for c in self.COLUMNS])


if __name__ == "__main__":
    args = parse(Args)
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    options = {"gamma": args.gamma, "horizon": args.horizon, "relative_features": args.relative_features}
    if args.n_envs == 1:
        env = make_env(args.task, seed=args.seed, **options)
    else:
        env = make_batched_env(args.task, args.n_envs, seed=args.seed, **options)
    actor, critics = build_actor_critics(env, args)
    loss = SACLoss(actor, critics, num_qvalue_nets=2, loss_function="l2", alpha_init=0.2,
                   action_spec=env.action_spec_unbatched)  # fmt: skip  # target entropy −dim(A), as SB3
    loss.make_value_estimator(gamma=args.gamma)
    target = SoftUpdate(loss, tau=args.tau)
    # SB3's three optimizers: Adam on the actor and on the critics (weight decay on both), Adam on log α.
    optimizers = {
        "actor": torch.optim.Adam(
            loss.actor_network_params.values(True, True), args.lr, weight_decay=args.weight_decay
        ),
        "critic": torch.optim.Adam(
            loss.qvalue_network_params.values(True, True), args.lr, weight_decay=args.weight_decay
        ),
        "alpha": torch.optim.Adam([loss.log_alpha], args.lr),
    }

    # The R² buffer owns the bonus schedule; the demos go R²-labelled into its own demo storage, their
    # observations extended as the env's are (relative features).
    rb = R2ReplayBuffer(capacity=args.buffer_size, horizon=args.horizon, gamma=args.gamma,
                        batch_size=args.batch_size, demo_fraction=args.demo_fraction)  # fmt: skip
    demos = to_transitions(load(args.dataset or dataset_id(args.task)), bonus=0.0)
    demos = fit_to_env(demos, make_gym_env(args.task, **options))
    n = add_demonstrations(rb, demos, env=env)
    print(f"{n} demonstration transitions written; bonus {rb.schedule.value:.2f}", flush=True)

    eval_seed = args.seed + 1_000_000 if args.eval_seed < 0 else args.eval_seed
    curve = Curve(args.curve_csv)
    start, frames = time.time(), 0

    def record() -> dict[str, float]:
        t0 = time.time()
        result = evaluate(actor, args, eval_seed)
        row = {"step": frames, **result, "episodes": args.eval_episodes, "bonus": rb.schedule.value,
               "zeta": rb.schedule.success_rate, "finished_episodes": rb.finished_episodes,
               "eval_seconds": round(time.time() - t0, 2), "wall_seconds": round(time.time() - start, 1)}  # fmt: skip
        curve.add(row)
        return row

    last = record()
    # The actor keeps no recurrent state, so it needs none of the transforms (InitTracker) TorchRL
    # would add for one; saying so is also what silences TorchRL's FutureWarning about them.
    collector = Collector(env, actor, frames_per_batch=args.frames_per_batch, total_frames=args.steps,
                          init_random_frames=min(args.learning_starts, args.steps // 2),
                          auto_register_policy_transforms=False)  # fmt: skip
    for batch in collector:
        rb.extend(batch)  # relabels each episode the batch ends in success
        frames += batch.numel()
        if frames > min(args.learning_starts, args.steps // 2):
            for _ in range(batch.numel()):
                update(loss, optimizers, rb.sample(), args, actor)
                target.step()
        if frames % 1000 < batch.numel():
            zeta, bonus = rb.schedule.success_rate, rb.schedule.value
            print(f"{frames} steps, {time.time() - start:.0f}s: {rb.finished_episodes} episodes, "
                  f"success rate {zeta:.2f}, bonus {bonus:.2f}", flush=True)  # fmt: skip
        if frames // args.eval_every > (frames - batch.numel()) // args.eval_every and frames < args.steps:
            last = record()
    collector.shutdown()
    if last["step"] != frames:
        last = record()
    print(
        f"success rate over {args.eval_episodes} episodes: {last['success_rate']:.2f} "
        f"({frames} steps, {time.time() - start:.0f}s, of which evaluation "
        f"{sum(r['eval_seconds'] for r in curve.rows):.0f}s)"
    )
