"""How :func:`r2wrap.baselines.build` assembles each method (imports torch and SB3)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from r2wrap._deps import require
from r2wrap.errors import InvalidParameterError
from r2wrap.transitions import Transitions

require("stable_baselines3")

from gymnasium import spaces  # noqa: E402
from stable_baselines3 import SAC, HerReplayBuffer  # noqa: E402
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer  # noqa: E402
from stable_baselines3.common.torch_layers import CombinedExtractor  # noqa: E402

from r2wrap.baselines._buffers import NStepPairReplayBuffer, ReturnReplayBuffer  # noqa: E402
from r2wrap.baselines._sac import HookedSAC  # noqa: E402
from r2wrap.baselines.bc import SACBC  # noqa: E402
from r2wrap.baselines.bconly import BCOnly  # noqa: E402
from r2wrap.baselines.demo import SACDemo  # noqa: E402
from r2wrap.baselines.fd import SACfD  # noqa: E402
from r2wrap.baselines.ibrl import IBRL  # noqa: E402
from r2wrap.baselines.registry import R2_KEYS  # noqa: E402
from r2wrap.baselines.rlpd import RLPD, LayerNormSACPolicy  # noqa: E402
from r2wrap.baselines.sail import SACSAIL  # noqa: E402
from r2wrap.baselines.stir2 import STIR2  # noqa: E402
from r2wrap.sb3 import R2Callback, R2DictReplayBuffer, R2ReplayBuffer, add_demonstrations  # noqa: E402
from r2wrap.sb3.demo_mix import (  # noqa: E402
    DemoMixDictReplayBuffer,
    DemoMixHerReplayBuffer,
    DemoMixMixin,
    DemoMixReplayBuffer,
    R2DemoMixDictReplayBuffer,
    R2DemoMixReplayBuffer,
)

Built = tuple[Any, list[Any]]


class DemoMixNStepPairReplayBuffer(DemoMixMixin, NStepPairReplayBuffer):
    """SAC-fD's buffer (1-step and n-step views of one batch) with the demo mix."""


class DemoMixReturnReplayBuffer(DemoMixMixin, ReturnReplayBuffer):
    """SAC-SAIL's buffer (stored returns-to-go) with the demo mix; the demos' returns live in the store."""


# The learner's own buffer -> the same buffer with the demos kept apart (demo_fraction > 0).
_MIXED: dict[type, type] = {
    ReplayBuffer: DemoMixReplayBuffer,
    R2ReplayBuffer: R2DemoMixReplayBuffer,
    NStepPairReplayBuffer: DemoMixNStepPairReplayBuffer,
    ReturnReplayBuffer: DemoMixReturnReplayBuffer,
    DictReplayBuffer: DemoMixDictReplayBuffer,
    R2DictReplayBuffer: R2DemoMixDictReplayBuffer,
    HerReplayBuffer: DemoMixHerReplayBuffer,
}
# The buffer each demo-in-buffer learner uses when the hyper names none.
_OWN_BUFFER: dict[type, type] = {SACDemo: ReplayBuffer, SACfD: NStepPairReplayBuffer, SACSAIL: ReturnReplayBuffer}


def _r2_buffer_kwargs(own: dict[str, Any], kw: dict[str, Any]) -> dict[str, Any]:
    """The R² buffer's options from the method's keys; ``hyper['replay_buffer_kwargs']`` wins."""
    r2 = {
        "horizon": own.pop("horizon"),
        "bonus": own.pop("bonus"),
        "success_reward": own.pop("success_reward"),
        "mode": own.pop("mode"),
        "gamma": kw["gamma"],
        "schedule_kwargs": {"adaptive": own.pop("adaptive"), "decay": own.pop("decay")},
    }
    return {**r2, **(kw.pop("replay_buffer_kwargs", None) or {})}


