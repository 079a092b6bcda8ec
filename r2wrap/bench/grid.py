"""A grid of training runs from YAML: tasks × methods × seeds × swept settings, one run folder each.

The format (every key but ``tasks`` and ``methods`` is optional)::

    name: figure2                      # a label for the grid
    tasks: [metaworld/button-press-v3]  # or a mapping task -> its own settings (steps, demos, ...)
    methods: [r2]                       # or a mapping method (or row) -> its own settings
    seeds: [0, 1, 2]
    recipe: paper                       # whose defaults (r2wrap train's --recipe; default best)
    steps: 8000
    demos: auto                         # auto: the task's shipped expert dataset (none for sac); none; an id
    demo_episodes: 10                   # the first N demo episodes only
    eval_every: 1000
    eval_episodes: 50
    checkpoint_every: 1000
    set: {learning_rate: 1.0e-3}        # settings for every run, as `r2wrap train --set KEY=VALUE`
    sweep:                              # one mapping (a product) or a list of them (a union of products)
      - {horizon: [1, 2, 5, 10, 20], bonus_scale: 1}
      - {horizon: 5, bonus_scale: [0.25, 0.5, 1, 1.5]}

A list in ``sweep`` is the values to sweep (a list-valued setting such as ``net_arch`` is written as a
list of lists); a scalar fixes the setting for that product.

**Rows, folders and where a row runs.** An entry of ``methods`` that names a ``method`` is a row of
its own under the entry's name (a labelled recipe: ``r2-rel-ln: {method: r2, critic_layer_norm: true,
env.relative_features: true}``); its runs go to ``<row>-seed<seed>``. An entry of ``methods`` may also
give the ``tasks`` it runs on (some of the grid's) and its ``seeds``: a list, or a mapping task -> seeds
that says both (``seeds: {metaworld/reach-v3: [0, 1, 2], metaworld/sweep-into-v3: [0]}``). An entry of
``tasks`` may give its ``folder`` (the task's folder name, default the task id made file-safe) and its
``seeds``. A run of task T and method entry M has M's seeds, else T's, else the grid's.

**Which value wins.** A setting can be spelled several ways: a learner setting as ``learning_rate``,
``hyper.learning_rate`` or inside ``hyper: {learning_rate: ...}``; an env option as ``env.x``,
``env_options.x`` or inside ``env_options: {x: ...}``. Each layer is first read into one key space
(``steps``-like run options by name, ``hyper.<key>``, ``env_options.<key>``), so the spelling never
decides; a layer that gives one setting twice is refused. The layers then merge in this order, later
winning, one setting at a time: the top-level options, ``set``, the task's, the method's, and the
sweep's last, so a run trains with the values its folder name gives. A value that is a mapping
(``replay_buffer_kwargs``) is replaced whole, not merged key by key.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from r2wrap.errors import InvalidParameterError

__all__ = ["BONUS_SCALE", "GRID_KEYS", "Grid", "RunSpec", "expand_grid", "load_grid", "run_name"]

#: The top-level keys of a grid file.
GRID_KEYS: tuple[str, ...] = (
    "name",
    "tasks",
    "methods",
    "seeds",
    "recipe",
    "steps",
    "demos",
    "demo_episodes",
    "eval_every",
    "eval_episodes",
    "eval_seed",
    "checkpoint_every",
    "set",
    "sweep",
)
#: A bench-only setting: the bonus b as a multiple of the bound of eq. (1) for the run's R, L and γ.
BONUS_SCALE = "bonus_scale"
# The options a grid controls itself: one torch thread per job, no per-run progress bar, the folder.
_RESERVED = {
    "task": "list it under `tasks`",
    "method": "list it under `methods`",
    "seed": "list it under `seeds`",
    "run_dir": "the grid names each run folder",
    "progress": "the grid shows one progress display",
    "threads": "each job runs on one torch thread",
}
_OPTIONS: tuple[str, ...] = ("recipe", "steps", "demos", "demo_episodes", "eval_every", "eval_episodes")
_OPTIONS += ("eval_seed", "checkpoint_every")
# The keys of a `tasks` or `methods` entry that place its runs rather than set what they train with.
_OWN = {"tasks": ("folder", "seeds"), "methods": ("method", "seeds", "tasks")}


@dataclass(frozen=True)
class RunSpec:
    """One run of a grid: where it goes and the :class:`~r2wrap.training.TrainConfig` it trains.

    Note:
        ``name`` is the run folder's path relative to the grid's folder,
        ``<task folder>/<row>[-<setting><value>...]-seed<seed>``, naming only the swept settings (a
        learner setting by its bare name, ``learning_rate``, an env option as ``env.<key>``, however
        the sweep spells them). ``row`` is the method, or the name of a labelled recipe.
        ``config`` holds every option except ``run_dir`` (the driver adds it), so a grid moved to
        another folder names the same runs.
    """

    name: str
    task: str
    method: str
    seed: int
    settings: dict[str, Any]
    config: dict[str, Any]
    row: str = ""

    def __post_init__(self) -> None:
        if not self.row:
            object.__setattr__(self, "row", self.method)

    @property
    def steps(self) -> int:
        """The run's budget of environment steps."""
        return int(self.config["steps"])

    def train_config(self, out: str | Path) -> Any:
        """The run's :class:`~r2wrap.training.TrainConfig` with its folder under ``out``."""
        from r2wrap.training.config import TrainConfig

        return TrainConfig.from_dict({**self.config, "run_dir": str(Path(out) / self.name)})


