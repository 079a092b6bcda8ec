"""What the critics of the few-demo runs think the actor's actions are worth, against what the labels allow.

For each run folder given (``r2wrap train`` runs with ``--set demo_episodes=N``; their TensorBoard logs
are in ``<run>/tensorboard/``, not committed), this prints:

- **the labels' batch value**: the discounted return-to-go of the run's own demo episodes under the
  rewards the learner trains on (R on success, plus R²'s bonus b on the last L non-final steps when the
  learner relabels: ``r2``, ``stir2``; the env's rewards for ``rlpd``), averaged over the demo rows and
  weighted by the run's ``demo_fraction``; the online rows count 0, which is their value while no
  online episode succeeds (the run's last training success is beside it). A critic that rates the
  actor's actions no better than the demonstrations' own returns stays at or under it.
- **the critics' value of the actor's action**: ``-train/actor_loss`` over the last ``--last`` steps,
  i.e. the batch mean of Q(s, π(s)) − α·log π(a|s) (α, ``train/ent_coef``, beside it). Only for learners
  whose actor loss has no BC term (``r2``, ``rlpd``, ``sac``, ``demo``).
- **the final actor's distance from the demos' actions**: the mean over the run's demo rows of
  ‖π(s) − a‖₂, π the deterministic action of the run's final ``model.zip``, s in the env's observation form
  (for every learner; "–" without a ``model.zip``). Meta-World's actions are in [-1, 1]⁴, so 0 is the demos'
  own action and 4 the farthest.

    python studies/few-demo-values/few_demo_values.py runs/table1/*/r2-rel-ln-*demos-seed? \\
        runs/table1/*/rlpd-rel-*demos-seed? --out studies/few-demo-values/few-demo-values.md
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from r2wrap.baselines._buffers import discounted_returns
from r2wrap.bench.tensorboard import read_scalars, window_means

NO_BC_TERM = ("r2", "rlpd", "sac", "demo")


def labels_value(episodes: list[Any], *, success_reward: float, bonus: float, horizon: int, gamma: float) -> float:
    """The mean over the demo rows of the discounted return-to-go under the rewards the learner trains on.

    The rewards are :func:`r2wrap.datasets.to_transitions`' (R² labels when ``bonus`` > 0, the episodes'
    own when 0), the returns :func:`r2wrap.baselines._buffers.discounted_returns`'.

    >>> from types import SimpleNamespace
    >>> ep = SimpleNamespace(observations=np.zeros((4, 1)), actions=np.zeros((3, 1)),
    ...     rewards=np.array([0.0, 0.0, 100.0]), terminations=np.array([False, False, True]),
    ...     truncations=np.zeros(3, dtype=bool))
    >>> labels_value([ep], success_reward=100.0, bonus=10.0, horizon=1, gamma=0.5)  # rewards 0, 10, 100: 30, 60, 100
    63.333333333333336
    """
    from r2wrap.datasets import to_transitions

    t = to_transitions(episodes, horizon=horizon, bonus=bonus, gamma=gamma, success_reward=success_reward, verify=False)
    return float(discounted_returns(t.rewards, t.lengths, gamma).mean())


def _config(run: Path) -> dict[str, Any]:
    return yaml.safe_load((run / "config.yaml").read_text())


def _demo_episodes(dataset_id: str, episodes: int) -> list[Any]:
    """The run's demos: the dataset's first ``episodes`` episodes, as ``--set demo_episodes=`` takes them."""
    from r2wrap.datasets import load

    ds = load(dataset_id)
    return list(ds.iterate_episodes(range(min(episodes, ds.total_episodes))))


def _demos_and_model(run: Path, episodes: list[Any]) -> tuple[Any, Any]:
    """The run's demos ``episodes`` in its env's observation form (as ``r2wrap train`` gives them to the
    learner: raw rewards, :func:`r2wrap.datasets.fit_to_env`) and the run's final model."""
    from r2wrap.baselines import build, defaults
    from r2wrap.datasets import fit_to_env, to_transitions
    from r2wrap.training import resume_config
    from r2wrap.training.envs import env_maker

    cfg = resume_config(run)
    resolved = {**defaults(cfg.method), **cfg.hyper}  # the run's recipe is in cfg.hyper
    env = env_maker(cfg.task, cfg.env_options, {k: resolved.get(k) for k in ("gamma", "horizon")})(cfg.seed)
    demos = fit_to_env(to_transitions(episodes, bonus=0), env)
    # a small replay buffer (the weights are all that is loaded), still room for every demo row
    hyper = {**dict(cfg.hyper), "buffer_size": len(demos.rewards) + 1000}
    model, _ = build(cfg.method, env, demos=demos, seed=cfg.seed, hyper=hyper)
    model.set_parameters(str(run / "model.zip"))
    return demos, model


