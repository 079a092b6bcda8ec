"""Crash-safe runs: SIGKILL a training process, resume it, and check nothing was lost or changed."""

from __future__ import annotations

import csv
import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

ROOT = Path(__file__).resolve().parents[1]


class CoinEnv(gym.Env[np.ndarray, np.ndarray]):
    """Success on a step drawn from ``np_random`` at each reset (never when the draw exceeds the limit).

    All its state lives in its generator and a step counter, so a resumed run can rebuild it exactly.
    Success also needs ``action[0] > -0.5``, so the learned policy shows in the evaluations.
    """

    def __init__(self, max_episode_steps: int = 8) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.limit, self.t, self.goal = max_episode_steps, 0, 0

    def _obs(self) -> np.ndarray:
        return np.array([self.goal, self.t, self.goal - self.t], dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.t, self.goal = 0, int(self.np_random.integers(2, 12))
        return self._obs(), {"success": False}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self.t += 1
        success = self.t == self.goal and float(action[0]) > -0.5
        return self._obs(), float(success), False, self.t >= self.limit and not success, {"success": success}


# a small window/patience so that ζ moves and the decay starts within the run
SCHEDULE = "replay_buffer_kwargs={schedule_kwargs: {window: 10, patience: 5, decay_episodes: 60}}"
ARGS = [
    "test_training_resume:CoinEnv",
    "--method",
    "r2",
    "--steps",
    "800",
    "--seed",
    "3",
    "--eval-every",
    "200",
    "--eval-episodes",
    "6",
    "--checkpoint-every",
    "100",
    "--no-progress",
    "--set",
    "learning_starts=100",
    "--set",
    "net_arch=[16,16]",
    "--set",
    "batch_size=32",
    "--set",
    "buffer_size=2000",
    "--set",
    SCHEDULE,
]


def _cli(args: list[str]) -> list[str]:
    return [sys.executable, "-m", "r2wrap.cli.main", "train", *args]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "tests"), str(ROOT), env.get("PYTHONPATH", "")])
    return env


def _rows(run: Path) -> list[dict[str, str]]:
    with open(run / "curve.csv") as f:
        return list(csv.DictReader(f))


def _latest(run: Path) -> Path:
    return run / "checkpoints" / (run / "checkpoints" / "LATEST").read_text().strip()


def _state(ckpt: Path) -> dict[str, Any]:
    with open(ckpt / "state.pkl", "rb") as f:
        return pickle.load(f)


def _buffer(ckpt: Path) -> Any:
    with open(ckpt / "replay_buffer.pkl", "rb") as f:
        return pickle.load(f)


def _same_row(a: dict[str, str], b: dict[str, str]) -> bool:
    return {k: v for k, v in a.items() if k != "eval_seconds"} == {k: v for k, v in b.items() if k != "eval_seconds"}


