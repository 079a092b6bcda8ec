"""From a task string to a function ``seed -> env`` in R² form."""

from __future__ import annotations

import contextlib
import importlib
import io
import sys
from collections.abc import Callable, Iterator, Mapping
from typing import Any

import gymnasium as gym

from r2wrap.errors import InvalidParameterError, MissingSuccessSignalError
from r2wrap.wrapper import RewardRelabelWrapper

__all__ = ["check_env_trainable", "env_maker", "import_suite_quietly"]

#: The env option for the :class:`~r2wrap.RewardRelabelWrapper` r2wrap puts around a user's env (a
#: Gymnasium id or ``module:Class``), not for the env: the info key that holds success
#: (``r2wrap train --success-key KEY``). A dotted name, so it is never one of the env's own arguments.
SUCCESS_KEY = "wrapper.success_key"

EnvMaker = Callable[[int], gym.Env[Any, Any]]


class _SeedFirstReset(gym.Wrapper[Any, Any, Any, Any]):
    """Pass ``seed`` to the first ``reset()`` that gives none (a user's env, seeded the Gymnasium way)."""

    def __init__(self, env: gym.Env[Any, Any], seed: int) -> None:
        super().__init__(env)
        self._seed: int | None = seed

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        if seed is None:
            seed, self._seed = self._seed, None
        else:
            self._seed = None
        return self.env.reset(seed=seed, options=options)

    def forget_seed(self) -> None:
        """Drop the pending seed (a resumed run restores the generators instead)."""
        self._seed = None


#: The third-party module each task suite imports, for :func:`import_suite_quietly`.
_SUITE_MODULES = {"robotics": "gymnasium_robotics"}


@contextlib.contextmanager
def _without_release_notice(package: str) -> Iterator[None]:
    """Drop the Farama release notice ``package`` prints to stderr when imported, keep all else.

    Gymnasium-Robotics 1.2.1-1.4.2 print a paragraph about the Adroit tasks' rewards at import
    (``farama_notifications``); r2wrap runs none of those tasks, so it is nothing the user can act on.
    """
    try:
        from farama_notifications import notifications
    except ImportError:
        notices: list[str] = []
    else:
        notices = [str(text) for text in dict(notifications.get(package, {})).values()]
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            yield
    finally:
        text = captured.getvalue()
        for notice in set(notices):
            text = text.replace(notice + "\n", "")
        sys.stderr.write(text)


def import_suite_quietly(task: str) -> None:
    """Import the third-party package ``task``'s suite needs, without its import-time release notice.

    Example:
        >>> import_suite_quietly("metaworld/reach-v3")  # nothing to import for it here
    """
    module = _SUITE_MODULES.get(task.split("/", 1)[0]) if "/" in task else None
    if module is None or module in sys.modules:
        return
    with _without_release_notice(module), contextlib.suppress(ImportError):  # the suite says how to install
        importlib.import_module(module)


def _has_relabel_wrapper(env: gym.Env[Any, Any]) -> bool:
    layer: Any = env
    while isinstance(layer, gym.Wrapper):
        if isinstance(layer, RewardRelabelWrapper):
            return True
        layer = layer.env
    return False


def _user_env(make: Callable[[], Any], seed: int, report: Mapping[str, Any]) -> gym.Env[Any, Any]:
    env = make()
    if not isinstance(env, gym.Env):
        raise InvalidParameterError(f"the task should build a gymnasium.Env. Received {type(env).__name__}")
    if not _has_relabel_wrapper(env):
        env = RewardRelabelWrapper(env, **report)
    env.action_space.seed(seed)
    return _SeedFirstReset(env, seed)


