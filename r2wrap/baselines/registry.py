"""The comparison learners by name: ``METHODS``, ``defaults(method)`` and ``build(method, env, ...)``.

This module imports no torch or SB3 until :func:`build` runs, so the CLI can list the methods and
their settings without them.
"""

from __future__ import annotations

import copy
import difflib
import warnings
from collections.abc import Iterable
from typing import Any

from r2wrap._validate import check_flag, check_fraction, check_int, check_number, check_optional_int, is_int
from r2wrap.errors import InvalidParameterError, SpaceMismatchError
from r2wrap.transitions import Transitions

__all__ = [
    "DEFAULT_RECIPE",
    "DICT_METHODS",
    "METHODS",
    "RECIPES",
    "build",
    "check_hyper",
    "closest",
    "defaults",
    "did_you_mean",
    "method_keys",
    "recipe_env_options",
    "resolve_method",
    "setting_names",
]

METHODS: tuple[str, ...] = ("sac", "demo", "fd", "bc", "sail", "r2", "stir2", "bconly", "rlpd", "ibrl")

#: The recipes :func:`defaults` knows. ``best``: the best of the Table 1 results (docs/results/table1.md, the
#: Table 1 grid's ``-rel`` and ``-rel-ln`` rows): goal-relative features on Meta-World for every method
#: (:func:`recipe_env_options`) and a LayerNorm critic for ``r2`` (``r2-rel`` .53 -> ``r2-rel-ln`` 1.00
#: on button-press, .58 -> .71 on sweep-into; ``rlpd`` has one in both recipes). ``paper``: the
#: authors' settings as the grid's rows without a suffix ran them (raw observations, no LayerNorm),
#: learning rate 1e-3 in both (the authors' 5e-3 scored 0 on reach, the ``r2-lr5e-3`` row).
RECIPES: tuple[str, ...] = ("best", "paper")
DEFAULT_RECIPE = "best"

