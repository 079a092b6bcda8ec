"""Draw the figures of the documentation into ``docs/_static/`` from r2wrap's own functions.

Run ``python docs/_scripts/make_figures.py`` after a change to the maths they show; ``--out DIR``
writes them elsewhere. Every number drawn comes from r2wrap (``relabel_rewards``, ``max_bonus``,
``no_delay_bonus``, ``BonusSchedule``), so a figure cannot drift from the code it explains.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from r2wrap import BonusSchedule, max_bonus, no_delay_bonus, relabel_rewards

OUT = Path(__file__).resolve().parents[1] / "_static"
R, L, GAMMA = 100.0, 5, 0.95
B = max_bonus(R, L, GAMMA)

RAW, BONUS, FINAL, MUTED = "#9aa5b1", "#e07b39", "#2f6db5", "#c9ced4"


def _figure(width: float, height: float) -> tuple[Figure, plt.Axes]:
    fig, ax = plt.subplots(figsize=(width, height), dpi=110, layout="constrained")
    ax.spines[["top", "right"]].set_visible(False)
    return fig, ax


def episode() -> Figure:
    """The rewards of one successful episode of 12 steps, before and after R² (L = 5, b from eq. (1))."""
    n = 12
    raw = np.zeros(n)
    raw[-1] = R
    labelled = relabel_rewards(raw, True, L, B)
    fig, ax = _figure(7.5, 3.2)
    steps = np.arange(n)
    colors = [FINAL if t == n - 1 else (BONUS if labelled[t] > raw[t] else RAW) for t in steps]
    ax.bar(steps, np.maximum(labelled, 0.8), color=colors, width=0.7)
    ax.set_yticks([0, B, R], ["0", f"b = {B:.1f}", f"R = {R:.0f}"])
    ax.set_xticks(steps, [str(t) for t in steps])
    ax.set_xlabel("step of the episode (success on the last)")
    ax.set_ylabel("reward written to the buffer")
    ax.annotate(
        f"the L = {L} steps before the success get the bonus b",
        xy=(n - 1 - L / 2 - 0.5, B + 2), xytext=(0.5, 50), arrowprops={"arrowstyle": "->", "color": "#555"},
    )  # fmt: skip
    ax.annotate("the success step keeps R", xy=(n - 1.4, R - 8), xytext=(5.0, 85),
                arrowprops={"arrowstyle": "->", "color": "#555"})  # fmt: skip
    ax.set_ylim(0, 112)
    ax.set_title(f"R² on a successful episode: R = {R:.0f}, L = {L}, γ = {GAMMA}", fontsize=11)
    return fig


def adaptive() -> Figure:
    """The written bonus b·(1 − ζ) on the same episode at three points of training."""
    n = 10
    raw = np.zeros(n)
    raw[-1] = R
    fig, ax = _figure(7.5, 3.0)
    width = 0.26
    for k, (zeta, color) in enumerate([(0.0, BONUS), (0.5, "#eaa77a"), (0.9, "#f3d2bb")]):
        labelled = relabel_rewards(raw, True, L, B * (1 - zeta))
        ax.bar(np.arange(n - 1) + (k - 1) * width, labelled[:-1], width=width, color=color, label=f"ζ = {zeta}")
    ax.set_xticks(np.arange(n - 1))
    ax.set_xlabel("step of the episode (the success step, R = 100, is not drawn)")
    ax.set_ylabel("bonus written")
    ax.legend(frameon=False, title="success rate of the last 100 episodes")
    ax.set_title("The bonus shrinks as the agent succeeds: b·(1 − ζ)", fontsize=11)
    return fig


def bound() -> Figure:
    """Eq. (1)'s bound against L, beside the no-delay bound R·(1 − γ)."""
    horizons = np.arange(1, 21)
    fig, ax = _figure(7.5, 3.4)
    for gamma, style in [(0.95, "-"), (0.99, "--")]:
        ax.plot(horizons, [max_bonus(R, int(h), gamma) for h in horizons], style, color=BONUS, marker="o", ms=3,
                label=rf"eq. (1): $b\,\sum_{{i<L}}\gamma^i \leq R\,\gamma^L$, γ = {gamma}")  # fmt: skip
        ax.axhline(no_delay_bonus(R, gamma), ls=style, color=FINAL, lw=1.2, label=f"no delay: R·(1 − γ), γ = {gamma}")
    ax.plot([L], [B], "o", color="black")
    ax.annotate(f"{B:.1f} at L = {L}, γ = {GAMMA}", xy=(L, B), xytext=(L + 1.5, B + 12),
                arrowprops={"arrowstyle": "->", "color": "#555"})  # fmt: skip
    ax.set_xlabel("L, the number of steps before the success that get the bonus")
    ax.set_ylabel("largest bonus b (R = 100)")
    ax.set_ylim(0, 70)
    ax.set_xticks([1, 5, 10, 15, 20])
    ax.legend(frameon=False, fontsize=8)
    ax.set_title("How large the bonus may be", fontsize=11)
    return fig


def delay() -> Figure:
    """The value of succeeding after n steps, with the bonus at eq. (1)'s bound and at R·(1 − γ)."""
    fig, ax = _figure(7.5, 3.2)
    n = np.arange(1, L + 2)
    for b, color, label in [
        (B, BONUS, f"b = {B:.1f} (eq. (1))"),
        (no_delay_bonus(R, GAMMA), FINAL, f"b = {no_delay_bonus(R, GAMMA):.1f} = R·(1 − γ)"),
    ]:
        value = b * (1 - GAMMA ** (n - 1)) / (1 - GAMMA) + GAMMA ** (n - 1) * R
        ax.plot(n, value, marker="o", color=color, label=label)
    ax.axhline(R, color=MUTED, lw=1)
    ax.set_xlabel("n: steps until the success, from a state near the goal (n ≤ L + 1)")
    ax.set_ylabel("discounted return")
    ax.set_xticks(n)
    ax.legend(frameon=False)
    ax.set_title(f"Dawdling pays above R·(1 − γ): R = {R:.0f}, L = {L}, γ = {GAMMA}", fontsize=11)
    return fig


