"""FetchPush: SAC + HER against SAC + HER + R² + demonstrations, 3 seeds.

Both learners are SB3's SAC with ``MultiInputPolicy`` and SB3's ``HerReplayBuffer`` (4 future goals
per real transition) on ``r2wrap.make_env("robotics/FetchPush-v4")`` (R = 100 on the success step,
the episode ends there, the 50-step limit truncates). ``her-r2`` adds what the README's "R² + HER"
describes: the 100 expert episodes of ``r2wrap/robotics-FetchPush-v4/expert-v0`` written into the HER
buffer with their R² labels (``r2wrap.sb3.add_demonstrations``, the bonus on the L = 5 steps before
each real success; HER relabels their goals too, without bonus), and ``R2Callback`` relabelling the
agent's own real successes. Nothing else differs: same seed, nets, learning rate, budget.

The recipe (SB3-zoo's HER settings for Fetch, scaled to 2 CPU cores): [256, 256] nets, batch 256,
lr 1e-3, γ 0.95, τ 0.05, 1000 steps before learning, one gradient step per env step. Every
``--eval-every`` steps the deterministic policy plays ``--eval-episodes`` fresh episodes (env seed
``10_000 + seed``). A run writes ``curve.csv`` and ``summary.json`` to ``OUT/<method>-seed<seed>/``
when it ends, ``OUT`` being ``runs/fetch_her`` (``--out``), or the committed
``studies/fetch-her/results`` with ``--write``; a run whose summary there has the same steps and
evaluation settings is kept, any other is trained (again), an interrupted one starts over (a run is a
few minutes). ``summary.json`` names the commit of the r2wrap that ran (``PYTHONPATH=<a git worktree>
python studies/fetch-her/fetch_her.py`` runs a fixed one). At the end the table of ``OUT`` is printed and
written there (``TABLE.md``, ``fetch_push.png``). The dataset is built on first use under
``runs/fetch_her/datasets`` (the expert: 100/100 on seeds 0–99, about 20 s).

    python studies/fetch-her/fetch_her.py --seeds 0 --steps 1000             # a short try, in runs/fetch_her
    python studies/fetch-her/fetch_her.py --seeds 0,1,2 --write              # the committed results, 20k steps
    python studies/fetch-her/fetch_her.py --report --write                   # their table + PNG again
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import sys
import time
import warnings
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
#: The committed results (written only with ``--write``).
RESULTS = Path(__file__).resolve().parent / "results"
#: Where runs go without ``--write``.
SCRATCH = ROOT / "runs" / "fetch_her"
DATASETS = ROOT / "runs" / "fetch_her" / "datasets"
TASK = "robotics/FetchPush-v4"
METHODS = ("her", "her-r2")
FIELDS = ("step", "success_rate", "successes", "episodes", "mean_length", "train_success_100", "bonus")


def _demos() -> Any:
    os.environ.setdefault("MINARI_DATASETS_PATH", str(DATASETS))
    from r2wrap.datasets import build_dataset, dataset_id, load, to_transitions
    from r2wrap.datasets.location import dataset_dir

    if dataset_dir(dataset_id(TASK)) is None:
        DATASETS.mkdir(parents=True, exist_ok=True)
        build_dataset(TASK, episodes=100, seed=0, out=DATASETS, progress=False)
    return to_transitions(load(dataset_id(TASK)))


def _source_commit() -> str:
    """The commit of the r2wrap that ran (``PYTHONPATH=<a git worktree>`` runs a fixed one)."""
    import subprocess

    import r2wrap

    where = Path(r2wrap.__file__).resolve().parents[1]
    out = subprocess.run(["git", "-C", str(where), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    return out.stdout.strip() or "unknown"


def finished(folder: Path, steps: int, eval_every: int, eval_episodes: int) -> bool:
    """True when ``folder/summary.json`` is a run of these steps and evaluation settings."""
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return False
    settings = (summary.get("steps"), summary.get("eval_every", 2500), summary.get("eval_episodes"))
    return settings == (steps, eval_every, eval_episodes)


def run(method: str, seed: int, steps: int, eval_every: int, eval_episodes: int, root: Path = SCRATCH) -> Path:
    """Train one learner, evaluating as it goes; returns the result folder ``root/<method>-seed<seed>``."""
    import torch
    from stable_baselines3 import SAC, HerReplayBuffer
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    from r2wrap.sb3 import R2Callback, add_demonstrations
    from r2wrap.tasks import make_env
    from r2wrap.training.evaluation import evaluate_success

    torch.set_num_threads(1)
    out = root / f"{method}-seed{seed}"
    env = make_env(TASK, seed=seed, gamma=0.95)
    eval_env = make_env(TASK, seed=10_000 + seed, gamma=0.95)
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        learning_rate=1e-3,
        buffer_size=200_000,
        learning_starts=1000,
        batch_size=256,
        tau=0.05,
        gamma=0.95,
        policy_kwargs={"net_arch": [256, 256]},
        seed=seed,
        verbose=0,
    )
    callbacks: list[BaseCallback] = []
    r2: R2Callback | None = None
    if method == "her-r2":
        add_demonstrations(model.replay_buffer, _demos(), horizon=5, gamma=0.95)
        r2 = R2Callback(horizon=5)
        callbacks.append(r2)
    rows: list[dict[str, Any]] = []
    wins: list[bool] = []

    def evaluate(step: int) -> None:
        res = evaluate_success(lambda o: model.predict(o, deterministic=True)[0], eval_env, eval_episodes)
        bonus = round(r2.schedule.value, 4) if r2 is not None else ""
        rows.append(
            {
                "step": step,
                "success_rate": res["success_rate"],
                "successes": res["successes"],
                "episodes": eval_episodes,
                "mean_length": res["mean_length"],
                "train_success_100": round(statistics.fmean(wins[-100:]), 3) if wins else 0.0,
                "bonus": bonus,
            }
        )
        print(f"{method} seed {seed} step {step}: eval {res['success_rate']:.2f}", flush=True)

    class Eval(BaseCallback):
        def _on_step(self) -> bool:
            for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
                if done:
                    wins.append(bool(info.get("is_success", False)) and not info.get("TimeLimit.truncated", False))
            if self.num_timesteps % eval_every == 0:
                evaluate(self.num_timesteps)
            return True

    start = time.perf_counter()
    evaluate(0)
    model.learn(steps, callback=CallbackList([*callbacks, Eval()]))
    wall = time.perf_counter() - start
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "curve.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    summary = {
        "task": TASK,
        "method": method,
        "seed": seed,
        "steps": steps,
        "final_success_rate": rows[-1]["success_rate"],
        "mean_success_last_3": statistics.fmean(r["success_rate"] for r in rows[-3:]),
        "best_success_rate": max(r["success_rate"] for r in rows),
        "wall_time_s": round(wall, 1),
        "env_steps_per_s": round(steps / wall, 1),
        "eval_every": eval_every,
        "eval_episodes": eval_episodes,
        "source": _source_commit(),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return out


def no_action_floor(seed: int, episodes: int) -> float:
    """Success of a policy that never moves (zero actions) on a run's evaluation episodes.

    Fetch samples some goals within the 5 cm success radius of the puck's start, so these episodes
    succeed whatever the policy does: a learner at this rate has not learnt to push.
    """
    import numpy as np

    from r2wrap.tasks import make_env
    from r2wrap.training.evaluation import evaluate_success

    env = make_env(TASK, seed=10_000 + seed, gamma=0.95)
    return float(evaluate_success(lambda o: np.zeros(4), env, episodes)["success_rate"])


def report(root: Path = SCRATCH) -> str:
    """A Markdown table of the runs in ``root`` (mean ± std of the final and last-3 success over seeds, and
    the no-action floor of the same evaluation episodes), written to ``root/TABLE.md`` with
    ``fetch_push.png`` (:func:`r2wrap.bench.plots.plot_curves`)."""
    import numpy as np

    from r2wrap.bench.plots import plot_curves
    from r2wrap.bench.results import RunRecord

    lines = [
        "| method | seeds | final ± std | last-3 mean | best | per-seed final | no-action floor per seed | steps/s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    records = []
    for method in METHODS:
        folders = sorted(root.glob(f"{method}-seed*/summary.json"))
        if not folders:
            continue
        sums = [json.loads(p.read_text()) for p in folders]
        for p, s in zip(folders, sums, strict=True):
            with open(p.parent / "curve.csv") as f:
                records.append(
                    RunRecord(p.parent.name, TASK, method, int(s["seed"]), {}, list(csv.DictReader(f)), True)
                )
        finals = [s["final_success_rate"] for s in sums]
        floors = [no_action_floor(s["seed"], s["eval_episodes"]) for s in sums]
        lines.append(
            f"| `{method}` | {len(sums)} | {np.mean(finals):.2f} ± {np.std(finals):.2f} | "
            f"{np.mean([s['mean_success_last_3'] for s in sums]):.2f} | "
            f"{np.mean([s['best_success_rate'] for s in sums]):.2f} | "
            f"{', '.join(f'{x:.2f}' for x in finals)} | "
            f"{', '.join(f'{x:.2f}' for x in floors)} | "
            f"{np.mean([s['env_steps_per_s'] for s in sums]):.0f} |"
        )
    if not records:
        return f"no runs in {root}"
    root.mkdir(parents=True, exist_ok=True)
    plot_curves(records, root, reps=2000, filename="fetch_push.png")
    text = "\n".join(lines)
    (root / "TABLE.md").write_text(
        f"# {TASK}, generated by `python studies/fetch-her/fetch_her.py --report`\n\n{text}\n\n![](fetch_push.png)\n"
    )
    return text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--methods", default=",".join(METHODS))
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--steps", type=int, default=20_000)
    p.add_argument("--eval-every", type=int, default=2500)
    p.add_argument("--eval-episodes", type=int, default=50)
    p.add_argument("--out", type=Path, default=SCRATCH, help=f"where runs and the table go (default {SCRATCH})")
    p.add_argument("--write", action="store_true", help=f"write the committed results, {RESULTS}, instead")
    p.add_argument("--report", action="store_true", help="train nothing: the table and PNG of what is there")
    args = p.parse_args(argv)
    root = RESULTS if args.write else args.out.resolve()
    if root == RESULTS.resolve() and not args.write:
        p.error(f"{RESULTS} holds the committed results: pass --write to write there")
    methods = [m for m in args.methods.split(",") if m]
    for method in methods:
        if method not in METHODS:
            p.error(f"unknown method {method!r}; valid: {', '.join(METHODS)}")
    if not args.report:
        warnings.filterwarnings("ignore", category=UserWarning)
        for seed in (int(s) for s in args.seeds.split(",")):
            for method in methods:
                folder = root / f"{method}-seed{seed}"
                if finished(folder, args.steps, args.eval_every, args.eval_episodes):
                    print(f"kept {folder} ({args.steps} steps, finished)", flush=True)
                    continue
                done = run(method, seed, args.steps, args.eval_every, args.eval_episodes, root)
                print(f"wrote {done}", flush=True)
    print(report(root))
    return 0


if __name__ == "__main__":
    sys.exit(main())
