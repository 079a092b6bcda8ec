"""Learning-run fingerprints of every comparison learner: build, train a few hundred steps, hash.

``tests/test_baselines_fingerprints.py`` compares each run against the values recorded in
``tests/data/baseline_fingerprints.json``, so a change to a learner's update, its sampling or its
initialisation shows up as a changed hash. Record them again (only when a result is meant to
change) with::

    .venv/bin/python tests/_fingerprints.py            # the toy runs (seconds)
    .venv/bin/python tests/_fingerprints.py --metaworld  # also button-press-v3 with the shipped demos
    .venv/bin/python tests/_fingerprints.py --rerun toy/bc metaworld/bc  # only these, hyper as recorded

Each run passes its whole ``hyper`` (the method's defaults when it was recorded), so a later change
of :func:`r2wrap.baselines.defaults` does not move the fingerprint; the hyper is stored beside it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import platform
import sys
from pathlib import Path
from typing import Any

import numpy as np

DATA = Path(__file__).parent / "data" / "baseline_fingerprints.json"

# name -> (method, hyper over the method's defaults). Small nets on the toy env: seconds in all.
TOY_TINY: dict[str, Any] = {
    "net_arch": [16, 16],
    "batch_size": 16,
    "learning_starts": 40,
    "buffer_size": 150,
}
TOY_RUNS: dict[str, tuple[str, dict[str, Any]]] = {
    "sac": ("sac", {}),
    "demo": ("demo", {}),
    "fd": ("fd", {}),
    "bc": ("bc", {"demo_batch_size": 8}),
    "sail": ("sail", {}),
    "r2": ("r2", {}),
    "stir2": ("stir2", {"demo_batch_size": 8}),
    "bconly": ("bconly", {"demo_batch_size": 8}),
    "rlpd": ("rlpd", {}),
    "ibrl": ("ibrl", {"bc_updates": 50, "demo_batch_size": 8}),
    # the options that take other code paths
    "sac-cql": ("sac", {"cql_weight": 0.5}),
    "r2-paper": ("r2", {"critic_layer_norm": False}),
    "bc-qfilter": ("bc", {"demo_batch_size": 8, "q_filter": True}),
    "bc-mix": ("bc", {"demo_fraction": 0.5}),
    "fd-mix": ("fd", {"demo_fraction": 0.5}),
    "sail-mix": ("sail", {"demo_fraction": 0.5}),
    "stir2-mix": ("stir2", {"demo_fraction": 0.5}),
    "rlpd-r2": ("rlpd", {"r2_labels": True}),
    "rlpd-utd3": ("rlpd", {"gradient_steps": 3, "n_critics": 4, "target_critics": 2}),
    "ibrl-bc-term": ("ibrl", {"bc_updates": 50, "demo_batch_size": 8, "lambda_bc": 1.0, "select_margin": 0.1}),
}
TOY_STEPS = 240

# button-press-v3 with the shipped demos, the methods' own settings but a short warm-up.
METAWORLD_TASK = "metaworld/button-press-v3"
METAWORLD_DEMOS = "r2wrap/metaworld-button-press-v3/expert-v0"
METAWORLD_RUNS: dict[str, tuple[str, dict[str, Any]]] = {
    m: (m, {"learning_starts": 100, **({"bc_updates": 200} if m == "ibrl" else {})})
    for m in ("sac", "demo", "fd", "bc", "sail", "r2", "stir2", "bconly", "rlpd", "ibrl")
}
METAWORLD_STEPS = 300


def machine() -> dict[str, str]:
    """What a bit-exact fingerprint depends on besides the code: library versions and the CPU's kernels."""
    import stable_baselines3
    import torch

    return {
        "torch": torch.__version__,
        "numpy": np.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "cpu_capability": str(torch.backends.cpu.get_cpu_capability()),
        "machine": platform.machine(),
    }


def _digest(tensors: list[Any]) -> str:
    h = hashlib.sha256()
    for t in tensors:
        a = t.detach().cpu().contiguous().numpy()
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:16]


def fingerprint(model: Any) -> dict[str, Any]:
    """Hashes of the trained networks, entropy coefficient and optimizer moments, and a readable sum."""
    policy = model.policy
    parts: dict[str, Any] = {}
    for name in ("actor", "critic", "critic_target", "bc_actor"):
        module = getattr(policy, name, None)
        if module is not None:
            parts[name] = _digest(list(module.state_dict().values()))
    log_ent = getattr(model, "log_ent_coef", None)
    if log_ent is not None:
        parts["log_ent_coef"] = _digest([log_ent])
    opt_state = []
    for opt in (policy.actor.optimizer, getattr(policy.critic, "optimizer", None)):
        if opt is None:
            continue
        for state in opt.state.values():
            opt_state += [state[k] for k in ("exp_avg", "exp_avg_sq") if k in state]
    parts["adam_moments"] = _digest(opt_state)
    parts["actor_param_sum"] = float(sum(p.detach().double().sum() for p in policy.actor.parameters()))
    parts["n_updates"] = int(model._n_updates)
    return parts