# The authors' settings for the experiments of the paper's section 3, except the learning rate: 1e-3
# instead of their 5e-3, which scored 0 on reach (the Table 1 grid's ``r2-lr5e-3`` row).
_SAC: dict[str, Any] = {
    "learning_rate": 1e-3,
    "buffer_size": 100_000,
    "learning_starts": 1000,
    "batch_size": 64,
    "tau": 0.005,
    "gamma": 0.95,
    "train_freq": 1,
    "gradient_steps": 1,
    "ent_coef": "auto_0.2",
    "net_arch": [64, 64],
    "weight_decay": 1e-4,
}
# The training recipe every method takes alike, each its own setting (RLPD's pieces):
# the share of each batch drawn from the demonstrations, LayerNorm in the critic, the number of
# critics. `gradient_steps` (updates per env step) and `learning_rate` are in _SAC above.
# `her`: SB3's HerReplayBuffer (goal-conditioned envs with Dict observations only, DICT_METHODS).
# `cql_weight`: a conservative (CQL-style) term on the policy's actions in the critic loss (HookedSAC).
_RECIPE: dict[str, Any] = {
    "demo_fraction": 0.0,
    "critic_layer_norm": False,
    "n_critics": 2,
    "her": False,
    "cql_weight": 0.0,
}
# Methods whose own recipe differs. r2: RLPD's symmetric sampling (demos, when there are any, are
# half of every batch). bc/stir2/bconly: None keeps their own demo batch (``batch_size`` online +
# ``demo_batch_size`` demo rows); a number splits one batch of ``batch_size`` rows instead.
# rlpd: RLPD's recipe scaled to 2 CPU cores: its 10 critics (batched, about 1.4x the cost of two)
# with the min over 2 random target critics, UTD 20 -> 2 (r2wrap.baselines.rlpd.RLPD).
# ibrl: SAC-R² + the demo mix as r2, with IBRL's action selection (r2wrap.baselines.ibrl.IBRL).
_RECIPE_BY_METHOD: dict[str, dict[str, Any]] = {
    "r2": {"demo_fraction": 0.5},
    "ibrl": {"demo_fraction": 0.5},
    "bc": {"demo_fraction": None},
    "stir2": {"demo_fraction": None},
    "bconly": {"demo_fraction": None},
    "rlpd": {"demo_fraction": 0.5, "critic_layer_norm": True, "n_critics": 10, "gradient_steps": 2},
}
# success_store: how many transitions of the demo store online successes may take, each successful
# episode written there as it ends (0: off, as every run before it); the methods with a demo store
# (r2's demo mix, the BC learners' demo buffer), r2wrap.sb3.success_store.
SUCCESS_STORE_METHODS: frozenset[str] = frozenset({"r2", "bc", "stir2"})
# What the `best` recipe changes in a method's `paper` settings (RECIPES says what was measured).
# stir2 keeps no LayerNorm: it helped on the raw observation (reach .57 -> .85) but `stir2-rel` is 1.00
# on reach, press and close without it, and the two together were not measured.
_BEST_BY_METHOD: dict[str, dict[str, Any]] = {"r2": {"critic_layer_norm": True}}
# The env options of the `best` recipe, by task suite (the prefix of the task name).
_BEST_ENV_BY_SUITE: dict[str, dict[str, Any]] = {"metaworld": {"relative_features": True}}
# Methods that keep a demo buffer of their own and accept demo_fraction=None.
OWN_DEMO_BATCH: frozenset[str] = frozenset({"bc", "stir2", "bconly"})
_R2: dict[str, Any] = {
    "horizon": 5,
    "bonus": None,
    "success_reward": 100.0,
    "mode": "add",
    "adaptive": True,
    "decay": True,
}
#: R²'s own keys, for the builders that take them out of a method's options.
R2_KEYS: tuple[str, ...] = tuple(_R2)
_NSTEP: dict[str, Any] = {"n_steps": 5, "lambda_n": 1.0}
_BC: dict[str, Any] = {"lambda_bc": 2.0, "q_filter": False, "demo_batch_size": 64}
_SAIL: dict[str, Any] = {"sail_alpha": 0.9, "sail_clip": 1.0}

_METHOD_KEYS: dict[str, dict[str, Any]] = {
    "sac": {},
    "demo": {},
    "fd": _NSTEP,
    "bc": _BC,
    "sail": _SAIL,
    "r2": _R2,
    "stir2": {**_R2, **_NSTEP, **_BC, **_SAIL},
    "bconly": {"bc_updates": None, "demo_batch_size": 64},
    # r2_labels: RLPD's learner on R²'s labels (the r2 buffer and schedule, R²'s options) instead of the
    # env's rewards: what R² adds to the recipe a user would otherwise pick.
    "rlpd": {"target_critics": 2, "r2_labels": False, **_R2},
    # IBRL: R²'s options (its buffer is r2's), and the frozen BC policy's pretraining: bc_updates
    # updates of demo_batch_size demo rows (2000: what gave BC-only .85-1.0 on reach and button-press).
    # lambda_bc: a BC term on the RL actor (demo-mix rows); select_margin: how much the RL proposal must
    # beat the BC one when acting. Both 0: IBRL as published (on reach-v3 the critic soon prefers the
    # RL actor almost everywhere and success falls, which these two are there to study).
    "ibrl": {**_R2, "bc_updates": 2000, "demo_batch_size": 64, "lambda_bc": 0.0, "select_margin": 0.0},
}
# The methods that take Dict observations (Gymnasium-Robotics' Fetch tasks), with SB3's MultiInputPolicy:
# their update reads the batch only through the policy. The others index or concatenate observation
# tensors (n-step views, stored returns, the BC terms, the demo-mix stores) and refuse Dict spaces.
DICT_METHODS: tuple[str, ...] = ("sac", "demo", "r2")
# Which methods refuse to run without demonstrations (the others run with demos=None).
NEEDS_DEMOS: frozenset[str] = frozenset({"demo", "bc", "stir2", "bconly", "rlpd", "ibrl"})