@dataclass
class Grid:
    """The runs of a grid file, in the order they start: by seed, then task, method and sweep."""

    name: str
    runs: list[RunSpec]
    swept: list[str] = field(default_factory=list)
    """The swept settings, in the order they first appear (the columns of ``results.csv``)."""


def load_grid(path: str | Path) -> Grid:
    """Read and expand a grid file.

    Raises:
        InvalidParameterError: the file is missing or not YAML, or any key or value is invalid
            (the message names the key and what is valid).
    """
    from r2wrap.training.config import load_yaml

    data = load_yaml(path)
    return expand_grid(data, default_name=Path(path).stem)


def expand_grid(data: Mapping[str, Any], *, default_name: str = "grid") -> Grid:
    """Every run of a grid given as a mapping (a grid file's contents), each config checked.

    Example:
        >>> grid = expand_grid({"tasks": {"r2wrap.testing.envs:TaggedEnv": {"steps": 40}}, "methods": ["sac", "r2"],
        ...                     "seeds": [0, 1], "sweep": {"learning_rate": [1e-3, 3e-4]}})
        >>> len(grid.runs), grid.runs[0].steps
        (8, 40)
        >>> [r.name.split("/")[1] for r in grid.runs[:3]]
        ['sac-learning_rate0.001-seed0', 'sac-learning_rate0.0003-seed0', 'r2-learning_rate0.001-seed0']
        >>> expand_grid({"tasks": ["x:Y"], "methods": ["r2"], "seedz": [0]})
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: grid: unknown key(s) ['seedz']; valid: name, tasks, methods, seeds, ...

    Raises:
        InvalidParameterError: an unknown key, a bad value, an unknown method or setting, a method that
            needs demos without any, or two different runs that would share a folder.
    """
    if not isinstance(data, Mapping):
        raise InvalidParameterError(f"a grid should be a mapping of keys. Received {type(data).__name__}")
    unknown = sorted(set(data) - set(GRID_KEYS))
    if unknown:
        raise InvalidParameterError(f"grid: unknown key(s) {unknown}; valid: {', '.join(GRID_KEYS)}")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise InvalidParameterError(f"grid: `name` should be a non-empty string. Received {name!r}")
    task_entries = _named_mapping("tasks", data.get("tasks"))
    method_entries = _named_mapping("methods", data.get("methods"))
    tasks = {t: _canonical(f"tasks.{t}", s) for t, (_, s) in task_entries.items()}
    methods = {m: _canonical(f"methods.{m}", s) for m, (_, s) in method_entries.items()}
    seeds = _seeds("seeds", data.get("seeds", [0]))
    folders = {t: _folder(t, own.get("folder")) for t, (own, _) in task_entries.items()}
    method_of = {m: _method_of(m, own.get("method")) for m, (own, _) in method_entries.items()}
    seeds_of: dict[tuple[str, str], list[int]] = {}
    for m, (mo, _) in method_entries.items():
        placed = _placement(m, mo, tasks)
        for t, (to, _) in task_entries.items():
            if t in placed:
                own = placed[t]
                seeds_of[(t, m)] = own if own is not None else _seeds(f"tasks.{t}.seeds", to.get("seeds", seeds))
    every_seed = sorted({s for pair in seeds_of.values() for s in pair})
    base: dict[str, Any] = {k: data[k] for k in _OPTIONS if k in data}
    base.update(_canonical("set", _settings("set", data.get("set"))))
    sweeps = _sweeps(data.get("sweep"))
    combos = [_canonical(where, values) for where, values in _combinations(sweeps)]
    swept: list[str] = []
    for values in combos:
        swept += [_display(k) for k in values if _display(k) not in swept]

    from r2wrap.baselines import METHODS

    bad = [m for m in method_of.values() if m not in METHODS]
    if bad:
        raise InvalidParameterError(f"grid: unknown method(s) {bad} under `methods`; valid: {', '.join(METHODS)}")
    runs: dict[str, RunSpec] = {}
    # seed-major: every setting's first seed finishes before any second seed starts, so a grid
    # stopped half-way already covers all of it
    for seed in every_seed:
        for task, task_set in tasks.items():
            for label, method_set in methods.items():
                if seed not in seeds_of.get((task, label), ()):
                    continue
                for values in combos:
                    fixed = {**base, **task_set, **method_set}
                    spec = _spec(task, method_of[label], seed, fixed, values, swept, label, folders[task])
                    old = runs.get(spec.name)
                    if old is not None and old.config != spec.config:
                        raise InvalidParameterError(
                            f"grid: two different runs would share the folder {spec.name!r}: "
                            f"{old.settings} and {spec.settings}"
                        )
                    runs.setdefault(spec.name, spec)
    return Grid(name, list(runs.values()), swept)