def env_maker(task: str, options: Mapping[str, Any] | None = None, report: Mapping[str, Any] | None = None) -> EnvMaker:
    """A function ``seed -> env`` for ``task``.

    Note:
        ``task`` is a name of :data:`r2wrap.tasks.TASKS` (built by :func:`r2wrap.tasks.make_env`,
        seeded through ``make(seed=)``), a registered Gymnasium id, or a ``module:Class`` entry point
        (a user's own env). A user's env is wrapped in :class:`r2wrap.RewardRelabelWrapper` (unless it
        already is) and seeded at its first reset; it must end its episodes itself (a time limit).
        Its option ``wrapper.success_key`` (``r2wrap train --success-key KEY``) goes to that wrapper's
        ``success_key``: the info key that holds success, for an env that reports it under another name.
        Nothing is built until the function is called, but the name is checked now. ``report``
        (``gamma``, ``horizon``: the learner's) configures the wrapper's ``info["r2"]`` report of a
        task of :data:`r2wrap.tasks.TASKS` unless ``options`` sets them; the learner-side buffer
        owns the real bonus either way.

    Example:
        >>> make = env_maker("r2wrap.testing.envs:TaggedEnv", {"success_at": 2}, {"gamma": 0.95})
        >>> env = make(0); _ = env.reset(); _, reward, terminated, *_ = env.step(env.action_space.sample())
        >>> _, reward, terminated, *_ = env.step(env.action_space.sample()); reward, terminated
        (100.0, True)
        >>> env_maker("metaworld/reech-v3")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: unknown task 'metaworld/reech-v3'; closest: metaworld/reach-v3, ...

    Raises:
        InvalidParameterError: an unknown task (close matches and every valid name are listed), or an
            entry point that cannot be imported.
    """
    opts = dict(options or {})
    report = {k: v for k, v in (report or {}).items() if v is not None}
    import_suite_quietly(task)
    success_key = opts.pop(SUCCESS_KEY, None)
    if success_key is not None:
        if not isinstance(success_key, str) or not success_key:
            raise InvalidParameterError(f"`success_key` should be an info key (a string). Received {success_key!r}")
        report["success_key"] = success_key
    if ":" in task:
        try:
            creator = gym.envs.registration.load_env_creator(task)
        except (ImportError, AttributeError, ValueError) as exc:
            raise InvalidParameterError(f"cannot load the env entry point {task!r}: {exc}") from None
        return lambda seed: _user_env(lambda: creator(**opts), seed, report)
    from r2wrap import tasks

    name = task if "/" in task else f"metaworld/{task}"
    if name in tasks.TASKS:
        if "success_key" in report:
            raise InvalidParameterError(
                f"`success_key` {report['success_key']!r}: task {name!r} reports its own success "
                "(info['is_success']); drop --success-key"
            )
        # The wrapper's info["r2"] report uses the learner's gamma and horizon unless the user set them.
        opts = {**report, **opts}
        return lambda seed: tasks.make_env(name, seed=seed, **opts)
    if task in gym.registry:
        return lambda seed: _user_env(lambda: gym.make(task, **opts), seed, report)
    try:
        tasks.resolve_task(task)
    except InvalidParameterError as exc:
        raise InvalidParameterError(
            f"{exc}; or a registered Gymnasium id, or a `module:Class` entry point of your own env"
        ) from None
    raise AssertionError("unreachable")  # resolve_task accepted what TASKS lacks


def check_env_trainable(
    task: str, options: Mapping[str, Any] | None = None, report: Mapping[str, Any] | None = None
) -> None:
    """Refuse, before any run folder exists, a user's env that ``r2wrap train`` could not train on.

    Note:
        The tasks of :data:`r2wrap.tasks.TASKS` are known to be fit and are not built. A Gymnasium id
        or ``module:Class`` is built once, reset and stepped once with a random action: its action
        space must be a ``Box`` (every learner is SB3's SAC or a subclass), and its steps must report
        success, as :class:`~r2wrap.RewardRelabelWrapper` reads it (``info["success"]``,
        ``info["is_success"]`` or the ``success_key`` option).

    Example:
        >>> check_env_trainable("r2wrap.testing.envs:TaggedEnv")
        >>> check_env_trainable("Pendulum-v1")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        r2wrap.errors.MissingSuccessSignalError: task 'Pendulum-v1' reports no success: ... add `--success-key KEY` ...

    Raises:
        InvalidParameterError: an unknown task, or an action space that is not a ``Box``.
        MissingSuccessSignalError: no success signal in the first step's info.
    """
    from r2wrap import tasks

    name = task if "/" in task or ":" in task else f"metaworld/{task}"
    make = env_maker(task, options, report)
    if name in tasks.TASKS:
        return
    env = make(0)
    try:
        space = env.action_space
        if not isinstance(space, gym.spaces.Box):
            raise InvalidParameterError(
                f"task {task!r} has a {space} action space; r2wrap train's learners (SB3's SAC and its "
                "subclasses) need a continuous one (gymnasium.spaces.Box)"
            )
        env.reset()
        try:
            _, _, _, _, info = env.step(space.sample())
        except MissingSuccessSignalError as exc:
            given = (options or {}).get(SUCCESS_KEY)
            where = f" under `--success-key` {given!r}" if given else ""
            raise MissingSuccessSignalError(
                f"task {task!r} reports no success{where}: {_info_keys(str(exc))}add `--success-key KEY` naming "
                "the info key that holds success (in Python: RewardRelabelWrapper(env, success_key=... or "
                "success_fn=...); `r2wrap check` lists what else to change)"
            ) from None
        del info
    finally:
        env.close()


def _info_keys(message: str) -> str:
    """``"its info has keys [...]; "`` from the wrapper's message, or nothing."""
    start = message.find("its info has keys")
    if start < 0:
        return ""
    return message[start:].split(", none of", 1)[0] + "; "
