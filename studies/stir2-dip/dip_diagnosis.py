"""Why does STIR² (LayerNorm critic) on reach-v3 lose its deterministic success between 7.5k and 10k steps?

Trains the Table 1 grid's run ``stir2 --set critic_layer_norm=true --seed 1`` on ``metaworld/reach-v3``
(``r2wrap.training.train`` with the grid's ``TrainConfig``: 50 deterministic eval episodes every 2500
steps, a checkpoint every 2500) for 12,500 steps, and keeps a snapshot of the policy (actor, twin
critics, entropy coefficient) every 1250 steps. The snapshot is taken inside the eval callback's
``on_step`` at exactly the step the grid evaluates (before that step's transition is stored and trained
on), so the snapshot at 2500·k is the model behind the grid's evaluation at step 2500·k; taking
it reads weights and writes a file, no generator is drawn from, so the run is the grid's run (the
script compares its ``curve.csv`` with the committed results and says so).

Then, for every snapshot, on the same 50 evaluation episodes (the eval env seeded as the grid's,
``seed + 1_000_000``, rebuilt for each pass, so the same goals every time) and on the 100 demo
episodes' states, it measures: deterministic and stochastic success; the deterministic policy's final
and closest distance to the goal, near misses (failed, ended within 2× the 0.05 success radius) vs far
failures; action statistics on the visited states (mean |a| per dimension, share of saturated
components, the Gaussian's std and an entropy estimate); on demo states ‖π_mean(s) − a_demo‖,
min-twin Q(s, π(s)) vs Q(s, a_demo); Q of the mean action vs the mean Q of sampled actions; and the
distance to a BC-only policy (``bconly``, 2500 updates on the same demos) on states it did not see.
On the policy's own eval states, and on the failed episodes' states after their closest approach, it
also compares the policy's action with Meta-World's scripted expert (direction, size, critic's Q), sets
Q(s, π(s)) against the realised return, and hands each episode to the expert or to the BC policy once it
lingers near the goal (what those states would have given). TensorBoard scalars join each row.
Writes ``reach-stir2-ln-seed1.csv``, ``.png`` and ``curve-check.txt`` beside this script; the findings
are in its ``README.md``. The run folder is ``runs/dip/`` (not tracked). The grid's curve it checks
against is the run ``reach-v3/stir2-ln-seed1`` of ``benchmarks/results/table1/results.csv``.

    nice -n 10 .venv/bin/python studies/stir2-dip/dip_diagnosis.py            # train (if needed) + analyse
    nice -n 10 .venv/bin/python studies/stir2-dip/dip_diagnosis.py --analyse  # analyse existing snapshots
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch as th

ROOT = Path(__file__).resolve().parents[2]
#: The Table 1 grid's tidy results and the run of it this study retrains.
GRID_RESULTS = ROOT / "benchmarks" / "results" / "table1" / "results.csv"
GRID_RUN = "reach-v3/stir2-ln-seed1"
OUT = Path(__file__).resolve().parent
RUN_DIR = ROOT / "runs" / "dip" / "reach-stir2-ln-seed1"
TASK, METHOD, SEED, DEMOS = "metaworld/reach-v3", "stir2", 1, "r2wrap/metaworld-reach-v3/expert-v0"
HYPER = {"critic_layer_norm": True}
STEPS, SNAP_EVERY, EVAL_EPISODES = 12_500, 1250, 50
SUCCESS_RADIUS = 0.05  # Meta-World reach-v3: success = ‖tcp − goal‖ ≤ 0.05
BC_UPDATES = 2500
STOCH_TORCH_SEED = 12345


def grid_config() -> Any:
    from r2wrap.training import TrainConfig

    # the grid's options (benchmarks/table1.yaml's stir2-ln row, the run's settings in results.csv), steps 12.5k
    return TrainConfig(
        TASK,
        method=METHOD,
        recipe="paper",  # the grid's run: raw observations
        demos=DEMOS,
        steps=STEPS,
        seed=SEED,
        eval_every=2500,
        eval_episodes=EVAL_EPISODES,
        checkpoint_every=2500,
        run_dir=str(RUN_DIR),
        hyper=dict(HYPER),
        progress=False,
        threads=1,
    )


# ---------------------------------------------------------------------------------------------- training
def train_with_snapshots() -> None:
    import r2wrap.training.trainer as trainer
    from r2wrap.training import train

    base = trainer.SuccessEvalCallback
    snap_dir = RUN_DIR / "snapshots"

    class SnapshotEval(base):  # type: ignore[misc, valid-type]
        """The grid's eval callback, plus a policy snapshot at every multiple of SNAP_EVERY steps."""

        def _snap(self) -> None:
            m = self.model
            snap_dir.mkdir(parents=True, exist_ok=True)
            ent = (
                float(th.exp(m.log_ent_coef.detach()).item()) if getattr(m, "log_ent_coef", None) is not None else None
            )
            succ = list(m.ep_success_buffer) if m.ep_success_buffer is not None else []
            th.save(
                {
                    "policy": {k: v.detach().clone() for k, v in m.policy.state_dict().items()},
                    "ent_coef": ent,
                    "train_success_last100": float(np.mean(succ)) if succ else None,
                    "n_updates": int(getattr(m, "_n_updates", 0)),
                    "step": int(self.num_timesteps),
                },
                snap_dir / f"step-{self.num_timesteps:06d}.pt",
            )

        def _on_training_start(self) -> None:
            self._snap()
            super()._on_training_start()

        def _on_step(self) -> bool:
            if self.num_timesteps % SNAP_EVERY == 0:
                self._snap()
            return super()._on_step()

    trainer.SuccessEvalCallback = SnapshotEval  # type: ignore[misc]
    try:
        train(grid_config())
    finally:
        trainer.SuccessEvalCallback = base  # type: ignore[misc]