def run_name(task: str, method: str, seed: int, settings: Mapping[str, Any], folder: str | None = None) -> str:
    """The run folder of one run, relative to the grid's folder (``method``: the method, or a row's name).

    Example:
        >>> run_name("metaworld/button-press-v3", "r2", 0, {"horizon": 5, "bonus_scale": 0.25})
        'metaworld-button-press-v3/r2-horizon5-bonus_scale0.25-seed0'
        >>> run_name("metaworld/reach-v3", "sac", 2, {"net_arch": [256, 256]})
        'metaworld-reach-v3/sac-net_arch256x256-seed2'
        >>> run_name("metaworld/reach-v3", "r2-rel-ln", 0, {}, folder="reach-v3")
        'reach-v3/r2-rel-ln-seed0'
    """
    parts = [method, *(f"{_safe(k)}{_slug(v)}" for k, v in settings.items()), f"seed{seed}"]
    return f"{folder or _safe(task)}/{'-'.join(parts)}"


# ---------------------------------------------------------------------------------------------- parsing
def _named_mapping(key: str, value: Any) -> dict[str, tuple[dict[str, Any], dict[str, Any]]]:
    """``[a, b]`` or ``{a: {settings}, b: null}`` as ``{a: (own, settings), b: ({}, {})}``, where ``own`` holds
    the entry's keys that place its runs (:data:`_OWN`: ``folder``, ``method``, ``seeds``, ``tasks``)."""
    if isinstance(value, str):
        value = [value]
    if isinstance(value, Sequence) and not isinstance(value, str):
        if not value or not all(isinstance(v, str) and v for v in value) or len(set(value)) != len(value):
            raise InvalidParameterError(
                f"grid: `{key}` should be a non-empty list of distinct names. Received {value!r}"
            )
        return {v: ({}, {}) for v in value}
    if isinstance(value, Mapping) and value:
        out = {}
        for name, settings in value.items():
            if not isinstance(name, str) or not name:
                raise InvalidParameterError(f"grid: `{key}` should be keyed by names. Received {name!r}")
            rest = dict(settings) if isinstance(settings, Mapping) else settings
            own = {k: rest.pop(k) for k in _OWN[key] if isinstance(rest, dict) and k in rest}
            out[name] = (own, _settings(f"{key}.{name}", rest))
        return out
    raise InvalidParameterError(
        f"grid: `{key}` should be a non-empty list of names, or a mapping of names to their settings. "
        f"Received {value!r}"
    )