# SB3 SAC keyword arguments that `hyper` may also carry (besides the ones in _SAC).
_SAC_EXTRA = frozenset(
    {
        "action_noise",
        "optimize_memory_usage",
        "target_update_interval",
        "target_entropy",
        "use_sde",
        "sde_sample_freq",
        "use_sde_at_warmup",
        "stats_window_size",
        "policy_kwargs",
        "verbose",
        "device",
        "replay_buffer_kwargs",
    }
)
_WEIGHTS = ("lambda_n", "lambda_bc", "sail_alpha", "sail_clip", "select_margin", "cql_weight")


def closest(name: object, valid: Iterable[str]) -> str | None:
    """The valid name closest to ``name`` (case-insensitive, :mod:`difflib`), or None.

    Example:
        >>> closest("stri2", METHODS), closest("learning_rat", ["learning_rate", "batch_size"]), closest("zzz", METHODS)
        ('stir2', 'learning_rate', None)
    """
    if not isinstance(name, str):
        return None
    by_lower = {v.lower(): v for v in valid}
    match = difflib.get_close_matches(name.lower(), list(by_lower), n=1, cutoff=0.6)
    return by_lower[match[0]] if match else None


def did_you_mean(name: object, valid: Iterable[str]) -> str:
    """``"did you mean 'x'? "`` naming :func:`closest`, or ``""`` (for the start of an error's list of valid names).

    Example:
        >>> did_you_mean("SAC-demo", METHODS) + "valid: ..."
        "did you mean 'demo'? valid: ..."
    """
    match = closest(name, valid)
    return f"did you mean {match!r}? " if match else ""


def resolve_method(method: object) -> str:
    """The method's name in :data:`METHODS`, matched case-insensitively (``"SAC"`` is ``"sac"``).

    Example:
        >>> resolve_method("SAC"), resolve_method("r2")
        ('sac', 'r2')
        >>> resolve_method("stri2")
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: unknown method 'stri2'; did you mean 'stir2'? valid: sac, demo, ...

    Raises:
        InvalidParameterError: no method of that name (the closest one and every valid one named).
    """
    if isinstance(method, str) and method.lower() in METHODS:
        return method.lower()
    raise InvalidParameterError(
        f"unknown method {method!r}; {did_you_mean(method, METHODS)}valid: {', '.join(METHODS)}"
    )


def _hint(name: object, valid: Iterable[str]) -> str:
    match = closest(name, valid)
    return f"; did you mean {match!r}?" if match else ""


def _check_method(method: object) -> str:
    if method not in METHODS:
        raise InvalidParameterError(f"`method` should be one of {METHODS}. Received {method!r}{_hint(method, METHODS)}")
    return str(method)


def _check_recipe(recipe: object) -> str:
    if recipe not in RECIPES:
        raise InvalidParameterError(
            f"`recipe` should be one of {', '.join(RECIPES)}. Received {recipe!r}{_hint(recipe, RECIPES)}"
        )
    return str(recipe)


def setting_names(method: str) -> tuple[str, ...]:
    """Every ``hyper`` key ``method`` takes: its :func:`defaults` and the other SB3 SAC keyword arguments.

    Example:
        >>> "learning_rate" in setting_names("r2"), "lambda_bc" in setting_names("sac")
        (True, False)
    """
    return tuple(sorted(set(defaults(method)) | _SAC_EXTRA))


def method_keys(method: str) -> tuple[str, ...]:
    """The method's own `hyper` keys (its weights and options), beside SB3 SAC's.

    Example:
        >>> method_keys("bc")
        ('lambda_bc', 'q_filter', 'demo_batch_size')
    """
    return tuple(_METHOD_KEYS[_check_method(method)])