def compare_curves() -> list[str]:
    """Rows of our curve.csv against the grid's run at the same steps (every column but the timings).

    The grid's curve is its run's rows of the tidy ``results.csv``; a value counts as the same when it
    reads as the same number (the tidy table and ``curve.csv`` may write a float differently).
    """
    from r2wrap.bench.results import TIMING_COLUMNS
    from r2wrap.bench.tidy import read_results_csv

    def same(a: str, b: str) -> bool:
        try:
            return a == b or math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
        except ValueError:
            return False

    with open(RUN_DIR / "curve.csv") as f:
        ours = {int(r["step"]): r for r in csv.DictReader(f)}
    record = next((r for r in read_results_csv(GRID_RESULTS) if r.name == GRID_RUN), None)
    if record is None:
        return [f"{GRID_RUN} is not in {GRID_RESULTS.relative_to(ROOT)}: nothing to compare with"]
    grid = {int(float(point["step"])): point for point in record.curve}
    lines = []
    for step, row in sorted(ours.items()):
        g = grid.get(step)
        if g is None:
            lines.append(f"step {step}: not in the grid's curve")
            continue
        diff = [k for k in row if k not in TIMING_COLUMNS and g.get(k) and not same(row[k], g[k])]
        lines.append(
            f"step {step}: success {row['success_rate']} (grid {g['success_rate']}) "
            + ("identical" if not diff else f"DIFFERS in {diff}")
        )
    return lines


# ---------------------------------------------------------------------------------------------- analysis
def rollouts(model: Any, make: Any, deterministic: bool, seed: int | None = None) -> dict[str, Any]:
    """The eval episodes (eval env rebuilt, same seed, same goals) with obs, actions and distances."""
    from r2wrap.training.rng import preserved_global_rng

    with preserved_global_rng():
        if seed is not None:
            th.manual_seed(seed)
        env = make()
        eps = []
        try:
            for _ in range(EVAL_EPISODES):
                obs, _ = env.reset()
                states, dists, success, done = [], [], False, False
                while not done:
                    states.append(np.asarray(obs, dtype=np.float32))
                    action = model.predict(obs, deterministic=deterministic)[0]
                    obs, _r, term, trunc, info = env.step(action)
                    d = info.get("near_object")
                    dists.append(float(d) if d is not None else float(np.linalg.norm(obs[0:3] - obs[-3:])))
                    success = success or bool(info.get("is_success", info.get("success", False)))
                    done = bool(term or trunc)
                eps.append({"states": np.stack(states), "dists": np.array(dists), "success": success})
        finally:
            env.close()
    return {"episodes": eps, "states": np.concatenate([e["states"] for e in eps])}