def _seeds(where: str, value: Any) -> list[int]:
    if isinstance(value, int) and not isinstance(value, bool):
        value = [value]
    ok = isinstance(value, list) and value and all(isinstance(s, int) and not isinstance(s, bool) for s in value)
    if not ok or min(value) < 0 or len(set(value)) != len(value):
        raise InvalidParameterError(f"grid: `{where}` should be a list of distinct integers >= 0. Received {value!r}")
    return list(value)


def _folder(task: str, value: Any) -> str:
    """A task entry's ``folder`` (default: the task id made file-safe), one path part."""
    if value is None:
        return _safe(task)
    if not isinstance(value, str) or not value or _safe(value) != value:
        raise InvalidParameterError(
            f"grid: `tasks.{task}.folder` should be a folder name of letters, digits, `_`, `.` and `-`. "
            f"Received {value!r}"
        )
    return value


def _method_of(label: str, value: Any) -> str:
    """The method of a ``methods`` entry: its ``method``, else the entry's name (then a method's name)."""
    if value is None:
        return label
    if not isinstance(value, str) or not value:
        raise InvalidParameterError(f"grid: `methods.{label}.method` should be a method's name. Received {value!r}")
    if _safe(label) != label or label.startswith("."):
        raise InvalidParameterError(
            f"grid: the row name `{label}` should be letters, digits, `_`, `.` and `-` (it names run folders)"
        )
    return value


def _placement(label: str, own: Mapping[str, Any], tasks: Mapping[str, Any]) -> dict[str, list[int] | None]:
    """Where a ``methods`` entry runs: task -> its seeds (None: the task's or the grid's).

    Note:
        ``tasks`` restricts the entry to some of the grid's tasks; ``seeds`` is a list for all of
        them, or a mapping task -> seeds that says both where and on which seeds.

    Example:
        >>> _placement("r2-rel", {"seeds": {"a": [0, 1], "b": [0]}}, {"a": {}, "b": {}, "c": {}})
        {'a': [0, 1], 'b': [0]}
        >>> _placement("r2-rel", {"tasks": ["b"]}, {"a": {}, "b": {}})
        {'b': None}
    """
    where = f"methods.{label}"
    value, names = own.get("seeds"), own.get("tasks")
    if isinstance(value, Mapping):
        if names is not None:
            raise InvalidParameterError(f"grid: `{where}` gives `tasks` and `seeds` by task: keep one")
        _known_tasks(f"{where}.seeds", list(value), tasks)
        return {t: _seeds(f"{where}.seeds.{t}", v) for t, v in value.items()}
    if names is None:
        names = list(tasks)
    names = [names] if isinstance(names, str) else names
    if not isinstance(names, list) or not names or not all(isinstance(t, str) for t in names):
        raise InvalidParameterError(f"grid: `{where}.tasks` should be a list of task names. Received {names!r}")
    _known_tasks(f"{where}.tasks", names, tasks)
    chosen = None if value is None else _seeds(f"{where}.seeds", value)
    return {t: chosen for t in names}


def _known_tasks(where: str, names: Sequence[Any], tasks: Mapping[str, Any]) -> None:
    unknown = [t for t in names if t not in tasks]
    if unknown:
        raise InvalidParameterError(
            f"grid: `{where}` names {unknown}, not among the grid's `tasks`: {', '.join(tasks)}"
        )


def _settings(where: str, value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping) or not all(isinstance(k, str) and k for k in value):
        raise InvalidParameterError(f"grid: `{where}` should be a mapping of settings. Received {value!r}")
    for key in value:
        if key in _RESERVED:
            raise InvalidParameterError(f"grid: `{where}` cannot set `{key}`: {_RESERVED[key]}")
    return copy.deepcopy(dict(value))