def schedule() -> Figure:
    """``BonusSchedule.value`` over a run whose success rate rises, then stalls: the decay to 0."""
    rng = np.random.default_rng(0)
    sched = BonusSchedule(B, window=100, patience=100, decay_episodes=100)
    episodes = np.arange(700)
    p = np.clip((episodes - 50) / 300, 0, 0.8)  # the agent's chance to succeed, then a plateau at .8
    values, zetas, factors = [], [], []
    for prob in p:
        values.append(sched.value)
        zetas.append(sched.success_rate)
        factors.append(sched.decay_factor)
        sched.record(bool(rng.random() < prob))
    fig, ax = _figure(7.5, 3.6)
    ax.plot(episodes, values, color=BONUS, label="bonus written: b·(1 − ζ)·decay (left axis)")
    right = ax.twinx()
    right.spines[["top"]].set_visible(False)
    right.plot(episodes, zetas, color=FINAL, lw=1, label="ζ: successes in the last 100 episodes (right axis)")
    right.set_ylim(0, 1.0)
    right.set_ylabel("ζ")
    start = next((i for i, f in enumerate(factors) if f < 1), None)
    if start is not None:
        ax.axvline(start, color=MUTED, ls="--", lw=1)
        ax.annotate("ζ has not improved for 100 episodes:\nthe decay to 0 starts", xy=(start, 3.0),
                    xytext=(20, 1.0), arrowprops={"arrowstyle": "->", "color": "#555"})  # fmt: skip
    ax.set_ylim(0, B * 1.05)
    ax.set_xlabel("finished episodes")
    ax.set_ylabel("bonus")
    fig.legend(frameon=False, loc="outside lower center", ncol=1, fontsize=8)
    ax.set_title("BonusSchedule(17.1, window=100, patience=100, decay_episodes=100)", fontsize=11)
    return fig


def episode_ends() -> Figure:
    """The four ends of an episode and what each gets: only a success gets the bonus."""
    n = 9  # the time limit
    rows = [
        ("success", True, 8, "terminated with success: bonus; ζ counts a success"),
        ("failure", False, 6, "terminated without success: no bonus; ζ counts a failure"),
        ("truncated", False, n, "cut by the time limit: no bonus; ζ counts a failure"),
        ("abandoned", False, 4, "reset mid-episode: no bonus; not in ζ; last row a cut"),
    ]
    fig, ax = _figure(7.5, 2.9)
    for k, (name, success, length, what) in enumerate(rows):
        y = len(rows) - 1 - k
        raw = np.zeros(length)
        if success:
            raw[-1] = R
        labelled = relabel_rewards(raw, success, L, B)
        for t in range(length):
            color = FINAL if (success and t == length - 1) else (BONUS if labelled[t] > raw[t] else MUTED)
            ax.add_patch(plt.Rectangle((t, y + 0.15), 0.85, 0.7, color=color, ec="#888", lw=0.5))
        ax.text(-0.3, y + 0.5, name, ha="right", va="center", fontsize=10, weight="bold")
        ax.text(n + 0.3, y + 0.5, what, ha="left", va="center", fontsize=9)
    ax.axvline(n - 0.05, color="#555", ls=":", lw=1)
    ax.text(n - 0.05, len(rows) + 0.05, "time limit", ha="center", va="bottom", fontsize=8, color="#555")
    ax.set_xlim(-2.6, n + 13)
    ax.set_ylim(0, len(rows) + 0.4)
    ax.axis("off")
    ax.set_title("How an episode ends (EpisodeEnd), L = 5: orange steps get the bonus", fontsize=11)
    return fig


def timing() -> Figure:
    """The bonus on one stored transition as training goes on: frozen at insertion vs read at sample time."""
    rng = np.random.default_rng(1)
    sched = BonusSchedule(B, window=100, patience=100, decay_episodes=100)
    episodes = np.arange(600)
    p = np.clip(episodes / 250, 0, 0.75)
    values = []
    for prob in p:
        values.append(sched.value)
        sched.record(bool(rng.random() < prob))
    stored = 120
    fig, ax = _figure(7.5, 3.2)
    ax.plot(episodes, values, color=BONUS, label="R2ReplayBuffer: the current value, when sampled")
    ax.plot(episodes[stored:], np.full(episodes.size - stored, values[stored]), color=FINAL,
            label=f"R2Callback: frozen at the value when it ended (episode {stored})")  # fmt: skip
    ax.axvline(stored, color=MUTED, ls="--", lw=1)
    ax.set_xlabel("finished episodes")
    ax.set_ylabel("its bonus")
    ax.set_ylim(0, B * 1.1)
    ax.legend(frameon=False, fontsize=8, loc="lower left")
    ax.set_title(f"The bonus of a transition stored at episode {stored}", fontsize=11)
    return fig


FIGURES: dict[str, Callable[[], Figure]] = {
    "episode": episode,
    "adaptive": adaptive,
    "bound": bound,
    "delay": delay,
    "schedule": schedule,
    "episode-ends": episode_ends,
    "timing": timing,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help="folder to write the PNGs to (default docs/_static)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, draw in FIGURES.items():
        fig = draw()
        fig.savefig(args.out / f"{name}.png", metadata={"Software": None})
        plt.close(fig)
        print(args.out / f"{name}.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