def actor_distance(run: Path, episodes: list[Any]) -> float:
    """The mean over the run's demo rows of ‖π(s) − a‖₂, π the final model's deterministic action."""
    demos, model = _demos_and_model(run, episodes)
    actions, _ = model.predict(demos.observations, deterministic=True)
    return float(np.linalg.norm(actions - demos.actions, axis=1).mean())


def _bonus(method: str, hyper: dict[str, Any]) -> float:
    from r2wrap.bound import max_bonus

    if method not in ("r2", "stir2", "ibrl") and not hyper.get("r2_labels"):
        return 0.0  # the env's rewards
    if hyper.get("bonus") is not None:
        return float(hyper["bonus"])
    return max_bonus(float(hyper["success_reward"]), int(hyper["horizon"]), float(hyper["gamma"]))


def _number(x: float, digits: int) -> str:
    """``x`` to ``digits`` decimals, "–" for NaN (nothing logged)."""
    return "–" if np.isnan(x) else f"{x:.{digits}f}"


def run_row(run: Path, last: int) -> list[str]:
    """One table row: run, demos, the labels' batch value, -actor_loss and α over the last ``last`` steps,
    the last training success, the final actor's distance from the demos' actions."""
    cfg = _config(run)
    opts, hyper = cfg["options"], cfg["resolved_hyper"]
    method = opts["method"]
    episodes = _demo_episodes(opts["demos"], int(opts["demo_episodes"]))
    labels = batch = "–"  # the learners with a BC term (and BC alone) are not compared with the labels
    if method in NO_BC_TERM:
        bonus = _bonus(method, hyper)
        value = labels_value(
            episodes,
            success_reward=float(hyper["success_reward"]),
            bonus=bonus,
            horizon=int(hyper["horizon"]),
            gamma=float(hyper["gamma"]),
        )
        fraction = float(hyper.get("demo_fraction") or 0.0)
        labels, batch = f"b = {bonus:.1f}", f"{fraction * value:.1f} ({fraction:.2f} × {value:.1f})"
    points = read_scalars(run, ["train/actor_loss", "train/ent_coef", "rollout/success_rate"])
    end = [max((s for s, _ in points["train/actor_loss"]), default=0)]
    actor = window_means(points["train/actor_loss"], end, last)[0]
    alpha = window_means(points["train/ent_coef"], end, last)[0]
    success = window_means(points["rollout/success_rate"], end, last)[0]
    critic = "–" if method not in NO_BC_TERM or np.isnan(actor) else f"{-actor:.1f}"
    try:
        complete = bool(json.loads((run / "summary.json").read_text()).get("complete"))
    except (OSError, ValueError):
        complete = False
    distance = actor_distance(run, episodes) if (run / "model.zip").exists() else float("nan")
    return [
        f"{run.parent.name}/{run.name}" + ("" if complete else f" (unfinished, at {end[0]} steps)"),
        str(len(episodes)),
        labels,
        batch,
        critic,
        _number(alpha, 3),
        _number(success, 2),
        _number(distance, 2),
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path, help="run folders (config.yaml and tensorboard/ in each)")
    ap.add_argument("--last", type=int, default=5000, help="the last steps averaged over (default 5000)")
    ap.add_argument("--out", type=Path, help="also write the table to this markdown file")
    args = ap.parse_args(argv)
    if args.last < 1:
        ap.error(f"--last should be >= 1. Received {args.last}")
    rows = []
    for run in args.runs:
        try:
            rows.append(run_row(run, args.last))
        except FileNotFoundError as e:
            raise SystemExit(f"{run}: {e}") from None
    head = [
        "run",
        "demos",
        "labels",
        "labels' batch value (demo share × demo rows' mean return)",
        f"critics' value of π(s), last {args.last // 1000}k steps",
        "α",
        "training success",
        "final actor's distance from the demos' actions",
    ]
    lines = [
        "# The critics' value of the actor's actions against the labels' (generated by "
        "`python studies/few-demo-values/few_demo_values.py`)\n",
        "| " + " | ".join(head) + " |",
        "|---" * len(head) + "|",
        *("| " + " | ".join(r) + " |" for r in rows),
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
