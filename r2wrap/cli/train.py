"""``r2wrap train``: train one method on one task and write a run folder."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from r2wrap.cli._options import add_assignments, add_evaluation, add_success_key
from r2wrap.errors import InvalidParameterError

HELP = "train a method (SAC, SAC-Demo, SAC-R², ...) on a task and write a run folder"

EPILOG = """\
examples:
  r2wrap train metaworld/button-press-v3 --method r2 --demos r2wrap/metaworld-button-press-v3/expert-v0 \\
      --steps 15000 --seed 0
  r2wrap train metaworld/button-press-v3 --method r2 --demos r2wrap/metaworld-button-press-v3/expert-v0 \\
      --recipe paper
  r2wrap train metaworld/reach-v3 --method sac --steps 20000 --set learning_rate=3e-4 --set net_arch=[256,256]
  r2wrap train my_package.envs:MyEnv --method sac --env-option max_steps=200 --success-key solved --steps 10000
  r2wrap train --resume runs/metaworld-reach-v3/r2-seed0-20260101-120000
  r2wrap train --resume RUN_DIR --steps 40000          (extend a finished run)

Recipes: the default, --recipe best, is the best of the Table 1 results (docs/results/table1.md): on Meta-World
every method sees goal-relative features (env option relative_features=true: goal - hand, goal - object,
object - hand and their lengths), and r2 has a LayerNorm critic (critic_layer_norm=true; rlpd has one
in every recipe). --recipe paper is the paper's settings: raw observations, no LayerNorm (learning
rate 1e-3 in both; the authors' 5e-3 is --set learning_rate=5e-3). A run's config.yaml states what its
recipe chose.