def defaults(method: str, recipe: str = DEFAULT_RECIPE) -> dict[str, Any]:
    """The settings :func:`build` uses for ``method`` unless ``hyper`` says otherwise.

    Note:
        ``recipe`` is one of :data:`RECIPES`: ``"best"`` (the default: the best measured, a LayerNorm
        critic for ``r2``; :func:`recipe_env_options` adds the goal-relative features on Meta-World) or
        ``"paper"`` (the authors' settings, as the Table 1 grid's rows without a suffix ran them).
        SB3 SAC keyword arguments plus ``net_arch`` and ``weight_decay`` (both go into
        ``policy_kwargs``), the recipe every method takes alike — ``demo_fraction`` (the share of
        each batch drawn from the demonstrations, kept apart in an
        :class:`r2wrap.sb3.DemoMixReplayBuffer`), ``critic_layer_norm`` (LayerNorm in the critic),
        ``n_critics``, ``gradient_steps`` (updates per env step), ``learning_rate``, ``her`` (SB3's
        ``HerReplayBuffer``, 4 "future" goals; goal-conditioned Dict-observation envs only),
        ``cql_weight`` (a conservative term on the policy's actions in the critic loss,
        :class:`r2wrap.baselines._sac.HookedSAC`; ``sac`` and ``r2`` then train with HookedSAC),
        ``success_store`` (``r2``, ``bc``, ``stir2``: transitions of the demo store that online
        successes may take, each written there as it ends; 0, the default: none) — and the
        method's own weights: ``lambda_n``/``n_steps`` (n-step TD),
        ``lambda_bc``/``q_filter``/``demo_batch_size`` (BC term), ``sail_alpha``/``sail_clip`` (SAIL),
        ``horizon``/``bonus``/``success_reward``/``mode``/``adaptive``/``decay`` (R²),
        ``bc_updates`` (BC-only; None: as many updates as ``total_timesteps``; IBRL: the BC policy's
        pretraining updates, default 2000, of ``demo_batch_size`` rows, default 64; ``lambda_bc``, default
        0, a BC term on its RL actor over the demo-mix rows; ``select_margin``, default 0, how much the
        RL proposal's value must exceed the BC one's for the RL action to be taken),
        ``target_critics`` (RLPD: the TD target's min over that many random critics), ``r2_labels``
        (RLPD on R²'s labels: the ``r2`` buffer and bonus schedule, with R²'s options, instead of the
        env's rewards; default false).

    Example:
        >>> d = defaults("stir2")
        >>> d["lambda_bc"], d["q_filter"], d["lambda_n"], d["sail_alpha"], d["gamma"], d["net_arch"]
        (2.0, False, 1.0, 0.9, 0.95, [64, 64])
        >>> [defaults(m)["demo_fraction"] for m in ("sac", "demo", "r2", "stir2", "rlpd")]
        [0.0, 0.0, 0.5, None, 0.5]
        >>> defaults("r2")["critic_layer_norm"], defaults("r2", recipe="paper")["critic_layer_norm"]
        (True, False)
        >>> defaults("ddpg")
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: `method` should be one of ('sac', 'demo', ...). Received 'ddpg'

    Raises:
        InvalidParameterError: an unknown method or recipe.
    """
    m = _check_method(method)
    best = _BEST_BY_METHOD.get(m, {}) if _check_recipe(recipe) == "best" else {}
    store = {"success_store": 0} if m in SUCCESS_STORE_METHODS else {}
    return copy.deepcopy({**_SAC, **_RECIPE, **_RECIPE_BY_METHOD.get(m, {}), **store, **_METHOD_KEYS[m], **best})


