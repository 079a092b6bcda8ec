"""Where a method's training time goes: cProfile of the timed part of ``benchmarks/throughput.py``.

Run: ``.venv/bin/python benchmarks/profile_methods.py stir2 rlpd`` (about a minute a method). Each
method is built and warmed up as ``throughput.py`` does, then ``learn(steps)`` runs under cProfile.
Prints, per method, the share of the time spent in the pieces of an update (env step, replay
sampling, forward passes, backward, optimizer steps, mode switches, logging) and the functions
with the most time of their own. cProfile adds a cost to every Python call, so the shares of
Python-heavy pieces come out larger than they are; compare methods, not absolute numbers.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from throughput import DEMOS, METHODS, TASK, Bench

#: (label, function names whose cumulative time is that piece). Pieces may nest (a forward
#: pass inside a target computation): each is the time under its first-listed function name.
PIECES: list[tuple[str, tuple[str, ...]]] = [
    ("env step (collect_rollouts)", ("collect_rollouts",)),
    ("train() in all", ("train",)),
    ("replay sample", ("sample",)),
    ("critic targets in one pass", ("_prepare_targets",)),
    ("loss.backward", ("backward",)),
    ("optimizer.step", ("step",)),
    ("zero_grad", ("zero_grad",)),
    ("actor sampling", ("squashed_samples", "action_log_prob")),
    ("target critics' update", ("_target_update", "polyak_update")),
    ("set_training_mode", ("sac_training_mode", "set_training_mode")),
    ("logger.record", ("record",)),
    ("tensor .item()", ("item",)),
]


def _cumulative(stats: pstats.Stats, names: tuple[str, ...], path_part: str | None = None) -> float:
    """The largest cumulative time of a function called one of ``names`` (nested calls counted once)."""
    best = 0.0
    for (filename, _, func), (_, _, _, cum, _) in stats.stats.items():  # type: ignore[attr-defined]
        if func in names and (path_part is None or path_part in filename):
            best = max(best, cum)
    return best


def profile(bench: Bench, method: str, steps: int, top: int) -> str:
    model, callbacks = bench.build(method)
    prof = cProfile.Profile()
    prof.enable()
    model.learn(steps, callback=callbacks or None, reset_num_timesteps=False)
    prof.disable()
    stats = pstats.Stats(prof)
    total = stats.total_tt  # type: ignore[attr-defined]
    out = io.StringIO()
    print(f"## {method}: {steps} steps, {total:.2f} s under cProfile ({steps / total:.1f} steps/s)\n", file=out)
    print("| piece | s | share |\n|---|---|---|", file=out)
    for label, names in PIECES:
        t = _cumulative(stats, names)
        print(f"| {label} | {t:.2f} | {t / total:.0%} |", file=out)
    stream = io.StringIO()
    pstats.Stats(prof, stream=stream).sort_stats("tottime").print_stats(top)
    print("\n```\n" + stream.getvalue().split("\n", 6)[-1].rstrip() + "\n```\n", file=out)
    model.env.close()
    return out.getvalue()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("methods", nargs="*", default=["sac", "r2", "stir2", "rlpd"], choices=METHODS)
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--warmup", type=int, default=100)
    parser.add_argument("--top", type=int, default=25, help="functions listed by their own time")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    bench = Bench(TASK, DEMOS, args.warmup, args.steps)
    for method in args.methods:
        print(profile(bench, method, args.steps, args.top), flush=True)


if __name__ == "__main__":
    main()