@pytest.mark.timeout(120)
def test_sigkill_then_resume_loses_nothing_and_matches_an_uninterrupted_run(tmp_path: Path) -> None:
    full, killed = tmp_path / "full", tmp_path / "killed"
    subprocess.run(_cli([*ARGS, "--run-dir", str(full)]), env=_env(), cwd=ROOT, check=True, capture_output=True)

    proc = subprocess.Popen(
        _cli([*ARGS, "--run-dir", str(killed)]), env=_env(), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    latest = killed / "checkpoints" / "LATEST"
    deadline = time.monotonic() + 60
    # kill once a checkpoint from the middle of the run exists (at or after step 300, before the end)
    while time.monotonic() < deadline and proc.poll() is None:
        if latest.is_file() and latest.read_text().strip() >= "step-000000300":
            break
        time.sleep(0.02)
    assert proc.poll() is None, f"the run ended before it could be killed: {proc.stderr.read() if proc.stderr else ''}"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL

    ckpt = _latest(killed)
    saved = _state(ckpt)
    step = int(json.loads((ckpt / "meta.json").read_text())["step"])
    assert 300 <= step < 800
    before_rows = _rows(killed)
    before_buffer = _buffer(ckpt)
    sched_before = saved["schedules"]["replay_buffer.schedule"]
    assert sched_before["episodes"] > 0 and len(saved["history"]) >= 2

    out = subprocess.run(
        _cli(["--resume", str(killed), "--no-progress"]),
        env=_env(),
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    )
    assert f"resumed {killed}" in out.stdout and "final success rate" in out.stdout
    assert "could not be put back" not in out.stdout

    after_rows, full_rows = _rows(killed), _rows(full)
    # nothing before the checkpoint was lost or changed
    kept = [r for r in before_rows if int(r["step"]) <= step]
    assert len(kept) == len(saved["history"])
    assert all(_same_row(a, b) for a, b in zip(kept, after_rows, strict=False))
    # the resumed run has the layout (and, all generators restored, the values) of the uninterrupted one
    assert [r["step"] for r in after_rows] == [r["step"] for r in full_rows] == [str(s) for s in range(0, 801, 200)]
    assert all(_same_row(a, b) for a, b in zip(after_rows, full_rows, strict=True))

    end_k, end_f = _latest(killed), _latest(full)
    buf_k, buf_f = _buffer(end_k), _buffer(end_f)
    n = before_buffer.pos
    for name in ("observations", "actions", "next_observations", "dones", "steps_to_end", "is_demo"):
        np.testing.assert_array_equal(getattr(buf_k, name)[:n], getattr(before_buffer, name)[:n], err_msg=name)
        np.testing.assert_array_equal(getattr(buf_k, name), getattr(buf_f, name), err_msg=name)
    # the schedule went on from its checkpointed state (ζ, decay) to the same end as without the kill
    sched_k = _state(end_k)["schedules"]["replay_buffer.schedule"]
    sched_f = _state(end_f)["schedules"]["replay_buffer.schedule"]
    assert sched_k["episodes"] > sched_before["episodes"]
    assert sched_k == sched_f
    assert sched_f["decay_start"] is not None, "the test's budget should reach the decay"
    summary = json.loads((killed / "summary.json").read_text())
    assert summary["sessions"] == 2 and summary["complete"] and summary["num_timesteps"] == 800


def test_resume_without_checkpoint_is_refused(tmp_path: Path) -> None:
    from r2wrap.cli.main import main

    (tmp_path / "config.yaml").write_text("options: {task: 'test_training_resume:CoinEnv'}\n")
    assert main(["train", "--resume", str(tmp_path)]) == 2


@pytest.mark.parametrize("method", ["r2", "sail", "fd"])
def test_resume_from_a_mid_episode_checkpoint_cuts_the_abandoned_episode(tmp_path: Path, method: str) -> None:
    """The end-of-run checkpoint is mid-episode; after --resume its episode reads as a cut."""
    from r2wrap.training import TrainConfig, train

    sys.path.insert(0, str(ROOT / "tests"))
    cfg = TrainConfig(
        task="test_training_resume:CoinEnv",
        method=method,
        steps=13,  # episodes of CoinEnv are at most 8 steps: step 13 is inside an episode
        seed=0,
        eval_every=1000,
        eval_episodes=1,
        checkpoint_every=1000,
        run_dir=str(tmp_path / "run"),
        progress=False,
        hyper={"learning_starts": 1000, "net_arch": [4], "buffer_size": 100},
    )
    train(cfg)
    before = _buffer(_latest(tmp_path / "run"))
    row = before.pos - 1
    assert before.dones[row, 0] == 0  # the checkpoint holds a running episode
    train(cfg.replace(steps=20), resume=True)
    after = _buffer(_latest(tmp_path / "run"))
    assert after.dones[row, 0] == 1 and after.timeouts[row, 0] == 1
    if method == "r2":
        assert after.steps_to_end[row, 0] == -1
    if method == "sail":
        assert not np.isnan(after.returns_base[row, 0])  # closed as a truncated episode, not joined