Options are merged in this order (later wins): the defaults (the recipe's), --config YAML, the flags,
--set. --set KEY=VALUE takes a run option (eval_every, ...) or a learner setting (learning_rate,
batch_size, gamma, net_arch, horizon, bonus, lambda_bc, ...; `hyper.KEY` to be explicit).
Every method takes the recipe settings: demo_fraction (share of each batch drawn from the demos;
r2, rlpd and ibrl 0.5, others 0), critic_layer_norm, n_critics, gradient_steps, learning_rate,
cql_weight (a conservative term on the policy's actions in the critic loss; 0: none); r2, bc and stir2 take
success_store (how many transitions of the demo store the agent's own successes may take, each successful
episode written there as it ends, the oldest out first; 0, the default: none), e.g.
  r2wrap train metaworld/reach-v3 --method r2 --demos r2wrap/metaworld-reach-v3/expert-v0 \\
      --set demo_fraction=0.5 --set critic_layer_norm=true --set gradient_steps=2 --set learning_rate=5e-3
"""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``train`` sub-command."""
    p = subparsers.add_parser(
        "train", help=HELP, description=HELP, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("task", nargs="?", help="a task (metaworld/reach-v3), a Gymnasium id or a module:Class entry point")
    p.add_argument(
        "--method",
        help="sac, demo, fd, bc, sail, r2, stir2, bconly, rlpd, ibrl, in any case (default r2; "
        "on Dict-observation tasks, robotics/Fetch*: sac, demo, r2)",
    )
    p.add_argument(
        "--recipe",
        help="whose defaults: best (the default: the best measured, goal-relative features on Meta-World "
        "and r2's LayerNorm critic) or paper (the paper's settings)",
    )
    p.add_argument("--demos", help="dataset id, e.g. r2wrap/metaworld-reach-v3/expert-v0 (see `r2wrap datasets list`)")
    p.add_argument("--steps", type=int, help="environment steps (default 20000)")
    p.add_argument("--seed", type=int, help="seed (default 0)")
    p.add_argument("--config", metavar="YAML", help="a YAML file of options (the keys of config.yaml's `options`)")
    add_evaluation(p)
    p.add_argument("--eval-seed", type=int, help="seed of the eval env (default seed + 1000000)")
    p.add_argument("--checkpoint-every", type=int, help="steps between checkpoints (default 5000; 0: only at the end)")
    p.add_argument("--run-dir", metavar="DIR", help="the run folder (default runs/<task>/<method>-seed<seed>-<time>)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue the run in RUN_DIR from its last checkpoint")
    add_assignments(
        p,
        "--set",
        "sets",
        "set an option or learner setting (repeatable; VALUE is YAML), e.g. her=true (HER, robotics/Fetch*)",
    )
    add_assignments(p, "--env-option", "env_sets", "an option for the env maker (repeatable)")
    add_success_key(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
    return p


_FLAGS = (
    "method",
    "recipe",
    "demos",
    "steps",
    "seed",
    "eval_every",
    "eval_episodes",
    "eval_seed",
    "checkpoint_every",
    "run_dir",
)


def build_config(args: argparse.Namespace) -> Any:
    """The :class:`~r2wrap.training.TrainConfig` the command line asks for (not for ``--resume``)."""
    from r2wrap.training.config import TrainConfig, load_yaml, parse_assignment

    values: dict[str, Any] = load_yaml(args.config) if args.config else {}
    if "options" in values and isinstance(values["options"], dict):  # a run's config.yaml
        values = dict(values["options"])
        values.pop("run_dir", None)
        values.setdefault("recipe", "paper")  # a run from before recipes ran the paper's settings
    values["hyper"] = dict(values.get("hyper") or {})
    values["env_options"] = dict(values.get("env_options") or {})
    if args.task is not None:
        values["task"] = args.task
    for name in _FLAGS:
        if getattr(args, name, None) is not None:
            values[name] = getattr(args, name)
    fields = set(TrainConfig.field_names()) - {"hyper", "env_options", "task"}
    bare: list[str] = []
    for text in args.sets:
        key, value = parse_assignment(text)
        if key.startswith("hyper."):
            values["hyper"][key.removeprefix("hyper.")] = value
        elif key.startswith(("env_options.", "env.")):
            values["env_options"][key.partition(".")[2]] = value
        elif key in fields:
            values[key] = value
        else:
            values["hyper"][key] = value
            bare.append(key)
    _check_set_keys(bare, values.get("method", "r2"), sorted(fields))
    for text in args.env_sets:
        key, value = parse_assignment(text)
        values["env_options"][key] = value
    if getattr(args, "success_key", None):
        from r2wrap.training.envs import SUCCESS_KEY

        values["env_options"][SUCCESS_KEY] = args.success_key
    if args.no_progress:
        values["progress"] = False
    if "task" not in values:
        raise InvalidParameterError("name a TASK (e.g. metaworld/reach-v3), or --resume RUN_DIR")
    return TrainConfig.from_dict(values)


def _check_set_keys(keys: list[str], method: object, fields: list[str]) -> None:
    """A ``--set`` key that is neither a run option nor a setting of the method, with the closest of both."""
    from r2wrap.baselines import registry

    if not isinstance(method, str) or method.lower() not in registry.METHODS:
        return  # the config names the unknown method
    valid = registry.setting_names(method.lower())
    for key in keys:
        if key not in valid:
            match = registry.closest(key, [*valid, *fields])
            every = f"the run options {', '.join(fields)} and the settings {', '.join(valid)}"
            hint = f"did you mean {match!r}?" if match else f"valid: {every}"
            raise InvalidParameterError(f"`--set {key}`: unknown key for method {method.lower()!r}; {hint}")


def check_before_training(cfg: Any) -> None:
    """What ``train`` would find only after making the run folder: the dataset and the env.

    Raises:
        InvalidParameterError: a dataset id found nowhere (how to get it), an env that is not a task
            and cannot be built, or one with a non-``Box`` action space.
        MissingSuccessSignalError: an env whose steps report no success (add ``--success-key``).
    """
    from r2wrap.baselines.registry import defaults
    from r2wrap.training.envs import check_env_trainable

    if cfg.demos is not None:
        from r2wrap.datasets.load import not_found_error
        from r2wrap.datasets.location import dataset_dir

        if dataset_dir(str(cfg.demos)) is None:
            raise not_found_error(str(cfg.demos))
    resolved = {**defaults(cfg.method), **cfg.hyper}
    check_env_trainable(cfg.task, cfg.env_options, {k: resolved.get(k) for k in ("gamma", "horizon")})


def describe_recipe(cfg: Any) -> str:
    """One line: the run's recipe and the settings in which the recipes differ (printed before training).

    Example:
        >>> from r2wrap.training import TrainConfig
        >>> print(describe_recipe(TrainConfig("metaworld/reach-v3", method="sac")))
        recipe best (the best measured): relative_features=true, critic_layer_norm=false; --recipe paper: ...
        >>> print(describe_recipe(TrainConfig("metaworld/reach-v3", recipe="paper")))
        recipe paper (the paper's settings): relative_features=false, critic_layer_norm=false
    """
    from r2wrap.baselines.registry import defaults, recipe_env_options

    shown = {k: cfg.env_options.get(k, False) for k in recipe_env_options(cfg.task, "best")}
    shown["critic_layer_norm"] = {**defaults(cfg.method), **cfg.hyper}["critic_layer_norm"]
    text = ", ".join(f"{k}={str(v).lower()}" for k, v in shown.items())
    if cfg.recipe == "best":
        return f"recipe best (the best measured): {text}; --recipe paper: the paper's settings"
    return f"recipe {cfg.recipe} (the paper's settings): {text}"


def run(args: argparse.Namespace) -> int:
    """Run ``r2wrap train``."""
    from r2wrap.training.trainer import resume_config, train

    if args.resume:
        given = {name: getattr(args, name) for name in _FLAGS if name not in ("run_dir",)}
        if args.task is not None:
            given["task"] = args.task
        if args.config or args.sets or args.env_sets:
            raise InvalidParameterError("--resume takes the run's own settings: drop --config/--set/--env-option")
        if args.run_dir is not None:
            raise InvalidParameterError("--resume RUN_DIR names the run folder: drop --run-dir")
        cfg = resume_config(args.resume, **given)
        if args.no_progress:
            cfg = cfg.replace(progress=False)
    else:
        cfg = build_config(args)
        check_before_training(cfg)
        print(describe_recipe(cfg))
    try:
        result = train(cfg, resume=bool(args.resume), echo=print)
    except KeyboardInterrupt:
        where = cfg.run_dir or "RUN_DIR (the run folder printed above)"
        print(f"\ninterrupted; continue from the last checkpoint with: r2wrap train --resume {where}", file=sys.stderr)
        return 130
    run_folder, last = result.run, result.history[-1]
    print(f"run folder:  {run_folder.path}")
    print(f"  curve:       {run_folder.curve_csv}")
    print(f"  plot:        {run_folder.curve_png}")
    print(f"  summary:     {run_folder.summary_json}")
    print(f"  tensorboard: {run_folder.tensorboard}   (tensorboard --logdir {run_folder.tensorboard})")
    print(f"  model:       {run_folder.model_zip}")
    if result.checkpoints:
        print(f"  checkpoint:  {result.checkpoints[-1]}   (resume: r2wrap train --resume {run_folder.path})")
    print(
        f"final success rate: {last['success_rate']:.2f} ({last['successes']}/{last['episodes']} episodes, "
        f"95% CI {last['ci_low']:.2f}-{last['ci_high']:.2f}) at step {last['step']}; "
        f"wall time {result.summary['wall_time_s']:.0f} s"
    )
    return 0
