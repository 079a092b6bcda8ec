"""``r2wrap check TASK_OR_ENTRY_POINT``: print :func:`r2wrap.testing.check_env`'s report."""

from __future__ import annotations

import argparse
import importlib
import warnings
from collections.abc import Callable
from typing import Any

import gymnasium as gym

from r2wrap.cli._options import add_success_key
from r2wrap.errors import InvalidParameterError

__all__ = ["add_parser", "env_factory", "run"]


def _from_entry_point(target: str) -> Callable[[], gym.Env[Any, Any]]:
    module_name, _, attr = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise InvalidParameterError(f"cannot import module {module_name!r} of {target!r}: {exc}") from None
    obj = getattr(module, attr, None)
    if obj is None or not callable(obj):
        raise InvalidParameterError(f"{module_name!r} has no class or function {attr!r} (from {target!r})")
    return obj  # type: ignore[no-any-return]


def env_factory(target: str, gamma: float | None = None) -> Callable[[], gym.Env[Any, Any]]:
    """A function that builds the env ``target`` names: an r2wrap task, a ``module:Class`` or a Gymnasium id.

    Note:
        An r2wrap task is built in R² form with the learner's discount ``gamma``, which sets the
        wrapper's default bonus (eq. (1)); a ``module:Class`` or Gymnasium id is checked as it is built.

    Example:
        >>> env_factory("r2wrap.testing.envs:TaggedEnv")().unwrapped.__class__.__name__
        'TaggedEnv'
        >>> env_factory("NoSuchEnv-v9")
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: `target` 'NoSuchEnv-v9' is neither an r2wrap task, ...Gymnasium id
        >>> env_factory("metaworld/reech-v3")
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: `target` 'metaworld/reech-v3' is ...; did you mean 'metaworld/reach-v3'?

    Raises:
        InvalidParameterError: ``target`` names nothing that can be built (with the closest name).
    """
    if ":" in target and target not in gym.registry:
        return _from_entry_point(target)
    try:
        tasks = importlib.import_module("r2wrap.tasks")
        task = tasks.resolve_task(target)
    except (ImportError, InvalidParameterError, AttributeError):
        task = None
    if task is not None:
        from r2wrap.training.envs import import_suite_quietly

        import_suite_quietly(task)
        options = {} if gamma is None else {"gamma": gamma}
        return lambda: tasks.make_env(task, **options)  # type: ignore[no-any-return]
    if target in gym.registry:
        return lambda: gym.make(target)
    raise InvalidParameterError(
        f"`target` {target!r} is neither an r2wrap task, a `module:Class` entry point, nor a registered Gymnasium id"
        + _closest_name(target)
    )


def _closest_name(target: str) -> str:
    """``"; did you mean 'x'?"`` for the r2wrap task or Gymnasium id closest to ``target``, or ``""``."""
    from r2wrap.baselines.registry import closest

    try:
        names: list[str] = list(importlib.import_module("r2wrap.tasks").TASKS)
    except ImportError:
        names = []
    match = closest(target, [*names, *gym.registry])
    return f"; did you mean {match!r}?" if match else ""


def _quiet_expert(policy: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """The expert, without Meta-World's scripted policies' "Constant(s) may be too high" warning: those
    policies clip their own gains by design, so the warning is nothing the user can act on."""

    def act(obs: Any) -> Any:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Constant", category=UserWarning)
            return policy(obs)

    return act


def run(args: argparse.Namespace) -> int:
    """Check the env and print the report; 1 when it has errors (or warnings with ``--strict``)."""
    from r2wrap.testing.checker import check_env

    factory = env_factory(args.target, gamma=args.gamma)
    policy = None
    if args.expert:
        tasks = importlib.import_module("r2wrap.tasks")
        policy = _quiet_expert(tasks.for_task(args.target, seed=args.seed))
    report = check_env(
        factory,
        seed=args.seed,
        n_episodes=args.episodes,
        success_key=args.success_key,
        max_steps=args.max_steps,
        policy=policy,
    )
    print(report)
    failed = not report.ok or (args.strict and report.warnings)
    return 1 if failed else 0


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``check`` sub-command."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "check",
        help="check that an env is ready for R² (success signal, termination, time limits, spaces, seeding)",
        description="Run r2wrap.testing.check_env on an env and print what to change. Exit status 1 on errors.",
    )
    parser.add_argument(
        "target",
        metavar="TASK_OR_ENTRY_POINT",
        help="an r2wrap task (metaworld/reach-v3), a `module:Class` (built without arguments) or a Gymnasium id",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the resets and random actions (default 0)")
    parser.add_argument(
        "--gamma",
        type=float,
        default=0.95,
        help="the learner's discount, for an r2wrap task's bonus (eq. (1)); default 0.95, r2wrap train's",
    )
    parser.add_argument("--episodes", type=int, default=5, help="episodes of random actions (default 5)")
    parser.add_argument("--max-steps", type=int, default=1000, help="longest episode checked (default 1000)")
    add_success_key(parser)
    parser.add_argument(
        "--expert",
        action="store_true",
        help="act with the task's scripted expert (r2wrap.tasks.for_task) instead of random actions, so that "
        "successes happen and the success rules are checked",
    )
    parser.add_argument("--strict", action="store_true", help="exit 1 on warnings too")
    parser.set_defaults(func=run)
    return parser
