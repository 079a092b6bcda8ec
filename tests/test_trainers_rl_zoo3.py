"""examples/rl_zoo3/sac_r2.yml: rl-zoo3 trains SAC from an R² buffer named by the YAML alone."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rl_zoo3")
pytest.importorskip("metaworld")

from stable_baselines3 import SAC
from stable_baselines3.common.save_util import load_from_pkl

CONF = Path(__file__).resolve().parents[1] / "examples" / "rl_zoo3" / "sac_r2.yml"
ENV_ID = "r2wrap/MetaWorld-button-press-v3"
DEMOS = "r2wrap/metaworld-button-press-v3/expert-v0"


def test_rl_zoo3_trains_from_the_r2_buffer_the_yaml_names(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "sac", "--env", ENV_ID, "--gym-packages", "r2wrap.tasks",
           "--conf-file", str(CONF), "-n", "300", "--save-replay-buffer", "--log-folder", str(tmp_path / "logs"),
           "--seed", "0", "--hyperparams", "learning_starts:200", "--num-threads", "1"]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=240, check=False, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    run = tmp_path / "logs" / "sac" / "r2wrap-MetaWorld-button-press-v3_1"
    rb = load_from_pkl(run / "replay_buffer.pkl")
    assert type(rb).__name__ == "R2DemoMixReplayBuffer" and rb.size() == 300 and rb.demo_fraction == 0.5
    # The demos, loaded from their id and labelled by the buffer: R on each success, b on the L steps before.
    store, b = rb.demo_buffer, rb.schedule.value
    n = store.size()
    steps, raw = store.steps_to_end[:n, 0], store.raw_rewards[:n, 0]
    on = (steps >= 1) & (steps <= rb.horizon)
    np.testing.assert_allclose(store.rewards[:n, 0], np.where(on, raw + b, raw), rtol=1e-6)
    assert n == 5952 and (steps == 0).sum() == 100 and on.sum() == 500 and store.schedule is rb.schedule
    # An online success written by hand, from a fresh episode: its L steps before the success get b.
    rb.abandon_episodes()  # a reset in a loop of one's own: the running rl-zoo3 episode ends there
    z, a = np.zeros((1, 39), np.float32), np.zeros((1, 4), np.float32)
    for t in range(7):
        done = t == 6
        rb.add(
            z, z, a, np.array([100.0 * done]), np.array([done]), [{"is_success": done, "TimeLimit.truncated": False}]
        )
    b = rb.schedule.value
    np.testing.assert_allclose(rb.rewards[300:307, 0], [0, b, b, b, b, b, 100], rtol=1e-6)
    # model.save keeps the demos as their id; SAC.load rebuilds the store from it.
    model = SAC.load(run / "r2wrap-MetaWorld-button-press-v3.zip")
    assert model.replay_buffer_kwargs["demos"] == DEMOS
    assert model.replay_buffer.demo_size() == 5952
    assert type(model.policy).__name__ == "LayerNormSACPolicy"