def recipe_env_options(task: str, recipe: str = DEFAULT_RECIPE) -> dict[str, Any]:
    """The env options ``recipe`` gives ``task`` (``r2wrap train`` merges them under the user's own).

    Note:
        ``"best"`` turns on Meta-World's goal-relative features (goal − hand, goal − object,
        object − hand and their lengths, :class:`r2wrap.tasks.metaworld_env.MetaWorldTask`) for every
        method: with them ``r2`` went from .09 to .94 on reach-v3 and ``stir2`` from .57 to 1.00
        (docs/results/table1.md). Other tasks, and ``"paper"``, get none.

    Example:
        >>> recipe_env_options("metaworld/reach-v3"), recipe_env_options("reach-v3", "paper")
        ({'relative_features': True}, {})
        >>> recipe_env_options("pybullet/push-button-v0"), recipe_env_options("my_pkg.envs:MyEnv")
        ({}, {})
    """
    if _check_recipe(recipe) != "best" or ":" in task:
        return {}
    from r2wrap.tasks import resolve_task

    try:
        suite = resolve_task(task).split("/", 1)[0]
    except InvalidParameterError:  # a Gymnasium id or a name the env maker will refuse
        return {}
    return copy.deepcopy(_BEST_ENV_BY_SUITE.get(suite, {}))


def check_hyper(method: str, hyper: dict[str, Any] | None, recipe: str = DEFAULT_RECIPE) -> dict[str, Any]:
    """The settings :func:`build` would use: :func:`defaults` with ``hyper`` over them, each checked.

    Example:
        >>> check_hyper("r2", {"learning_rate": 3e-4})["learning_rate"]
        0.0003
        >>> try:
        ...     check_hyper("r2", {"learning_rat": 3e-4})
        ... except InvalidParameterError as exc:
        ...     print(str(exc).split(". Valid")[0])
        `hyper` holds keys that method 'r2' does not know: ['learning_rat'] (did you mean 'learning_rate'?)

    Raises:
        InvalidParameterError: an unknown method, recipe or key (with the closest valid key), or a
            value of the wrong type or range.
    """
    return _validate_hyper(_check_method(method), hyper, recipe)


def _validate_hyper(method: str, hyper: dict[str, Any] | None, recipe: str = DEFAULT_RECIPE) -> dict[str, Any]:
    h = defaults(method, recipe)
    if hyper is None:
        return h
    if not isinstance(hyper, dict):
        raise InvalidParameterError(f"`hyper` should be a dict. Received {type(hyper).__name__}")
    valid = set(h) | _SAC_EXTRA
    unknown = sorted(set(hyper) - valid)
    if unknown:
        hints = [f"{k!r} -> {closest(k, valid)!r}" for k in unknown if closest(k, valid)]
        if len(unknown) == 1 and hints:
            hint = f" (did you mean {closest(unknown[0], valid)!r}?)"
        else:
            hint = f" (did you mean: {', '.join(hints)})" if hints else ""
        raise InvalidParameterError(
            f"`hyper` holds keys that method {method!r} does not know: {unknown}{hint}. Valid keys: {sorted(valid)}"
        )
    h.update(copy.deepcopy(hyper))
    for key in _WEIGHTS:
        if key in h:
            check_number(key, h[key])
    for key in ("n_steps", "demo_batch_size"):
        if key in h:
            check_int(key, h[key])
    if "r2_labels" in h:
        unused = sorted(k for k in _R2 if k in hyper) if not check_flag("r2_labels", h["r2_labels"], yaml=True) else []
        if unused:
            raise InvalidParameterError(
                f"{unused} are R²'s options; method {method!r} uses them only with r2_labels=true. "
                "Pass --set r2_labels=true, or leave them out"
            )
    check_optional_int("bc_updates", h.get("bc_updates"))
    _validate_recipe(method, h)
    _check_success_store(method, h)
    return h


def _check_success_store(method: str, h: dict[str, Any]) -> None:
    """``success_store``: an integer >= 0; for ``r2`` only with the demo mix (its store)."""
    if "success_store" not in h:
        return
    k = check_int("success_store", h["success_store"], 0, note=" (transitions; 0: off)")
    if k and method == "r2" and h["demo_fraction"] == 0:
        raise InvalidParameterError(
            f"`success_store`={k!r} writes online successes into r2's demo store, which only the demo mix has: "
            "`demo_fraction` should be > 0. Received 0"
        )