def min_q(model: Any, obs: th.Tensor, act: th.Tensor) -> th.Tensor:
    return th.min(th.cat(model.critic(obs, act), dim=1), dim=1)[0]


def policy_stats(model: Any, states: np.ndarray) -> dict[str, float]:
    """Mean action, saturation, std and entropy on ``states``; Q(mean action) vs E Q(sampled)."""
    actor = model.actor
    with th.no_grad():
        obs = th.as_tensor(states)
        mean_pre, log_std, _ = actor.get_action_dist_params(obs)
        a = th.tanh(mean_pre)
        out: dict[str, float] = {}
        for i, v in enumerate(a.abs().mean(0).tolist()):
            out[f"abs_a{i}"] = v
        out["sat_share"] = float((a.abs() > 0.99).float().mean())
        out["std_mean"] = float(log_std.exp().mean())
        out["gauss_entropy"] = float((0.5 * math.log(2 * math.pi * math.e) + log_std).sum(1).mean())
        g = th.Generator().manual_seed(0)
        k = 8
        eps = th.randn((k, *mean_pre.shape), generator=g)
        pre = mean_pre.unsqueeze(0) + eps * log_std.exp().unsqueeze(0)
        samples = th.tanh(pre)
        logp = (-0.5 * eps**2 - log_std.unsqueeze(0) - 0.5 * math.log(2 * math.pi)).sum(-1)
        logp = logp - th.log(1 - samples**2 + 1e-6).sum(-1)
        out["entropy_est"] = float(-logp.mean())  # −E log π(a|s) of the squashed policy (8 samples a state)
        q_mean = min_q(model, obs, a)
        q_samp = th.stack([min_q(model, obs, samples[j]) for j in range(k)]).mean(0)
        out["q_meanact"] = float(q_mean.mean())
        out["q_sampled"] = float(q_samp.mean())
        out["share_q_mean_below_sampled"] = float((q_mean < q_samp).float().mean())
        out["mean_vs_sample_dist"] = float((samples - a.unsqueeze(0)).norm(dim=-1).mean())
    return out


def online_states() -> np.ndarray | None:
    """The online replay buffer's observations at the run's last checkpoint (every step of the run)."""
    import pickle

    from r2wrap.training.checkpoint import latest_checkpoint

    ckpt = latest_checkpoint(RUN_DIR / "checkpoints")
    if ckpt is None or not (ckpt / "replay_buffer.pkl").exists():
        return None
    with open(ckpt / "replay_buffer.pkl", "rb") as f:
        buf = pickle.load(f)
    n = buf.buffer_size if buf.full else buf.pos
    return np.asarray(buf.observations[:n, 0], dtype=np.float32)


TB_TAGS = ("train/actor_sac_loss", "train/bc_term", "train/critic_loss", "train/nstep_term", "train/sail_bonus")


def tensorboard_columns(steps: list[int]) -> dict[int, dict[str, float]]:
    """The TensorBoard scalars of the run, averaged over the SNAP_EVERY steps before each snapshot."""
    from r2wrap.bench.tensorboard import read_scalars, window_means

    tags = (*TB_TAGS, "rollout/success_rate")
    try:
        points = read_scalars(RUN_DIR, tags)
    except (ImportError, FileNotFoundError):
        return {}
    out: dict[int, dict[str, float]] = {s: {} for s in steps}
    for tag in tags:
        if not points[tag]:
            continue
        for s, mean in zip(steps, window_means(points[tag], steps, SNAP_EVERY), strict=True):
            out[s]["tb_" + tag.split("/")[1]] = float(mean)
    return out