def _mixed(
    kw: dict[str, Any],
    base: type,
    demos: Transitions,
    fraction: float,
    relabel: bool,
    success_store: int = 0,
    options: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """``kw`` with ``base`` swapped for its demo-mix form, the demos written into its store.

    The demos travel in ``replay_buffer_kwargs``, which SB3 saves with the model: ``Cls.load``
    rebuilds the buffer and writes them again, so ``model.save`` keeps them.
    """
    mixed = base if issubclass(base, DemoMixMixin) else _MIXED.get(base)
    if mixed is None:
        raise InvalidParameterError(
            f"`demo_fraction` > 0 needs a demo-mix form of the replay buffer; {base.__name__} has none here "
            f"(known: {sorted(c.__name__ for c in _MIXED)}). Pass a class built on "
            "r2wrap.sb3.demo_mix.DemoMixMixin as replay_buffer_class, or set demo_fraction=0"
        )
    rb = dict(kw.get("replay_buffer_kwargs") or {})
    demo_options = {"relabel": relabel, "gamma": kw["gamma"], **(options or {})}
    rb.update(demo_fraction=fraction, demos=demos, demo_options=demo_options)
    if success_store:  # online successes into the store too (r2wrap.sb3.success_store)
        rb["success_store"] = success_store
    return {**kw, "replay_buffer_class": mixed, "replay_buffer_kwargs": rb}


#: HER's settings with ``her=true`` (SB3's defaults, as its HER examples): 4 virtual goals per real one,
#: each an achieved goal from later in the same episode. ``hyper['replay_buffer_kwargs']`` wins.
HER_KWARGS: dict[str, Any] = {"n_sampled_goal": 4, "goal_selection_strategy": "future"}


def _is_dict(env: Any) -> bool:
    return isinstance(env.observation_space, spaces.Dict)


def _make(cls: Any, env: Any, own: dict[str, Any], kw: dict[str, Any], common: dict[str, Any]) -> Any:
    layer_norm = common["recipe"]["critic_layer_norm"]
    if _is_dict(env):  # SB3's MultiInputPolicy is SACPolicy with CombinedExtractor
        policy: Any = LayerNormSACPolicy if layer_norm else "MultiInputPolicy"
        if layer_norm:
            kw = {**kw, "policy_kwargs": {"features_extractor_class": CombinedExtractor, **kw["policy_kwargs"]}}
    else:
        policy = LayerNormSACPolicy if layer_norm else "MlpPolicy"
    if common["recipe"].get("her"):  # registry: only with Dict observations
        rb = {**HER_KWARGS, **(kw.get("replay_buffer_kwargs") or {})}
        her = kw.get("replay_buffer_class")
        her = her if isinstance(her, type) and issubclass(her, HerReplayBuffer) else HerReplayBuffer  # the mix's
        kw = {**kw, "replay_buffer_class": her, "replay_buffer_kwargs": rb}
    cql = common["recipe"].get("cql_weight", 0.0)
    if cql and cls is SAC:  # SB3's SAC has no hook for it; HookedSAC is its update, restated
        cls = HookedSAC
    model = cls(policy, env, **own, **kw, seed=common["seed"], tensorboard_log=common["tensorboard_log"])
    if cql:  # every learner is a HookedSAC now (BC-only trains no critic: no effect there)
        model.cql_weight = float(cql)
    return model


def _sac(env: Any, demos: Transitions | None, own: dict[str, Any], kw: dict[str, Any], **common: Any) -> Built:
    return _make(SAC, env, own, kw, common), []


def _demo_in_buffer(cls: Any) -> Callable[..., Built]:
    """SAC-Demo, SAC-fD, SAC-SAIL, RLPD: demos in the replay buffer, raw rewards; mixed if demo_fraction > 0."""

    def build(env: Any, demos: Transitions | None, own: dict[str, Any], kw: dict[str, Any], **common: Any) -> Built:
        fraction = common["recipe"]["demo_fraction"]
        if demos is not None and fraction > 0:
            base = kw.get("replay_buffer_class") or _OWN_BUFFER.get(cls, ReplayBuffer)
            if common["recipe"]["her"]:
                base = HerReplayBuffer
            elif base is ReplayBuffer and _is_dict(env):
                base = DictReplayBuffer  # what SB3 picks for Dict observations
            return _make(cls, env, own, _mixed(kw, base, demos, fraction, relabel=False), common), []
        model = _make(cls, env, own, kw, common)
        if demos is not None:
            model.add_demonstrations(demos)
        return model, []

    return build


def _own_demo_batch(cls: Any) -> Callable[..., Built]:
    """SAC-BC, BC-only: a demo buffer of their own; ``demo_fraction`` goes to the learner."""

    def build(env: Any, demos: Transitions | None, own: dict[str, Any], kw: dict[str, Any], **common: Any) -> Built:
        own = {**own, "demo_fraction": common["recipe"]["demo_fraction"]}
        if common["recipe"].get("success_store"):
            own["success_store"] = common["recipe"]["success_store"]
        model = _make(cls, env, own, kw, common)
        if demos is not None:
            model.add_demonstrations(demos)
        return model, []

    return build


def _r2_her(env: Any, demos: Transitions | None, own: dict[str, Any], kw: dict[str, Any], **common: Any) -> Built:
    """SAC-R² with HER (README, "R² + HER"): SB3's HerReplayBuffer and :class:`r2wrap.sb3.R2Callback`.

    The callback labels the real transitions before each online success; the demos get R² labels
    once, when written (the bonus the callback starts with), and are registered as HER episodes.
    """
    r2 = {k: own.pop(k) for k in R2_KEYS}
    callback = R2Callback(
        horizon=r2["horizon"],
        bonus=r2["bonus"],
        mode=r2["mode"],
        success_reward=r2["success_reward"],
        adaptive=r2["adaptive"],
        decay=r2["decay"],
    )
    options = {k: r2[k] for k in ("horizon", "bonus", "success_reward", "mode")}
    fraction = common["recipe"]["demo_fraction"]
    if demos is not None and fraction > 0:  # the demos in a store of their own, HER on the online part
        mixed = _mixed(kw, HerReplayBuffer, demos, fraction, relabel=True, options=options)
        return _make(SAC, env, own, mixed, common), [callback]
    model = _make(SAC, env, own, kw, common)
    if demos is not None:
        add_demonstrations(model.replay_buffer, demos, gamma=model.gamma, relabel=True, **options)
    return model, [callback]


def _r2_buffer(cls: Any) -> Callable[..., Built]:
    """SAC-R² (``cls`` SAC) and IBRL: the R² buffer, demos R²-labelled, mixed if demo_fraction > 0."""

    def build(env: Any, demos: Transitions | None, own: dict[str, Any], kw: dict[str, Any], **common: Any) -> Built:
        if common["recipe"]["her"]:
            return _r2_her(env, demos, own, kw, **common)
        rb = _r2_buffer_kwargs(own, kw)
        base = R2DictReplayBuffer if _is_dict(env) else R2ReplayBuffer
        kw = {**kw, "replay_buffer_class": base, "replay_buffer_kwargs": rb}
        fraction, store = common["recipe"]["demo_fraction"], common["recipe"].get("success_store", 0)
        if store and demos is None:
            raise InvalidParameterError(
                f"`success_store`={store!r} writes online successes into the demo store beside the demonstrations; "
                "there are none (demos=None): pass demonstrations (--demos) or set success_store=0"
            )
        if demos is not None and fraction > 0:
            mixed = _mixed(kw, base, demos, fraction, relabel=True, success_store=store)
            return _make(cls, env, own, mixed, common), []
        model = _make(cls, env, own, kw, common)  # demo_fraction=0: the demos in the main buffer, as before
        if demos is not None:
            add_demonstrations(model.replay_buffer, demos, horizon=rb["horizon"], mode=rb["mode"], relabel=True)
        return model, []

    return build


def _stir2(env: Any, demos: Transitions | None, own: dict[str, Any], kw: dict[str, Any], **common: Any) -> Built:
    rb = _r2_buffer_kwargs(own, kw)
    own = {**own, "demo_fraction": common["recipe"]["demo_fraction"]}
    if common["recipe"].get("success_store"):
        own["success_store"] = common["recipe"]["success_store"]
    model = _make(STIR2, env, own, {**kw, "replay_buffer_kwargs": rb}, common)
    assert demos is not None  # registry.NEEDS_DEMOS
    model.add_demonstrations(demos, horizon=rb["horizon"], mode=rb["mode"])
    return model, []


def _rlpd(env: Any, demos: Transitions | None, own: dict[str, Any], kw: dict[str, Any], **common: Any) -> Built:
    """RLPD on the env's rewards (SAC-Demo's buffer), or with ``r2_labels`` on R²'s (r2's buffer)."""
    if own.pop("r2_labels"):
        return _r2_buffer(RLPD)(env, demos, own, kw, **common)
    for key in R2_KEYS:
        own.pop(key)
    return _demo_in_buffer(RLPD)(env, demos, own, kw, **common)


BUILDERS: dict[str, Callable[..., Built]] = {
    "sac": _sac,
    "demo": _demo_in_buffer(SACDemo),
    "fd": _demo_in_buffer(SACfD),
    "bc": _own_demo_batch(SACBC),
    "sail": _demo_in_buffer(SACSAIL),
    "r2": _r2_buffer(SAC),
    "stir2": _stir2,
    "bconly": _own_demo_batch(BCOnly),
    "rlpd": _rlpd,
    "ibrl": _r2_buffer(IBRL),
}