def _validate_recipe(method: str, h: dict[str, Any]) -> None:
    """The shared recipe settings (checked here, where no torch is imported, before a learner is built)."""
    f = h["demo_fraction"]
    if f is None:
        if method not in OWN_DEMO_BATCH:
            raise InvalidParameterError(
                f"`demo_fraction` should be a number in [0, 1] (None only for {sorted(OWN_DEMO_BATCH)}). Received None"
            )
    elif check_fraction("demo_fraction", f) > 0:
        if method == "sac":
            raise InvalidParameterError(
                f"method 'sac' learns without demonstrations: `demo_fraction` should be 0. Received {f!r} "
                "(method 'demo' with demo_fraction > 0 is SAC with the demo mix)"
            )
    elif method == "ibrl" and h["lambda_bc"] > 0:
        raise InvalidParameterError(
            f"method 'ibrl' puts its BC term (`lambda_bc`={h['lambda_bc']!r}) on the batch's demo-mix rows: "
            "`demo_fraction` should be > 0. Received 0"
        )
    check_flag("her", h["her"], yaml=True)
    check_flag("critic_layer_norm", h["critic_layer_norm"], yaml=True)
    check_int("n_critics", h["n_critics"])
    gs = h["gradient_steps"]
    if not (is_int(gs, 1) or (is_int(gs, -1) and gs == -1)):
        raise InvalidParameterError(
            f"`gradient_steps` should be an integer >= 1 (or -1: as many as env steps). Received {gs!r}"
        )
    lr = h["learning_rate"]
    if not callable(lr):
        check_number("learning_rate", lr, strict=True, note=" (or a schedule)")
    if "target_critics" in h:
        tc = h["target_critics"]
        if tc is not None and (not is_int(tc, 1) or tc > h["n_critics"]):
            raise InvalidParameterError(
                f"`target_critics` should be None or an integer in [1, n_critics={h['n_critics']}]. Received {tc!r}"
            )


def _is_dict_space(space: Any) -> bool:
    from gymnasium import spaces

    return isinstance(space, spaces.Dict)


def _check_observations(method: str, env: Any, recipe: dict[str, Any]) -> None:
    """Dict observations only for :data:`DICT_METHODS` (the demo mix too); ``her`` only with them."""
    space = env.observation_space
    if not _is_dict_space(space):
        if recipe["her"]:
            raise InvalidParameterError(
                "`her` (SB3's HerReplayBuffer) needs a goal-conditioned env with Dict observations "
                f"(observation, achieved_goal, desired_goal); this env's observation space is "
                f"{type(space).__name__} of shape {space.shape}. Pass her=false"
            )
        return
    if method not in DICT_METHODS:
        raise InvalidParameterError(
            f"method {method!r} does not take Dict observations (this env's: keys {sorted(space.spaces)}); "
            f"the methods that do: {', '.join(DICT_METHODS)}"
        )


def _episode_limit(env: Any) -> int | None:
    """The env's time limit from its Gymnasium spec (None when it has none or it cannot be read)."""
    spec = getattr(env, "spec", None)
    if spec is None and callable(getattr(env, "get_attr", None)):  # a VecEnv
        spec = env.get_attr("spec")[0]
    limit = getattr(spec, "max_episode_steps", None)
    return int(limit) if isinstance(limit, int) else None


def _check_her_start(env: Any, recipe: dict[str, Any], demos: Any, learning_starts: int) -> None:
    """SB3's ``HerReplayBuffer`` samples only from finished episodes: without demos in it (none, or kept
    apart by the demo mix) the first update must come after the first episode can have ended."""
    limit = _episode_limit(env)
    apart = demos is not None and 0 < (recipe["demo_fraction"] or 0) < 1  # HER's part holds online rows only
    if recipe["her"] and (demos is None or apart) and limit is not None and learning_starts < limit:
        where = (
            "no demonstrations" if demos is None else f"the demos kept apart (demo_fraction={recipe['demo_fraction']})"
        )
        raise InvalidParameterError(
            f"`learning_starts`={learning_starts} with her=true and {where}: SB3's HerReplayBuffer "
            f"samples only from finished episodes, and this env's first episode may run {limit} steps. "
            f"Set learning_starts >= {limit}" + (", or pass demonstrations (--demos)" if demos is None else "")
        )