def _sweeps(value: Any) -> list[dict[str, list[Any]]]:
    if value is None:
        return [{}]
    subs = [value] if isinstance(value, Mapping) else value
    if not isinstance(subs, list) or not subs:
        raise InvalidParameterError(
            f"grid: `sweep` should be a mapping of settings to lists of values, or a list of such mappings. "
            f"Received {value!r}"
        )
    out = []
    for i, sub in enumerate(subs):
        where = "sweep" if isinstance(value, Mapping) else f"sweep[{i}]"
        settings = _settings(where, sub)
        product = {}
        for key, values in settings.items():
            vals = values if isinstance(values, list) else [values]
            if not vals:
                raise InvalidParameterError(f"grid: `{where}.{key}` should list at least one value. Received []")
            product[key] = vals
        out.append(product)
    return out


def _combinations(sweeps: list[dict[str, list[Any]]]) -> list[tuple[str, dict[str, Any]]]:
    out = []
    for i, sub in enumerate(sweeps):
        keys = list(sub)
        where = f"sweep[{i}]" if len(sweeps) > 1 else "sweep"
        for combo in itertools.product(*(sub[k] for k in keys)):
            out.append((where, dict(zip(keys, combo, strict=True))))
    return out


def _fields() -> set[str]:
    from r2wrap.training.config import TrainConfig

    return set(TrainConfig.field_names()) - {"hyper", "env_options", "task"}


def _canonical(where: str, layer: Mapping[str, Any]) -> dict[str, Any]:
    """One layer's settings in one key space: run options by name, ``hyper.<key>``, ``env_options.<key>``.

    Example:
        >>> _canonical("set", {"learning_rate": 1e-3, "env.x": 1, "hyper": {"tau": 0.01}, "steps": 9})
        {'hyper.learning_rate': 0.001, 'env_options.x': 1, 'hyper.tau': 0.01, 'steps': 9}
        >>> _canonical("set", {"learning_rate": 1e-3, "hyper.learning_rate": 0.01})
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: grid: `set` gives hyper.learning_rate twice, as `learning_rate` ...
    """
    fields = _fields()
    out: dict[str, Any] = {}
    spelled: dict[str, str] = {}
    for key, value in layer.items():
        if key in ("hyper", "env_options"):
            if not isinstance(value, Mapping):
                raise InvalidParameterError(f"grid: `{key}` should be a mapping. Received {value!r} ({where})")
            items = [(f"{key}.{k}", f"{key}: {{{k}}}", v) for k, v in value.items()]
        elif key.startswith("hyper."):
            items = [(key, key, value)]
        elif key.startswith(("env_options.", "env.")):
            items = [(f"env_options.{key.partition('.')[2]}", key, value)]
        elif key in fields or key == BONUS_SCALE:
            items = [(key, key, value)]
        else:
            items = [(f"hyper.{key}", key, value)]
        for canon, spelling, v in items:
            if canon in out:
                raise InvalidParameterError(
                    f"grid: `{where}` gives {canon} twice, as `{spelled[canon]}` and as `{spelling}`: keep one"
                )
            out[canon], spelled[canon] = v, spelling
    return out


def _display(canon: str) -> str:
    """A setting's name in run names and ``results.csv``: ``learning_rate``, ``env.x``, ``steps``.

    Example:
        >>> _display("hyper.learning_rate"), _display("env_options.max_episode_steps"), _display("bonus_scale")
        ('learning_rate', 'env.max_episode_steps', 'bonus_scale')
    """
    group, _, key = canon.partition(".")
    if group == "hyper" and key and key not in _fields() and key != BONUS_SCALE:
        return key
    if group == "env_options" and key:
        return f"env.{key}"
    return canon