def expert_columns(model: Any, bc: Any, expert: Any, eps: list[dict[str, Any]], a_det: np.ndarray) -> dict[str, float]:
    """The scripted expert's action (what the demos would do) on the policy's own eval states.

    ``own_*``: every state of the deterministic episodes; ``stall_*``: the states of the failed episodes
    after their closest approach to the goal (where the hand stops short of the 0.05 radius).
    """
    states = np.concatenate([e["states"] for e in eps])
    stall = np.concatenate(
        [
            np.arange(len(e["states"])) > int(np.argmin(e["dists"]))
            if not e["success"]
            else np.zeros(len(e["states"]), bool)
            for e in eps
        ]
    )
    a_exp = np.stack([expert(s) for s in states]).astype(np.float32)
    out: dict[str, float] = {}
    with th.no_grad():
        obs, pi, ex = th.as_tensor(states), th.as_tensor(a_det), th.as_tensor(a_exp)
        a_bc = th.tanh(bc.actor.get_action_dist_params(obs)[0])
        q_pi, q_ex, q_bc = min_q(model, obs, pi), min_q(model, obs, ex), min_q(model, obs, a_bc)
    to_goal = states[:, -3:] - states[:, 0:3]
    for name, mask in (("own", np.ones(len(states), bool)), ("stall", stall)):
        out[f"{name}_states"] = float(mask.sum())
        if not mask.any():
            for k in (
                "pi_minus_expert",
                "bc_minus_expert",
                "q_pi",
                "q_expert",
                "q_bc",
                "share_q_pi_gt_expert",
                "pi_xyz_norm",
                "expert_xyz_norm",
                "pi_cos_to_goal",
                "dist",
            ):
                out[f"{name}_{k}"] = float("nan")
            continue
        m = th.as_tensor(mask)
        out[f"{name}_pi_minus_expert"] = float((pi[m] - ex[m]).norm(dim=1).mean())
        out[f"{name}_bc_minus_expert"] = float((a_bc[m] - ex[m]).norm(dim=1).mean())
        out[f"{name}_q_pi"], out[f"{name}_q_expert"] = float(q_pi[m].mean()), float(q_ex[m].mean())
        out[f"{name}_q_bc"] = float(q_bc[m].mean())
        out[f"{name}_share_q_pi_gt_expert"] = float((q_pi[m] > q_ex[m]).float().mean())
        out[f"{name}_pi_xyz_norm"] = float(np.linalg.norm(a_det[mask, :3], axis=1).mean())
        out[f"{name}_expert_xyz_norm"] = float(np.linalg.norm(a_exp[mask, :3], axis=1).mean())
        tg = to_goal[mask]
        cos = (a_det[mask, :3] * tg).sum(1) / (
            np.linalg.norm(a_det[mask, :3], axis=1) * np.linalg.norm(tg, axis=1) + 1e-8
        )
        out[f"{name}_pi_cos_to_goal"] = float(cos.mean())
        out[f"{name}_dist"] = float(np.linalg.norm(tg, axis=1).mean())  # hand (obs[0:3]) to goal
    return out


STALL_RADIUS, STALL_STEPS = 2 * SUCCESS_RADIUS, 10


def handover(model: Any, make: Any, controllers: dict[str, Any]) -> dict[str, float]:
    """Counterfactual: run the deterministic policy; once it stalls (within STALL_RADIUS of the goal for
    STALL_STEPS steps without success) hand the episode to another controller for the rest of it.

    The env and the policy are deterministic, so up to the handover each episode is the one evaluated.
    Gives, per controller, the share of stalled episodes it then solves and the steps it takes: the
    realised outcome of acting as the expert / BC policy / the policy itself in the stall states.
    """
    from r2wrap.training.rng import preserved_global_rng

    out: dict[str, float] = {}
    for name, act in controllers.items():
        solved, steps_after, stalled = [], [], 0
        with preserved_global_rng():
            env = make()
            try:
                for _ in range(EVAL_EPISODES):
                    obs, _ = env.reset()
                    near, t_hand, success, done, t = 0, None, False, False, 0
                    while not done:
                        if t_hand is None:
                            action = model.predict(obs, deterministic=True)[0]
                        else:
                            action = act(obs)
                        obs, _r, term, trunc, info = env.step(action)
                        t += 1
                        success = success or bool(info.get("is_success", info.get("success", False)))
                        d = float(info.get("near_object", np.linalg.norm(obs[0:3] - obs[-3:])))
                        near = near + 1 if d <= STALL_RADIUS else 0
                        if t_hand is None and near >= STALL_STEPS and not success:
                            t_hand = t
                        done = bool(term or trunc)
                    if t_hand is not None:
                        stalled += 1
                        solved.append(success)
                        if success:
                            steps_after.append(t - t_hand)
            finally:
                env.close()
        out[f"handover_{name}_stalled"] = float(stalled)
        out[f"handover_{name}_solved"] = float(np.mean(solved)) if solved else float("nan")
        out[f"handover_{name}_steps"] = float(np.mean(steps_after)) if steps_after else float("nan")
    return out