def _check_dict_demos(space: Any, demos: Transitions) -> None:
    obs = demos.observations
    names = tuple(getattr(obs.dtype, "names", None) or ())
    if sorted(names) != sorted(space.spaces):
        raise SpaceMismatchError(
            f"demonstration observations have the keys {sorted(names)}, "
            f"the env's Dict observations {sorted(space.spaces)}"
        )
    for key, sub in space.spaces.items():
        if tuple(obs[key].shape[1:]) != tuple(sub.shape):
            raise SpaceMismatchError(
                f"demonstration observations[{key!r}] have shape {obs[key].shape[1:]}, the env's {sub.shape}"
            )


def _check_demos(method: str, env: Any, demos: Any) -> Transitions | None:
    if demos is None:
        if method in NEEDS_DEMOS:
            raise InvalidParameterError(f"method {method!r} needs demonstrations. Received demos=None")
        return None
    if not isinstance(demos, Transitions):
        # A Minari dataset or episodes: raw rewards (bonus 0), the learner labels them itself.
        from r2wrap.sb3.demos import as_transitions

        demos = as_transitions(demos)
    obs_shape, act_shape = env.observation_space.shape, env.action_space.shape
    if _is_dict_space(env.observation_space):
        _check_dict_demos(env.observation_space, demos)
    elif tuple(demos.observations.shape[1:]) != tuple(obs_shape):
        raise SpaceMismatchError(
            f"demonstration observations have shape {demos.observations.shape[1:]}, the env's {obs_shape}"
        )
    if tuple(demos.actions.shape[1:]) != tuple(act_shape):
        raise SpaceMismatchError(f"demonstration actions have shape {demos.actions.shape[1:]}, the env's {act_shape}")
    if method == "sac":
        warnings.warn("method 'sac' learns without demonstrations; `demos` is ignored", stacklevel=3)
        return None
    return demos


