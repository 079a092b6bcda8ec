"""Every option of a training run, with its default, from YAML and the command line."""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from r2wrap._deps import require
from r2wrap._validate import check_flag, check_int
from r2wrap.errors import InvalidParameterError

__all__ = ["EVAL_SEED_OFFSET", "TrainConfig", "load_yaml", "parse_assignment"]

#: Eval envs are seeded ``seed + EVAL_SEED_OFFSET`` unless ``eval_seed`` says otherwise, so the
#: evaluation goals never coincide with the training env's.
EVAL_SEED_OFFSET = 1_000_000


@dataclass
class TrainConfig:
    """One training run: the task, the method and its settings, how to evaluate and checkpoint.

    Note:
        ``recipe`` picks the defaults (:data:`r2wrap.baselines.registry.RECIPES`): ``"best"``, the
        best measured (goal-relative features on Meta-World for every method, a LayerNorm critic for
        ``r2``), or ``"paper"``, the authors' settings ([64, 64] nets, γ 0.95, batch 64, buffer 100k,
        τ 0.005, α auto, 1000 steps before learning, L = 5, b at the bound of eq. (1), raw
        observations, no LayerNorm; learning rate 1e-3 in both). What a recipe changes is written into
        ``hyper`` and ``env_options`` when the config is made, under the values given there, so a run's
        ``config.yaml`` states every setting its recipe chose. ``hyper`` holds overrides of
        :func:`r2wrap.baselines.defaults`, including the recipe settings every method takes alike
        (``demo_fraction``, ``critic_layer_norm``, ``n_critics``, ``gradient_steps``,
        ``learning_rate``, ``cql_weight``); the resolved settings are written to the run folder's ``config.yaml``.
        Names are checked here, before any run folder exists: the method (case-insensitive), the
        ``hyper`` keys (each with the closest valid one), and that a method that needs
        demonstrations has ``demos`` (naming the task's shipped dataset).
        Evaluation is deterministic (the policy's mean action) on a separate env seeded
        ``eval_seed`` (default ``seed + 1_000_000``) and rebuilt for every evaluation, so every
        evaluation sees the same ``eval_episodes`` goals and costs the training run no RNG
        draw. Checkpoints are taken at the first episode boundary at or after every
        ``checkpoint_every`` steps.

    Example:
        >>> cfg = TrainConfig("metaworld/reach-v3", method="r2", steps=1000)
        >>> cfg.eval_episodes, cfg.resolved_eval_seed, cfg.env_options, cfg.hyper
        (50, 1000000, {'relative_features': True}, {})
        >>> paper = TrainConfig("metaworld/reach-v3", method="R2", recipe="paper")
        >>> paper.method, paper.env_options, paper.hyper
        ('r2', {}, {'critic_layer_norm': False})
        >>> TrainConfig.from_dict({"task": "metaworld/reach-v3", "stpes": 10})
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: unknown option(s) ['stpes'] (did you mean 'steps'?); valid: task, ...
        >>> TrainConfig("metaworld/reach-v3", eval_episodes=0)
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: `eval_episodes` should be an integer >= 1. Received 0

    Raises:
        InvalidParameterError: an unknown option, or a value of the wrong type or range.
    """

    task: str
    """A name of :data:`r2wrap.tasks.TASKS`, a Gymnasium id, or a ``module:Class`` entry point."""
    method: str = "r2"
    """One of :data:`r2wrap.baselines.METHODS` (any case)."""
    recipe: str = "best"
    """Whose defaults: ``"best"`` (the best measured) or ``"paper"`` (the authors' settings)."""
    demos: str | None = None
    """A dataset id for :func:`r2wrap.datasets.load` (None: no demonstrations)."""
    demo_episodes: int | None = None
    """Use only the first this many episodes of ``demos`` (None: all): fewer demos make a harder task."""
    steps: int = 20_000
    """Environment steps to train for (BC updates for ``bconly``)."""
    seed: int = 0
    """Seeds the learner, the training env and (offset) the eval env."""
    eval_every: int = 2_500
    """Evaluate every this many steps (and at step 0 and at the end)."""
    eval_episodes: int = 50
    """Episodes per evaluation; with fewer than 50, .90 and .95 cannot be told apart."""
    eval_seed: int | None = None
    """Seed of the eval env (None: ``seed + 1_000_000``)."""
    checkpoint_every: int = 5_000
    """Checkpoint every this many steps (0: only at the end)."""
    run_dir: str | None = None
    """The run folder (None: ``runs/<task>/<method>-seed<seed>-<time>``)."""
    hyper: dict[str, Any] = field(default_factory=dict)
    """Overrides of the method's defaults (SB3 SAC kwargs and the method's weights)."""
    env_options: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments for :func:`r2wrap.tasks.make_env` (or the user's env)."""
    progress: bool = True
    """Show a progress bar."""
    threads: int = 1
    """Torch CPU threads (small nets run fastest on one; 0: torch's default)."""

    def __post_init__(self) -> None:
        from r2wrap.baselines.registry import recipe_env_options, resolve_method

        if isinstance(self.method, str):
            self.method = resolve_method(self.method)
        self.validate()
        # the recipe's settings, under the ones given (a config read back from config.yaml has them already)
        self.hyper = {**_recipe_hyper(self.method, self.recipe), **self.hyper}
        self.env_options = {**recipe_env_options(self.task, self.recipe), **self.env_options}

    # ------------------------------------------------------------------ validation
    def validate(self) -> None:
        """Check types and ranges of every field (the registry checks names, at run time)."""
        if not isinstance(self.task, str) or not self.task:
            raise InvalidParameterError(f"`task` should be a non-empty string. Received {self.task!r}")
        if not isinstance(self.method, str):
            raise InvalidParameterError(f"`method` should be a string. Received {self.method!r}")
        if self.demos is not None and (not isinstance(self.demos, str) or not self.demos):
            raise InvalidParameterError(f"`demos` should be a dataset id or None. Received {self.demos!r}")
        if self.demo_episodes is not None:
            check_int("demo_episodes", self.demo_episodes, 1)
        check_int("steps", self.steps, 1)
        check_int("seed", self.seed, 0)
        check_int("eval_every", self.eval_every, 1)
        check_int("eval_episodes", self.eval_episodes, 1)
        check_int("checkpoint_every", self.checkpoint_every, 0)
        check_int("threads", self.threads, 0)
        if self.eval_seed is not None:
            check_int("eval_seed", self.eval_seed, 0)
        if self.run_dir is not None and not isinstance(self.run_dir, str | Path):
            raise InvalidParameterError(f"`run_dir` should be a path. Received {self.run_dir!r}")
        for name in ("hyper", "env_options"):
            value = getattr(self, name)
            if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
                raise InvalidParameterError(f"`{name}` should be a mapping of names to values. Received {value!r}")
        check_flag("progress", self.progress, yaml=True)
        self._validate_names()

    def _validate_names(self) -> None:
        """The method, recipe and ``hyper`` keys by name, and demonstrations for the methods that need them."""
        from r2wrap.baselines import registry

        registry.resolve_method(self.method)
        registry.check_hyper(self.method.lower(), dict(self.hyper), self.recipe)  # and the recipe's name
        if self.demos is None and self.method.lower() in registry.NEEDS_DEMOS:
            raise InvalidParameterError(
                f"method {self.method!r} needs demonstrations: set `demos` (--demos) to a dataset id, "
                f"{_dataset_hint(self.task)}"
            )

    @property
    def resolved_eval_seed(self) -> int:
        """The eval env's seed."""
        return self.seed + EVAL_SEED_OFFSET if self.eval_seed is None else self.eval_seed

    # ------------------------------------------------------------------ (de)serialization
    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The option names, in order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> TrainConfig:
        """Build a config from a mapping (a YAML file's contents), refusing unknown keys."""
        if not isinstance(values, Mapping):
            raise InvalidParameterError(f"a config should be a mapping of options. Received {type(values).__name__}")
        unknown = sorted(set(values) - set(cls.field_names()))
        if unknown:
            from r2wrap.baselines.registry import closest

            hints = [m for m in (closest(k, cls.field_names()) for k in unknown) if m]
            hint = f" (did you mean {', '.join(repr(h) for h in hints)}?)" if hints else ""
            raise InvalidParameterError(f"unknown option(s) {unknown}{hint}; valid: {', '.join(cls.field_names())}")
        if "task" not in values:
            raise InvalidParameterError("the config names no `task`")
        vals = copy.deepcopy(dict(values))
        for name in ("hyper", "env_options"):
            if vals.get(name) is None:
                vals[name] = {}
        return cls(**vals)

    def to_dict(self) -> dict[str, Any]:
        """The config as plain values (what ``config.yaml`` holds)."""
        out = dataclasses.asdict(self)
        if out["run_dir"] is not None:
            out["run_dir"] = str(out["run_dir"])
        return out

    def replace(self, **changes: Any) -> TrainConfig:
        """A copy with some options changed (validated)."""
        return TrainConfig.from_dict({**self.to_dict(), **changes})


def _recipe_hyper(method: str, recipe: str) -> dict[str, Any]:
    """The settings in which ``recipe``'s defaults differ from :func:`r2wrap.baselines.defaults`'s."""
    from r2wrap.baselines.registry import defaults

    base, own = defaults(method), defaults(method, recipe)
    return {k: v for k, v in own.items() if base.get(k) != v}


def _dataset_hint(task: str) -> str:
    """The task's shipped expert dataset to pass as ``--demos``, or where to get one."""
    try:
        from r2wrap.datasets.ids import SHIPPED, dataset_id

        shipped = dataset_id(task)
    except (ImportError, InvalidParameterError):
        shipped = None
    else:
        if shipped not in SHIPPED:
            return f"e.g. `--demos {shipped}` after `r2wrap datasets build {task}`"
    if shipped is not None:
        return f"e.g. the task's shipped expert dataset: `--demos {shipped}`"
    return "from `r2wrap datasets list` (or build one with `r2wrap datasets build TASK`)"


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML config file into a dict (an empty file gives ``{}``).

    Raises:
        InvalidParameterError: the file is missing, unreadable, not YAML or not a mapping.
    """
    yaml = require("yaml")
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise InvalidParameterError(f"cannot read config file {str(p)!r}: {exc.strerror or exc}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InvalidParameterError(f"config file {str(p)!r} is not valid YAML: {first}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise InvalidParameterError(
            f"config file {str(p)!r} should hold a mapping of options. Received {type(data).__name__}"
        )
    return data


def parse_assignment(text: str) -> tuple[str, Any]:
    """Split ``KEY=VALUE`` and read VALUE as YAML (``1e-3``, ``[32, 32]``, ``true``, ``null``).

    Example:
        >>> parse_assignment("learning_rate=0.001"), parse_assignment("net_arch=[32, 32]")
        (('learning_rate', 0.001), ('net_arch', [32, 32]))
        >>> parse_assignment("hyper.mode=replace")
        ('hyper.mode', 'replace')

    Raises:
        InvalidParameterError: no ``=``, an empty key, or a value that is not YAML.
    """
    yaml = require("yaml")
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise InvalidParameterError(f"`--set` should be KEY=VALUE. Received {text!r}")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError:
        raise InvalidParameterError(f"`--set {key}`: the value {raw!r} is not valid YAML") from None
    # YAML 1.1 reads 1e-3 as a string; a number is what anyone means
    if isinstance(value, str):
        try:
            value = float(value) if any(c in value.lower() for c in ".e") else int(value)
        except ValueError:
            pass
    return key, value