# ---------------------------------------------------------------------------------------------- one run
def _spec(
    task: str,
    method: str,
    seed: int,
    fixed: dict[str, Any],
    swept: dict[str, Any],
    order: list[str],
    row: str,
    folder: str,
) -> RunSpec:
    """One run: ``fixed`` (the merged layers) and then ``swept``, both already in one key space."""
    from r2wrap.training.config import TrainConfig

    merged = {**fixed, **swept}  # the sweep last: the name's values are the values trained with
    named = {_display(k): v for k, v in swept.items()}
    settings = {k: named[k] for k in order if k in named}
    where = f"run {task} {row} seed {seed}" + (f" {settings}" if settings else "")
    values: dict[str, Any] = {"task": task, "method": method, "seed": seed, "hyper": {}, "env_options": {}}
    scale = merged.pop(BONUS_SCALE, None)
    for key, value in merged.items():
        group, _, name = key.partition(".")
        if group in ("hyper", "env_options") and name:
            values[group][name] = value
        else:
            values[key] = value
    values["demos"] = _demos(values.get("demos", "auto"), task, method, where)
    if scale is not None:
        values["hyper"]["bonus"] = _scaled_bonus(scale, method, values["hyper"], where)
    _check_hyper(method, values["hyper"], where)
    values["progress"], values["threads"] = False, 1
    try:
        cfg = TrainConfig.from_dict(values)
    except InvalidParameterError as exc:
        raise InvalidParameterError(f"grid: {exc} ({where})") from None
    config = cfg.to_dict()
    config.pop("run_dir")
    return RunSpec(run_name(task, row, seed, settings, folder), task, method, seed, settings, config, row)


def _demos(value: Any, task: str, method: str, where: str) -> str | None:
    from r2wrap.baselines.registry import NEEDS_DEMOS

    if value in (None, "none"):
        demos = None
    elif value == "auto":
        demos = None if method == "sac" else _task_dataset(task)
    elif isinstance(value, str) and value:
        demos = value
    else:
        raise InvalidParameterError(f"grid: `demos` should be auto, none or a dataset id. Received {value!r} ({where})")
    if demos is None and method in NEEDS_DEMOS:
        raise InvalidParameterError(
            f"grid: method {method!r} needs demonstrations and task {task!r} has none: "
            f"set `demos` to a dataset id ({where})"
        )
    return demos


def _task_dataset(task: str) -> str | None:
    from r2wrap.datasets.ids import dataset_id

    try:
        return dataset_id(task)
    except InvalidParameterError:  # not a Meta-World task: no shipped dataset
        return None


def _scaled_bonus(scale: Any, method: str, hyper: dict[str, Any], where: str) -> float:
    """``bonus_scale × max_bonus(R, L, γ)`` with the run's own R, L and γ."""
    from r2wrap.baselines import defaults
    from r2wrap.bound import max_bonus

    resolved = {**defaults(method), **hyper}
    if "horizon" not in resolved:
        raise InvalidParameterError(f"grid: `{BONUS_SCALE}` needs an R² method (r2, stir2); {where}")
    if isinstance(scale, bool) or not isinstance(scale, int | float) or not math.isfinite(scale) or scale < 0:
        raise InvalidParameterError(f"grid: `{BONUS_SCALE}` should be a finite number >= 0. Received {scale!r}")
    if "bonus" in hyper and hyper["bonus"] is not None:
        raise InvalidParameterError(f"grid: set `bonus` or `{BONUS_SCALE}`, not both ({where})")
    bound = max_bonus(resolved["success_reward"], resolved["horizon"], resolved["gamma"])
    if scale > 1 and not _allows_above_bound(resolved):
        raise InvalidParameterError(
            f"grid: `{BONUS_SCALE}` {scale} puts b above the bound of eq. (1) ({bound:.4f}); "
            f"also set allow_above_bound: true ({where})"
        )
    return round(float(scale) * bound, 6)


def _allows_above_bound(hyper: Mapping[str, Any]) -> bool:
    if hyper.get("allow_above_bound"):
        return True
    rb = hyper.get("replay_buffer_kwargs") or {}
    return bool(isinstance(rb, Mapping) and (rb.get("schedule_kwargs") or {}).get("allow_above_bound"))


def _check_hyper(method: str, hyper: dict[str, Any], where: str) -> None:
    # the registry's own check, so an unknown setting fails here, before any run starts
    from r2wrap.baselines import registry

    try:
        registry._validate_hyper(method, copy.deepcopy(hyper))
    except InvalidParameterError as exc:
        raise InvalidParameterError(f"grid: {exc} ({where})") from None


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", str(text)).strip("-") or "x"


def _slug(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, int | str):
        return _safe(str(value))
    if isinstance(value, list) and all(isinstance(v, int | float | str) and not isinstance(v, bool) for v in value):
        return "x".join(_slug(v) for v in value)
    digest = hashlib.sha1(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()[:8]
    return f"h{digest}"