def toy_env() -> Any:
    import r2wrap
    from r2wrap.testing.envs import TaggedEnv

    return r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=[3, None, 5], max_episode_steps=8), gamma=0.95)


def run_toy(method: str, hyper: dict[str, Any], steps: int = TOY_STEPS) -> dict[str, Any]:
    """Build ``method`` on the toy env with 4 toy demos of 5 steps, learn ``steps`` steps, fingerprint it."""
    import torch

    from r2wrap.baselines import build
    from r2wrap.baselines._toy import toy_demos

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        demos = None if method == "sac" else toy_demos(4, 5)
        model, callbacks = build(method, toy_env(), demos=demos, seed=0, hyper=hyper)
        model.learn(steps, callback=callbacks or None)
        return fingerprint(model)
    finally:
        torch.set_num_threads(threads)


def run_metaworld(method: str, hyper: dict[str, Any], steps: int = METAWORLD_STEPS) -> dict[str, Any]:
    """Build ``method`` on button-press-v3 (the best recipe's env options) with the shipped demos; fingerprint it."""
    import torch

    import r2wrap
    from r2wrap import datasets
    from r2wrap.baselines import build
    from r2wrap.baselines.registry import recipe_env_options

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        env = r2wrap.make_env(METAWORLD_TASK, seed=0, gamma=hyper["gamma"], **recipe_env_options(METAWORLD_TASK))
        demos = None
        if method != "sac":
            demos = datasets.fit_to_env(datasets.to_transitions(datasets.load(METAWORLD_DEMOS), bonus=0), env)
        model, callbacks = build(method, env, demos=demos, seed=0, hyper=hyper)
        model.learn(steps, callback=callbacks or None)
        return fingerprint(model)
    finally:
        torch.set_num_threads(threads)


def full_hyper(method: str, extra: dict[str, Any]) -> dict[str, Any]:
    """The method's defaults today with ``extra`` over them (what a recorded run stores)."""
    from r2wrap.baselines import defaults
    from r2wrap.baselines.registry import R2_KEYS

    h = {**defaults(method), **extra}
    if method == "rlpd" and not h["r2_labels"]:  # R²'s options are refused unless r2_labels is on
        h = {k: v for k, v in h.items() if k not in R2_KEYS}
    return h


def record(metaworld: bool) -> dict[str, Any]:
    out: dict[str, Any] = {"machine": machine(), "toy": {}, "metaworld": {}}
    if DATA.exists():
        out["metaworld"] = json.loads(DATA.read_text()).get("metaworld", {})
    for name, (method, extra) in TOY_RUNS.items():
        hyper = full_hyper(method, {**TOY_TINY, **extra})
        out["toy"][name] = {"method": method, "hyper": hyper, "steps": TOY_STEPS, "fingerprint": run_toy(method, hyper)}
        print(name, out["toy"][name]["fingerprint"], file=sys.stderr)
    if metaworld:
        out["metaworld"] = {}
        for name, (method, extra) in METAWORLD_RUNS.items():
            hyper = full_hyper(method, extra)
            fp = run_metaworld(method, hyper)
            out["metaworld"][name] = {"method": method, "hyper": hyper, "steps": METAWORLD_STEPS, "fingerprint": fp}
            print(name, fp, file=sys.stderr)
    return out


def rerun(names: list[str]) -> dict[str, Any]:
    """The recorded data with the fingerprints of ``names`` (``toy/NAME`` or ``metaworld/NAME``) run again.

    Each keeps its recorded hyper and steps: for a change that is meant to move those runs (and
    only those: say why in the commit).
    """
    data = json.loads(DATA.read_text())
    for full in names:
        kind, _, name = full.partition("/")
        rec = data[kind][name]
        run = run_toy if kind == "toy" else run_metaworld
        rec["fingerprint"] = run(rec["method"], rec["hyper"], rec["steps"])
        print(full, rec["fingerprint"], file=sys.stderr)
    return data


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--metaworld", action="store_true", help="also the button-press-v3 runs (about a minute)")
    parser.add_argument("--rerun", nargs="+", metavar="KIND/NAME", help="only these, with their recorded hyper")
    parser.add_argument("--out", type=Path, default=DATA)
    args = parser.parse_args()
    import r2wrap

    print(f"r2wrap from {r2wrap.__file__}", file=sys.stderr)
    data = rerun(args.rerun) if args.rerun else record(args.metaworld)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
