"""examples/torchrl_sac.py trains from an R² buffer: its demo rows and an online success carry the bonus."""

from __future__ import annotations

import runpy
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("torchrl")
pytest.importorskip("metaworld")

import torch

from r2wrap.errors import UndiscountedBoundWarning

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "torchrl_sac.py"


def run_example(monkeypatch: pytest.MonkeyPatch, tmp_path: Path, *flags: str) -> dict[str, Any]:
    """Run the example in this process, from ``tmp_path``; its globals come back (the buffer is ``rb``)."""
    monkeypatch.setattr(sys, "argv", [str(EXAMPLE), *flags])
    monkeypatch.chdir(tmp_path)
    threads = torch.get_num_threads()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", UndiscountedBoundWarning)
            return runpy.run_path(str(EXAMPLE), run_name="__main__")
    finally:
        torch.set_num_threads(threads)


def test_torchrl_buffer_holds_the_demo_labels_and_relabels_an_online_success(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    curve = tmp_path / "curve.csv"
    g = run_example(monkeypatch, tmp_path, "--steps", "200", "--learning-starts", "100", "--eval-episodes", "1",
                    "--eval-every", "100", "--curve-csv", str(curve))  # fmt: skip
    rb, args = g["rb"], g["args"]
    assert args.bc_weight == 0 and args.relative_features and args.critic_layer_norm  # r2wrap train's r2
    assert curve.read_text().splitlines()[0].startswith("step,success_rate")
    assert [r["step"] for r in g["curve"].rows] == [0, 100, 200]
    b = rb.schedule.value
    # The demos: R on each success step, b on the L steps before it, the raw reward elsewhere.
    demos = rb.demos
    steps = demos["r2", "steps_to_end"].reshape(-1).numpy()
    raw = demos["next", "reward"].reshape(-1).numpy()
    expected = np.where((steps >= 1) & (steps <= args.horizon), raw + b, raw)
    np.testing.assert_allclose(rb.labelled_rewards(demos=True).numpy(), expected, rtol=1e-6)
    assert (steps == 0).sum() == 100 and ((steps >= 1) & (steps <= 5)).sum() == 500  # 100 successful demos
    assert demos["observation"].shape[-1] == 51  # the env's goal-relative form
    assert len(rb) == 200 and rb.relabelled_episodes == 0  # no success in 200 steps of button-press
    # An online success of the same env, written as a collector would (a fresh rollout, its last step
    # marked terminated and successful): its 3 steps before the success get the bonus.
    td = g["env"].rollout(4, g["actor"], break_when_any_done=False)
    last = torch.tensor([False, False, False, True]).reshape(4, 1)
    for key in ("done", "terminated", "is_success"):
        td["next", key] = last.clone()
    td["next", "reward"] = 100.0 * last.float()
    finished = rb.finished_episodes
    rb.extend(td)
    assert rb.relabelled_episodes == 1 and rb.finished_episodes == finished + 1
    b = rb.schedule.value
    np.testing.assert_allclose(rb.labelled_rewards()[-4:].numpy(), [b, b, b, 100.0], rtol=1e-6)
    assert rb.labelled_rewards()[:-4].abs().max() == 0  # the random steps before: no success, no bonus
