"""examples/cleanrl_sac_r2.py trains from an R² buffer: demo rows and online successes carry the bonus."""

from __future__ import annotations

import runpy
import subprocess
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch

from r2wrap.errors import UndiscountedBoundWarning

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "cleanrl_sac_r2.py"
TOY_ID = "r2wraptest/TaggedCleanRL-v0"
DEMO_ID = "r2wraptest/tagged/expert-v0"
HORIZON = 5

minari = pytest.importorskip("minari")


@pytest.fixture
def toy_task(r2_minari_path: Path) -> Iterator[None]:
    """TaggedEnv as a Gymnasium id (even episodes succeed at step 3, odd ones are cut at 5) and a
    Minari dataset of two successful episodes of its spaces (4 and 3 steps, tagged -1 and -2)."""
    gym.register(TOY_ID, entry_point="r2wrap.testing.envs:TaggedEnv",
                 kwargs={"success_at": [3, None], "max_episode_steps": 5})  # fmt: skip
    from minari.data_collector import EpisodeBuffer

    buffers = []
    for k, n in enumerate((4, 3)):
        last = np.arange(n) == n - 1
        buffers.append(EpisodeBuffer(
            id=k, seed=k, observations=np.array([[-1 - k, 0, t] for t in range(n + 1)], np.float32),
            actions=np.zeros((n, 1), np.float32), rewards=np.where(last, 100.0, 0.0), terminations=last,
            truncations=np.zeros(n, bool), infos={"success": np.append(np.zeros(n, bool), True)},
        ))  # fmt: skip
    env = gym.make(TOY_ID)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        minari.create_dataset_from_buffers(
            DEMO_ID, buffers, action_space=env.action_space, observation_space=env.observation_space,
            algorithm_name="scripted", author="r2wrap", code_permalink="-", description="-",
        )  # fmt: skip
    yield
    gym.registry.pop(TOY_ID, None)


def run_example(monkeypatch: pytest.MonkeyPatch, *flags: str) -> dict[str, Any]:
    """Run the example in this process (its globals come back: the buffer it trained from is ``rb``)."""
    monkeypatch.setattr(sys, "argv", [str(EXAMPLE), *flags])
    threads = torch.get_num_threads()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", UndiscountedBoundWarning)
            return runpy.run_path(str(EXAMPLE), run_name="__main__")
    finally:
        torch.set_num_threads(threads)


def test_cleanrl_buffer_holds_the_demo_labels_and_the_online_successes(
    toy_task: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    g = run_example(monkeypatch, "--env-id", TOY_ID, "--demos", DEMO_ID, "--num-envs", "2",
                    "--total-timesteps", "80", "--learning-starts", "20", "--batch-size", "8",
                    "--eval-episodes", "2", "--eval-every", "40")  # fmt: skip
    rb = g["rb"]
    assert type(rb).__name__ == "R2DemoMixReplayBuffer" and rb.bound_gamma == g["args"].gamma
    b = rb.schedule.value
    assert 0 < b < rb.schedule.bonus  # ζ = 8 successes / window 100: the bonus has started to fall
    # Online rows, 40 steps of each of the 2 envs, read against their tags [env, episode, step]:
    # even episodes succeed on their 3rd step (R there, b on the 2 before), odd ones are cut at 5.
    n = rb.size()
    obs = rb.observations[:n]  # (40, 2, 3), as the vector env handed them
    episode, step = obs[..., 1], obs[..., 2]
    won = episode % 2 == 0
    expected = np.where(won & (step == 2), 100.0, np.where(won & (step < 2), b, 0.0))
    np.testing.assert_allclose(rb.rewards[:n], expected, rtol=1e-6)
    np.testing.assert_array_equal(rb.timeouts[:n], ~won & (step == 4))  # a time-limit cut bootstraps
    assert rb.relabelled_episodes == int((won & (step == 2)).sum()) > 0
    # The demos, an episode per env column: every non-final step gets b (both are shorter than L + 1).
    store = rb.demo_buffer
    np.testing.assert_allclose(store.rewards[:4, 0], [b, b, b, 100], rtol=1e-6)
    np.testing.assert_allclose(store.rewards[:3, 1], [b, b, 100], rtol=1e-6)
    assert store.schedule is rb.schedule
    batch = rb.sample(8)  # the last half of every batch is demo rows (tagged -1 or -2)
    assert (batch.observations[4:, 0] < 0).all() and (batch.observations[:4, 0] >= 0).all()
    assert [row["step"] for row in g["history"]] == [0, 40, 80]


def test_cleanrl_example_runs_from_any_folder_on_meta_world(tmp_path: Path) -> None:
    pytest.importorskip("metaworld")
    out = subprocess.run(
        [sys.executable, "-W", "error::r2wrap.errors.UndiscountedBoundWarning", str(EXAMPLE),
         "--total-timesteps", "300", "--learning-starts", "100", "--eval-episodes", "1"],
        capture_output=True, text=True, timeout=240, check=False, cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    assert "5952 demonstration transitions written" in out.stdout  # the shipped button-press demos
    assert "success rate over 1 episodes" in out.stdout
    assert "Warning" not in out.stderr, out.stderr[-3000:]
    assert list(tmp_path.iterdir()) == []  # nothing written where it ran