def calibration(model: Any, eps: list[dict[str, Any]], a_det: th.Tensor) -> dict[str, float]:
    """The critic's Q(s, π(s)) against what the deterministic policy then realised from s.

    ``succ_mc_R``: 100·γ^(steps to the success step − 1) on the states of successful episodes (R only: the
    R² bonus of the last L steps, SAIL's target term and SAC's entropy terms left out); on the states of
    failed episodes the realised return is 0 under any labelling (no reward, never relabelled).
    """
    gamma = float(model.gamma)
    ok = np.concatenate([np.full(len(e["states"]), e["success"]) for e in eps])
    to_end = np.concatenate([np.arange(len(e["states"]))[::-1] for e in eps])
    with th.no_grad():
        q = min_q(model, th.as_tensor(np.concatenate([e["states"] for e in eps])), a_det).numpy()
    out = {"succ_q_pi": float(q[ok].mean()) if ok.any() else float("nan")}
    out["succ_mc_R"] = float((100.0 * gamma ** to_end[ok]).mean()) if ok.any() else float("nan")
    out["fail_q_pi"] = float(q[~ok].mean()) if (~ok).any() else float("nan")
    return out


def coverage(states: np.ndarray, reference: np.ndarray) -> float:
    """Mean Euclidean distance (raw obs) from each state to its nearest neighbour in ``reference``."""
    ref = th.as_tensor(reference)
    best = [
        th.cdist(th.as_tensor(chunk), ref).min(dim=1)[0] for chunk in np.array_split(states, max(1, len(states) // 512))
    ]
    return float(th.cat(best).mean())


def analyse() -> list[dict[str, Any]]:
    from r2wrap import baselines, datasets, experts
    from r2wrap.training.envs import env_maker

    cfg = grid_config()
    resolved = {**baselines.defaults(METHOD, recipe="paper"), **HYPER}
    make = env_maker(TASK, {}, {k: resolved.get(k) for k in ("gamma", "horizon")})
    eval_make = lambda: make(cfg.resolved_eval_seed)  # noqa: E731
    demos = datasets.to_transitions(datasets.load(DEMOS), bonus=0)
    model, _ = baselines.build(METHOD, make(SEED), demos=demos, seed=SEED, hyper=dict(HYPER), recipe="paper")
    demo_obs = th.as_tensor(np.asarray(demos.observations, dtype=np.float32))
    demo_act_raw = np.asarray(demos.actions, dtype=np.float32)
    demo_act = th.as_tensor(np.clip(demo_act_raw, -1, 1))
    print(
        f"demo states: {len(demo_obs)}, demo actions outside [-1, 1]: {float((np.abs(demo_act_raw) > 1).mean()):.3f}",
        flush=True,
    )

    expert = experts.for_task(TASK)
    bc, _ = baselines.build("bconly", make(SEED), demos=demos, seed=SEED, hyper={"bc_updates": BC_UPDATES})
    bc.learn(BC_UPDATES)
    bc_det = rollouts(bc, eval_make, True)
    bc_states = bc_det["states"]  # the BC policy's own eval trajectories: non-demo states, fixed for every checkpoint
    bc_success = float(np.mean([e["success"] for e in bc_det["episodes"]]))
    print(f"BC-only ({BC_UPDATES} updates): deterministic success {bc_success:.2f} on the eval episodes", flush=True)
    with th.no_grad():
        bc_on_bc = th.tanh(bc.actor.get_action_dist_params(th.as_tensor(bc_states))[0])

    online = online_states()
    rows = []
    snaps = sorted((RUN_DIR / "snapshots").glob("step-*.pt"))
    tb = tensorboard_columns([int(p.stem.split("-")[1]) for p in snaps])
    for path in snaps:
        snap = th.load(path, weights_only=False)
        model.policy.load_state_dict(snap["policy"])
        model.policy.set_training_mode(False)
        step = int(snap["step"])
        det = rollouts(model, eval_make, True)
        sto = rollouts(model, eval_make, False, seed=STOCH_TORCH_SEED)
        eps = det["episodes"]
        final = np.array([e["dists"][-1] for e in eps])
        closest = np.array([e["dists"].min() for e in eps])
        ok = np.array([e["success"] for e in eps])
        failed = ~ok
        n_fail = int(failed.sum())
        row: dict[str, Any] = {
            "step": step,
            "ent_coef": snap["ent_coef"],
            "train_success_last100": snap["train_success_last100"],
            "det_success": float(ok.mean()),
            "stoch_success": float(np.mean([e["success"] for e in sto["episodes"]])),
            "det_mean_length": float(np.mean([len(e["dists"]) for e in eps])),
            "det_final_dist": float(final.mean()),
            "det_final_dist_failed": float(final[failed].mean()) if n_fail else float("nan"),
            "det_closest_dist_failed": float(closest[failed].mean()) if n_fail else float("nan"),
            "failed": n_fail,
            "near_miss_share": float((final[failed] <= 2 * SUCCESS_RADIUS).mean()) if n_fail else float("nan"),
            "passed_close_share": float((closest[failed] <= 2 * SUCCESS_RADIUS).mean()) if n_fail else float("nan"),
            "stoch_final_dist": float(np.mean([e["dists"][-1] for e in sto["episodes"]])),
        }
        # how much the hand still moves over a failed episode's last 20 steps (oscillation / stuck)
        moves = [np.abs(np.diff(e["states"][-20:, 0:3], axis=0)).sum(1).mean() for e in eps if not e["success"]]
        row["failed_last20_hand_move"] = float(np.mean(moves)) if moves else float("nan")
        row.update(policy_stats(model, det["states"]))
        # distance before each action: the previous step's info (tcp to goal); the first from the obs (hand to goal)
        before = [np.r_[np.linalg.norm(e["states"][0, 0:3] - e["states"][0, -3:]), e["dists"][:-1]] for e in eps]
        near = np.concatenate(before) <= 2 * SUCCESS_RADIUS
        with th.no_grad():
            a_det = th.tanh(model.actor.get_action_dist_params(th.as_tensor(det["states"]))[0])
            row["sat_share_near_goal"] = (
                float((a_det[th.as_tensor(near)].abs() > 0.99).float().mean()) if near.any() else float("nan")
            )
            row["abs_a_near_goal"] = float(a_det[th.as_tensor(near)].abs().mean()) if near.any() else float("nan")
            pi_demo = th.tanh(model.actor.get_action_dist_params(demo_obs)[0])
            row["demo_pi_minus_a"] = float((pi_demo - demo_act).norm(dim=1).mean())
            q_pi, q_demo = min_q(model, demo_obs, pi_demo), min_q(model, demo_obs, demo_act)
            row["demo_q_pi"] = float(q_pi.mean())
            row["demo_q_demo"] = float(q_demo.mean())
            row["demo_share_q_pi_gt_demo"] = float((q_pi > q_demo).float().mean())
            pi_bcs = th.tanh(model.actor.get_action_dist_params(th.as_tensor(bc_states))[0])
            row["bc_dist_on_bc_states"] = float((pi_bcs - bc_on_bc).norm(dim=1).mean())
            own = th.as_tensor(det["states"])
            bc_own = th.tanh(bc.actor.get_action_dist_params(own)[0])
            row["bc_dist_on_own_states"] = float((a_det - bc_own).norm(dim=1).mean())
            # critic's ranking on the policy's own eval states: its action vs the BC action
            row["own_share_q_pi_gt_bc"] = float((min_q(model, own, a_det) > min_q(model, own, bc_own)).float().mean())
        row.update(expert_columns(model, bc, expert, eps, a_det.numpy()))
        if n_fail >= 5:
            bc_act = lambda o: bc.predict(o, deterministic=True)[0]  # noqa: E731
            row.update(handover(model, eval_make, {"expert": expert, "bc": bc_act}))
        stall_states = np.concatenate(
            [e["states"][int(np.argmin(e["dists"])) + 1 :] for e in eps if not e["success"]] or [np.zeros((0, 39))]
        ).astype(np.float32)
        if len(stall_states):
            row["stall_nn_demo"] = coverage(stall_states, demo_obs.numpy())
            if online is not None:
                row["stall_nn_online"] = coverage(stall_states, online)
        row["own_nn_demo"] = coverage(det["states"][::4], demo_obs.numpy())
        row.update(calibration(model, eps, a_det))
        rows.append(row)
        row.update(tb.get(step, {}))
        print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in row.items()}), flush=True)
    return rows