def _split(method: str, h: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """SB3 SAC kwargs (net_arch/weight_decay/n_critics folded into policy_kwargs), the method's own, the recipe's."""
    own = {k: h.pop(k) for k in list(h) if k in _METHOD_KEYS[method]}
    recipe = {k: h.pop(k) for k in ("demo_fraction", "critic_layer_norm", "her", "cql_weight")}
    if "success_store" in h:
        recipe["success_store"] = h.pop("success_store")
    policy_kwargs = dict(h.pop("policy_kwargs", None) or {})
    policy_kwargs.setdefault("net_arch", h.pop("net_arch"))
    policy_kwargs.setdefault("n_critics", h.pop("n_critics"))
    wd = h.pop("weight_decay")
    if wd:
        policy_kwargs.setdefault("optimizer_kwargs", {}).setdefault("weight_decay", wd)
    h["policy_kwargs"] = policy_kwargs
    return h, own, recipe


def build(
    method: str,
    env: Any,
    *,
    demos: Transitions | Any | None,
    seed: int | None,
    hyper: dict[str, Any] | None = None,
    tensorboard_log: str | None = None,
    recipe: str = DEFAULT_RECIPE,
) -> tuple[Any, list[Any]]:
    """Build a comparison learner and the callbacks to pass to its ``learn``.

    Note:
        Each method labels the demonstrations itself from their unlabelled rewards
        (``Transitions.unlabelled_rewards``, so ``to_transitions(ds)`` and ``to_transitions(ds,
        bonus=0)`` give the same result): ``r2`` and ``stir2`` write R² labels from their buffer's
        schedule, the others the raw rewards (SAC-Demo has "R² labels off"). ``sac`` learns without
        demonstrations.
        ``bconly`` takes no env steps: its ``learn(total_timesteps)`` makes ``bc_updates`` (default
        ``total_timesteps``) BC updates and counts each as one timestep, so callbacks that act every
        N calls (evaluation, checkpoints) still work.
        **Dict observations** (the Fetch tasks) are taken by :data:`DICT_METHODS` (``sac``, ``demo``,
        ``r2``) with SB3's ``MultiInputPolicy``: ``demo`` a ``DictReplayBuffer``, ``r2`` an
        :class:`r2wrap.sb3.R2DictReplayBuffer`, each in its demo-mix form with ``demo_fraction`` > 0
        (:class:`r2wrap.sb3.demo_mix.DemoMixDictReplayBuffer`, ``R2DemoMixDictReplayBuffer``).
        With ``her=True`` the buffer is SB3's ``HerReplayBuffer`` (with ``demo_fraction`` > 0
        :class:`r2wrap.sb3.demo_mix.DemoMixHerReplayBuffer`: HER relabels the online part only, the
        demo rows keep their recorded goals) and ``r2`` returns an :class:`r2wrap.sb3.R2Callback` in
        the callbacks (the README's "R² + HER"); the demos are R²-labelled once, when written, for ``r2``.

    Example:
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> model, callbacks = build("fd", TaggedEnv(), demos=None, seed=0, hyper={"net_arch": [8]})
        >>> type(model).__name__, model.lambda_n, model.replay_buffer.n_steps, model.gamma
        ('SACfD', 1.0, 5, 0.95)
        >>> build("bc", TaggedEnv(), demos=None, seed=0, hyper={"lambda_bc": -1.0})
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: `lambda_bc` should be a finite number >= 0. Received -1.0

    Args:
        method: one of :data:`METHODS`.
        env: a gymnasium env or an SB3 VecEnv (any number of envs).
        demos: the demonstrations (``Transitions``, or a Minari dataset / episodes, read with
            bonus 0), or None.
        seed: the seed of SB3 (networks, sampling) — the env is seeded by its maker.
        hyper: overrides of :func:`defaults` (SB3 SAC kwargs plus the method's weights).
        tensorboard_log: SB3's tensorboard folder.
        recipe: whose :func:`defaults` ``hyper`` overrides (:data:`RECIPES`; the env options of a
            recipe are the env maker's: :func:`recipe_env_options`).

    Returns:
        The model (an SB3 ``SAC`` or subclass) and the callbacks for ``model.learn(..., callback=)``.

    Raises:
        InvalidParameterError: an unknown method or `hyper` key, a negative weight, no demos for
            a method that needs them, Dict observations for a method outside :data:`DICT_METHODS`
            or with ``demo_fraction`` > 0, or ``her`` without Dict observations, or ``her`` without
            demos and ``learning_starts`` under the env's time limit (SB3's HER could not sample).
        SpaceMismatchError: demonstrations whose shapes (or Dict keys) differ from the env's.
    """
    m = _check_method(method)
    h = _validate_hyper(m, hyper, recipe)
    demos = _check_demos(m, env, demos)
    sac_kwargs, own, shared = _split(m, h)
    if demos is None and shared["demo_fraction"]:
        if hyper and "demo_fraction" in hyper:
            raise InvalidParameterError(
                f"`demo_fraction`={shared['demo_fraction']!r} draws part of every batch from demonstrations, "
                "but there are none (demos=None): pass demonstrations (--demos) or set demo_fraction=0"
            )
        shared["demo_fraction"] = 0.0  # r2 without demonstrations: R² on the online successes alone
    _check_observations(m, env, shared)
    _check_her_start(env, shared, demos, sac_kwargs["learning_starts"])
    from r2wrap.baselines import _builders

    return _builders.BUILDERS[m](env, demos, own, sac_kwargs, recipe=shared, seed=seed, tensorboard_log=tensorboard_log)