def write(rows: list[dict[str, Any]], notes: list[str]) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    with open(OUT / "reach-stir2-ln-seed1.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(dict.fromkeys(k for r in rows for k in r)))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    (OUT / "curve-check.txt").write_text("\n".join(notes) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [r["step"] for r in rows]
    panels = [
        ("success (50 eval episodes)", ["det_success", "stoch_success", "train_success_last100"]),
        ("entropy coefficient α", ["ent_coef"]),
        ("policy std / entropy", ["std_mean", "entropy_est"]),
        ("final distance to goal (det.)", ["det_final_dist", "det_final_dist_failed", "det_closest_dist_failed"]),
        ("failed episodes (det.)", ["near_miss_share", "passed_close_share"]),
        ("saturation |a|>0.99", ["sat_share", "sat_share_near_goal"]),
        ("‖π(s) − a‖", ["demo_pi_minus_a", "bc_dist_on_bc_states", "bc_dist_on_own_states"]),
        ("Q on demo states (min twin)", ["demo_q_pi", "demo_q_demo"]),
        (
            "share where critic prefers π",
            ["demo_share_q_pi_gt_demo", "own_share_q_pi_gt_bc", "share_q_mean_below_sampled"],
        ),
        (
            "failed episodes after closest approach: action",
            ["stall_pi_xyz_norm", "stall_expert_xyz_norm", "stall_pi_cos_to_goal"],
        ),
        ("there: Q (min twin)", ["stall_q_pi", "stall_q_expert", "stall_q_bc"]),
        ("critic vs realised (det. episodes)", ["succ_q_pi", "succ_mc_R", "fail_q_pi"]),
        ("handover at a stall: share then solved", ["handover_expert_solved", "handover_bc_solved", "det_success"]),
        ("TensorBoard (mean over the 1250 steps before)", ["tb_actor_sac_loss", "tb_bc_term", "tb_sail_bonus"]),
    ]
    fig, axes = plt.subplots(3, 5, figsize=(20, 10))
    for ax in axes.flat[len(panels) :]:
        ax.axis("off")
    for ax, (title, keys) in zip(axes.flat, panels, strict=False):
        for k in keys:
            ax.plot(steps, [r.get(k, float("nan")) for r in rows], marker="o", ms=3, label=k)
        ax.axvspan(7500, 10000, color="0.9")
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=6)
        ax.tick_params(labelsize=7)
    fig.suptitle("STIR² + LayerNorm critic, reach-v3, seed 1: the dip (grey: 7.5k–10k steps)", fontsize=10)
    fig.tight_layout()
    fig.savefig(OUT / "reach-stir2-ln-seed1.png", dpi=90)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--analyse", action="store_true", help="only analyse the snapshots already in the run folder")
    p.add_argument("--smoke", action="store_true", help="a 1250-step run, 2 episodes, elsewhere (checks the script)")
    args = p.parse_args(argv)
    if args.smoke:
        global STEPS, EVAL_EPISODES, RUN_DIR, OUT, BC_UPDATES
        STEPS, EVAL_EPISODES, BC_UPDATES = 1250, 2, 50
        RUN_DIR, OUT = RUN_DIR.with_name("smoke"), RUN_DIR.with_name("smoke-out")
    th.set_num_threads(1)
    if not args.analyse and not (RUN_DIR / "summary.json").exists():
        train_with_snapshots()
    notes = compare_curves()
    print("\n".join(notes), flush=True)
    rows = analyse()
    write(rows, notes)
    return 0


if __name__ == "__main__":
    sys.exit(main())
